// sharecast viewer page: draws the frames the viewer process sends, forwards mouse, wheel,
// touch and keys as camera events (protocol: sharecast/viewer/app.py). No build step, no CDN.
"use strict";
(() => {
  const token = document.querySelector('meta[name="sharecast-token"]').content;
  const cfg = JSON.parse(document.querySelector('meta[name="sharecast-config"]').content);
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d", { alpha: false });
  canvas.width = cfg.width;
  canvas.height = cfg.height;
  const $ = (id) => document.getElementById(id);
  const state = { frames: 0, drawn: null, last: null, status: [], error: "", png: null,
                  connected: false, eid: 0, received: 0 };
  window.sharecastViewer = state;

  const ws = new WebSocket(`ws://${location.host}/ws?token=${encodeURIComponent(token)}`);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { state.connected = true; $("frame-kind").textContent = "waiting for the first frame"; };
  ws.onclose = () => { state.connected = false; $("frame-kind").textContent = "disconnected"; };
  function send(msg) {
    if (ws.readyState !== WebSocket.OPEN) return;
    state.eid += 1;
    msg.eid = state.eid;
    ws.send(JSON.stringify(msg));
  }
  state.send = send;

  let chain = Promise.resolve();
  const shownAt = [];
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") {
      const msg = JSON.parse(ev.data);
      if (msg.status) showStatus(msg.status);
      state.error = msg.error || "";
      $("error").textContent = state.error;
      return;
    }
    const view = new DataView(ev.data);
    const n = view.getUint32(0);
    const head = JSON.parse(new TextDecoder().decode(new Uint8Array(ev.data, 4, n)));
    const png = new Blob([new Uint8Array(ev.data, 4 + n)], { type: "image/png" });
    state.received = head.seq;
    chain = chain.then(() => draw(head, png)).catch((e) => { $("error").textContent = String(e); });
  };

  async function draw(head, png) {
    if (head.seq < state.received) return;  // a newer frame is already waiting: drop this one
    const bmp = await createImageBitmap(png, { colorSpaceConversion: "none", premultiplyAlpha: "none" });
    const full = bmp.width === canvas.width && bmp.height === canvas.height;
    ctx.imageSmoothingEnabled = !full;
    ctx.imageSmoothingQuality = "high";
    ctx.drawImage(bmp, 0, 0, canvas.width, canvas.height);
    bmp.close();
    state.frames += 1;
    state.drawn = head;
    state.last = head;
    state.png = png;
    state.error = "";
    $("error").textContent = "";
    const now = performance.now();
    shownAt.push(now);
    while (shownAt.length && shownAt[0] < now - 1000) shownAt.shift();
    state.fps = shownAt.length;
    const k = $("frame-kind");
    k.className = "kind " + head.kind;
    const term = head.termination ? ` · ${head.termination}` : "";
    k.textContent = head.kind === "fast"
      ? `FAST frame ${head.width}×${head.height} (interactive, upscaled) · ${head.elapsed_ms} ms · ${state.fps} frames/s${term}`
      : `VERIFY frame ${head.width}×${head.height} (full resolution) · ${head.elapsed_ms} ms${term}`;
    const g = $("guarantee");
    g.className = "guarantee " + head.guarantee.level.replace(" ", "-");
    g.textContent = head.guarantee.text;
    $("detail").textContent = head.summary;
    $("active").textContent = head.active || "default view options";
    if (head.xray) showXray(head.xray);
    showStatus(head.status, head.seq);
  }

  function showStatus(rows, seq) {
    state.status = rows;
    const body = $("dcs").querySelector("tbody");
    body.replaceChildren(...rows.map((r) => {
      const tr = document.createElement("tr");
      tr.dataset.id = r.id;
      const old = seq !== undefined && r.frame !== seq ? ` (frame ${r.frame})` : "";
      const cells = [r.id, String(r.x), r.state + old,
                     r.latency_ms == null ? "–" : r.latency_ms.toFixed(0)];
      for (const [i, text] of cells.entries()) {
        const td = document.createElement("td");
        td.textContent = text;
        if (i === 2) { td.className = "st-" + r.state.replace(" ", "-"); td.title = r.detail || ""; }
        tr.appendChild(td);
      }
      return tr;
    }));
  }

  // -- mouse, touch, wheel: accumulated and sent once per animation frame ---------------
  const pointers = new Map();
  let mode = null, acc = { dx: 0, dy: 0, f: 1, deg: 0 }, scheduled = false, pinch = null;
  function flush() {
    scheduled = false;
    if (mode === "orbit" && (acc.dx || acc.dy)) send({ t: "orbit", dx: acc.dx, dy: acc.dy });
    if (mode === "pan" && (acc.dx || acc.dy)) send({ t: "pan", dx: acc.dx, dy: acc.dy });
    if (mode === "roll" && acc.deg) send({ t: "roll", deg: acc.deg });
    if (acc.f !== 1) send({ t: "zoom", f: acc.f });
    acc = { dx: 0, dy: 0, f: 1, deg: 0 };
  }
  function later() { if (!scheduled) { scheduled = true; requestAnimationFrame(flush); } }
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    if (pointers.size === 2) { mode = "pinch"; pinch = null; return; }
    mode = e.button === 2 || e.shiftKey ? "pan" : e.ctrlKey || e.metaKey ? "roll" : "orbit";
    canvas.style.cursor = "grabbing";
  });
  canvas.addEventListener("pointermove", (e) => {
    const p = pointers.get(e.pointerId);
    if (!p || !mode) return;
    const h = canvas.clientHeight || canvas.height;
    const dx = (e.clientX - p[0]) / h, dy = (e.clientY - p[1]) / h;
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    if (mode === "pinch") {
      const [a, b] = [...pointers.values()];
      const d = Math.hypot(a[0] - b[0], a[1] - b[1]);
      if (pinch) acc.f *= d / pinch;
      pinch = d;
      mode = "pinch";
    } else if (mode === "roll") {
      acc.deg += dx * 180;
    } else {
      acc.dx += dx; acc.dy += dy;
    }
    later();
  });
  function up(e) {
    if (!pointers.delete(e.pointerId)) return;
    if (pointers.size > 0) return;
    flush();
    mode = null;
    canvas.style.cursor = "grab";
    send({ t: "end" });
  }
  canvas.addEventListener("pointerup", up);
  canvas.addEventListener("pointercancel", up);
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const unit = e.deltaMode === 1 ? 30 : e.deltaMode === 2 ? 600 : 1;
    acc.f *= Math.exp(-e.deltaY * unit * (e.ctrlKey ? 0.01 : 0.0015));
    later();
  }, { passive: false });

  // -- buttons and keys ---------------------------------------------------------------
  function save() {
    if (!state.png || !state.last) return;
    const a = document.createElement("a");
    a.href = URL.createObjectURL(state.png);
    a.download = `sharecast-${state.last.kind}-${state.last.seq}.png`;
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }
  let parallel = false;
  function toggleProjection() {
    parallel = !parallel;
    $("proj").textContent = parallel ? "Perspective" : "Parallel";
    send({ t: "projection", value: parallel ? "parallel" : "perspective" });
  }
  function op(name) {
    if (name === "save") save();
    else if (name === "projection") toggleProjection();
    else send({ t: name });
  }
  for (const b of document.querySelectorAll("button[data-op]")) b.onclick = () => op(b.dataset.op);
  for (const [i, v] of cfg.views.entries()) {
    const b = document.createElement("button");
    b.textContent = v[0].toUpperCase() + v.slice(1);
    b.title = String(i + 1);
    b.onclick = () => send({ t: "view", name: v });
    $("views").appendChild(b);
  }
  // -- view-time controls: each change is the session's ViewOptions and a new frame -----
  // (fast frames while a slider moves, "live"; a verify frame when it is let go)
  const box = cfg.box || [0, 1, 0, 1, 0, 1];
  const xray = cfg.scheme === "xray";
  function opt(msg, live) { msg.t = "options"; msg.live = live; send(msg); }
  function slider(el, onChange) {
    el.addEventListener("input", () => onChange(true));
    el.addEventListener("change", () => onChange(false));
  }
  const presets = cfg.presets || [];
  if (presets.length > 1 && !xray) {
    $("preset-row").hidden = false;
    for (const [i, name] of presets.entries()) {
      const o = document.createElement("option");
      o.value = i === 0 ? "" : name;
      o.textContent = name;
      $("preset").appendChild(o);
    }
    $("preset").onchange = () => opt({ preset: $("preset").value }, false);
  }
  slider($("opacity"), (live) => {
    const s = Math.round(Math.pow(2, Number($("opacity").value)) * 1000) / 1000;
    $("opacity-v").textContent = "×" + s;
    opt({ opacity_scale: s }, live);
  });
  $("jitter").onchange = () => opt({ jitter: $("jitter").checked }, false);
  // settled frames at VTK's threshold (as fast frames) or the scheme's exact one (tau null)
  $("exact-tau").checked = cfg.tau === null;
  $("exact-tau").onchange = () => opt({ tau: $("exact-tau").checked ? null : cfg.vtk_tau }, false);
  const crop = [];
  for (const [i, name] of ["x0", "x1", "y0", "y1", "z0", "z1"].entries()) {
    const lab = document.createElement("label");
    const inp = document.createElement("input");
    Object.assign(inp, { type: "range", min: String(box[i - (i % 2)]), max: String(box[i - (i % 2) + 1]),
                         step: String((box[i - (i % 2) + 1] - box[i - (i % 2)]) / 200 || 1), value: String(box[i]) });
    inp.id = "crop-" + name;
    const out = document.createElement("output");
    out.textContent = box[i].toFixed(1);
    lab.append(name + " ", inp, out);
    $("crop-sliders").appendChild(lab);
    crop.push([inp, out]);
  }
  function cropValue() {
    if (!$("crop-on").checked) return null;
    const v = crop.map(([inp]) => Number(inp.value));
    for (let a = 0; a < 6; a += 2) if (v[a] > v[a + 1]) [v[a], v[a + 1]] = [v[a + 1], v[a]];
    return v;
  }
  for (const [inp, out] of crop) {
    slider(inp, (live) => { out.textContent = Number(inp.value).toFixed(1);
                            if ($("crop-on").checked) opt({ crop: cropValue() }, live); });
  }
  $("crop-on").onchange = () => opt({ crop: cropValue() }, false);
  function clipValue() {
    if (!$("clip-on").checked) return null;
    const a = "xyz".indexOf($("clip-axis").value);
    const pos = box[2 * a] + Number($("clip-pos").value) * (box[2 * a + 1] - box[2 * a]);
    $("clip-v").textContent = `${$("clip-axis").value} ${$("clip-flip").checked ? "≤" : "≥"} ${pos.toFixed(1)}`;
    return { axis: $("clip-axis").value, pos, flip: $("clip-flip").checked };
  }
  slider($("clip-pos"), (live) => { const c = clipValue(); if (c) opt({ clip: c }, live); });
  for (const id of ["clip-on", "clip-axis", "clip-flip"]) $(id).onchange = () => opt({ clip: clipValue() }, false);
  if (xray) {  // the X-ray scheme has no opacity, crop, clip or jitter: window/level instead
    $("vt-controls").hidden = true;  // (jitter and tau do not apply to a ray sum either)
    $("xray-controls").hidden = false;
  }
  // window/level: re-rendered by the viewer process from the last ray sum, no new frame
  let xrRange = null;  // [lo, hi] of the auto window, to scale the sliders
  function showXray(x) {
    if (x.auto || !xrRange) {
      xrRange = [x.level - x.window, x.level + x.window];
      $("xr-window").value = "0";
      $("xr-level").value = "0.5";
    }
    $("xr-window-v").textContent = x.window.toPrecision(3);
    $("xr-level-v").textContent = x.level.toPrecision(3);
    $("xr-trans").checked = x.transmission;
    $("xr-cmap").value = x.colormap;
  }
  function xrSend() {
    if (!xrRange) return;
    const span = (xrRange[1] - xrRange[0]) / 2;
    const window_ = span * Math.pow(10, Number($("xr-window").value));
    const level = xrRange[0] + Number($("xr-level").value) * (xrRange[1] - xrRange[0]);
    send({ t: "xray", window: window_, level });
  }
  for (const id of ["xr-window", "xr-level"]) $(id).addEventListener("input", xrSend);
  $("xr-trans").onchange = () => { xrRange = null; send({ t: "xray", transmission: $("xr-trans").checked, auto: true }); };
  $("xr-cmap").onchange = () => send({ t: "xray", colormap: $("xr-cmap").value });
  $("xr-auto").onclick = () => { xrRange = null; send({ t: "xray", auto: true }); };

  const step = 5 / 180;
  document.addEventListener("keydown", (e) => {
    if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
    const k = e.key;
    const arrows = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (k in arrows) {
      const [dx, dy] = arrows[k];
      send({ t: e.shiftKey ? "pan" : "orbit", dx, dy });
    } else if (k === "+" || k === "=") send({ t: "zoom", f: 1.1 });
    else if (k === "-" || k === "_") send({ t: "zoom", f: 1 / 1.1 });
    else if (k === "q") send({ t: "roll", deg: -5 });
    else if (k === "e") send({ t: "roll", deg: 5 });
    else if (k === "r") op("reset");
    else if (k === "f") op("fit");
    else if (k === "p") op("projection");
    else if (k === "s") op("save");
    else if (k >= "1" && k <= "6") send({ t: "view", name: cfg.views[Number(k) - 1] });
    else return;
    e.preventDefault();
  });
  canvas.focus();
})();
