"""The interactive loop: camera events in, frames out, latest request wins.

One :class:`Session` per viewer, on one asyncio event loop. :meth:`Session.event` applies a
camera event (orbit, pan, zoom, roll, reset, named view, fit, set camera) and wakes the
worker; the worker renders

* while the camera moves: a **fast** frame (k datacenters, hedged; those the last verify
  frame named as tampering asked last) at the size
  :class:`~.quality.AdaptiveQuality` picks for the target frame rate, with VTK's
  termination threshold (``tau`` = :data:`~sharecast.render.INTERACTIVE_TAU`,
  remaining transparency < 255/32768; the recovery equals the plain render at that τ).
  Only one fast frame is in flight; the events that arrive meanwhile only move the state,
  so the next frame shows the newest camera and no intermediate one is ever rendered
  (coalesced, not queued);
* once the camera has settled (``end`` of a drag, or :attr:`settle_s` without events): a
  full-resolution **verify** frame, asked at once. By default it uses the same VTK
  threshold, which VTK's CPU ray caster (Slicer's "VTK CPU Ray Casting") applies to
  *every* frame (VTK's GPU ray caster stops at 1/255). ``Settings.termination = "exact"``
  or the page's "exact termination" box (``tau`` null) asks for the scheme's exact
  default τ instead. The verify frame is asked beside a fast frame of the same camera
  still in flight (shown if it comes first), while one of an older camera is cancelled
  (stale: its HTTP streams close, so a datacenter withdraws it if its render has not
  started). A verify frame still in flight when the camera moves again is cancelled and
  its result, if any, dropped: it is stale. A fast frame never replaces a
  verify frame of the same or a newer camera.

Every frame goes to ``on_frame`` with its kind, guarantee, per-datacenter status and the
PNG (RGB over the background, lossless). Each datacenter's answer updates the status board
as it arrives (:meth:`sharecast.net.AsyncClient.view`'s ``on_report``); one that fails
(down, invalid) is pushed to the page at once, before its frame. A liveness probe every
:attr:`probe_s` seconds marks datacenters down between frames; a change of what it sees
while the camera is still asks for a new verify frame, so a killed or restarted (tampering)
datacenter shows up at once.

View-time controls (:class:`sharecast.render.ViewOptions`: opacity scale, crop box, clip
plane, jitter, preset) are session state like the camera; the page gives the crop box and
clip plane in patient space (LPS mm, sliders over :attr:`Session.box`, the patient bounds),
converted through the manifest's direction (:func:`patient_controls`). An ``options``
event changes them and asks for a new frame (fast while a slider moves, ``live``; verify
once it settles); every frame is asked with the options current when it was asked. For
the xray scheme the picture's window/level, transmission and colour map
(:meth:`sharecast.schemes.XRayRecovery.picture`) are applied here, on the client: an
``xray`` event re-renders the last frame from its recovered ray sum and asks the
datacenters for nothing.
"""

from __future__ import annotations

import asyncio
import io
import math
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from PIL import Image

from ..net import DatacenterReport, NotEnoughShares, ViewResult
from ..render import INTERACTIVE_TAU, Camera, ClipPlane, ViewOptions, over_background
from ..render.patient import PatientFrame, patient_bounds, patient_options
from ..schemes import XRayRecovery, get_scheme
from ..schemes._xray_view import COLORMAPS, auto_window
from ._netclient import FrameClient, failed_reports
from .camera import ViewState, initial_view, named_view
from .quality import AdaptiveQuality
from .status import Guarantee, StatusBoard, guarantee_of

#: fast mode asks one more datacenter after max(FLOOR, FACTOR x the usual fast-frame time)
HEDGE_FLOOR_S = 0.2
HEDGE_FACTOR = 3.0

FrameSink = Callable[["Frame"], Awaitable[None]]
StatusSink = Callable[[dict[str, Any]], Awaitable[None]]


@dataclass(frozen=True)
class Frame:
    """A frame as shown: ``rgb`` is the recovered colour over the background (uint8)."""

    seq: int
    kind: str  # "fast" | "verify"
    version: int
    eid: int  # the last client event id applied to the state this frame shows
    camera: Camera
    rgb: np.ndarray
    opacity: np.ndarray
    png: bytes
    guarantee: Guarantee
    status: list[dict[str, Any]]
    elapsed_ms: float
    summary: str
    result: ViewResult = field(repr=False)
    options: ViewOptions = field(default_factory=ViewOptions)
    #: xray only: the display settings this picture was made with (window/level resolved)
    xray: dict[str, Any] | None = None

    def header(self) -> dict[str, Any]:
        """The JSON header sent with the PNG."""
        return {
            "t": "frame",
            "seq": self.seq,
            "kind": self.kind,
            "version": self.version,
            "eid": self.eid,
            "width": self.camera.width,
            "height": self.camera.height,
            "camera": self.camera.to_dict(),
            "guarantee": {"level": self.guarantee.level, "text": self.guarantee.text},
            "status": self.status,
            "elapsed_ms": round(self.elapsed_ms, 1),
            "summary": self.summary,
            "options": self.options.to_dict(),
            "active": describe_options(self.options),
            "termination": describe_termination(self.options),
            "xray": self.xray,
        }


#: ``Settings.termination`` values
TERMINATIONS = ("vtk", "exact")


def describe_options(opts: ViewOptions) -> str:
    """The status line's view-options part: only what differs from the defaults."""
    parts = []
    if opts.preset:
        parts.append(f"preset {opts.preset}")
    if opts.opacity_scale != 1.0:
        parts.append(f"opacity x{opts.opacity_scale:g}")
    if opts.opacity_curve:
        parts.append("opacity curve")
    if opts.crop is not None:
        parts.append("crop " + ",".join(f"{v:.4g}" for v in opts.crop))
    for p in opts.clip:
        parts.append(
            "clip ("
            + ",".join(f"{v:.4g}" for v in p.point)
            + ")·("
            + ",".join(f"{v:g}" for v in p.normal)
            + ")"
        )
    if not opts.jitter:
        parts.append("no jitter")
    if opts.tau is not None and opts.tau != INTERACTIVE_TAU:
        parts.append(f"tau {opts.tau:g}")
    return "; ".join(parts) or "default view options"


def describe_termination(opts: ViewOptions) -> str:
    """The status line's termination part: which early-ray-termination threshold τ the
    frame was rendered with (the same in every renderer, so recovery is exact at it)."""
    if opts.tau is None:
        return "exact termination (the scheme's default threshold)"
    if opts.tau == INTERACTIVE_TAU:
        return "VTK's termination threshold (remaining transparency < 255/32768)"
    return f"termination threshold τ = {opts.tau:g}"


def fast_options(opts: ViewOptions, interactive: bool = True) -> ViewOptions:
    """The options of a fast (moving) frame: the interactive threshold
    :data:`~sharecast.render.INTERACTIVE_TAU` unless a τ was chosen (or ``interactive`` is
    off: the xray scheme terminates nothing)."""
    if not interactive or opts.tau is not None:
        return opts
    return replace(opts, tau=INTERACTIVE_TAU)


def grid_box(
    shape: tuple[int, ...], spacing: Any, origin: Any
) -> tuple[float, float, float, float, float, float]:
    """The volume's box of voxel centres in the grid frame (world units): x0, x1, y0, y1,
    z0, z1 with ``x = origin_x + spacing_x·i`` (shape is (nz, ny, nx))."""
    nz, ny, nx = shape[:3]
    sp = [float(v) for v in spacing]
    org = [float(v) for v in origin]
    out: list[float] = []
    for a, n in enumerate((nx, ny, nz)):
        ends = (org[a], org[a] + sp[a] * (n - 1))
        out += [min(ends), max(ends)]
    return (out[0], out[1], out[2], out[3], out[4], out[5])


def options_from_controls(msg: dict[str, Any], current: ViewOptions) -> ViewOptions:
    """The page's ``options`` event → :class:`ViewOptions` (``ValueError`` if invalid).

    Keys (each optional; a missing key keeps the current value): ``opacity_scale``,
    ``jitter``, ``preset``, ``crop`` (six numbers x0, x1, y0, y1, z0, z1 in world units, or
    null), ``clip`` (``null`` or ``{"axis": "x"|"y"|"z", "pos": P, "flip": bool}``: keep
    ``coord ≥ P``, or ``≤ P`` when flipped — the half-space ``(p − point)·normal ≥ 0`` with
    ``normal = ±e_axis``), or ``clip_planes`` (the canonical list of planes)."""
    d = current.to_dict()
    for key in ("opacity_scale", "jitter", "preset", "crop", "tau"):
        if key in msg:
            d[key] = msg[key]
    if "clip" in msg:
        c = msg["clip"]
        if c is None:
            d["clip"] = []
        else:
            if not isinstance(c, dict):
                raise ValueError("clip is null or {axis, pos, flip}")
            axis = "xyz".index(str(c.get("axis", "x")))
            pos = _num(c, "pos")
            point = [0.0, 0.0, 0.0]
            normal = [0.0, 0.0, 0.0]
            point[axis] = pos
            normal[axis] = -1.0 if c.get("flip") else 1.0
            d["clip"] = [ClipPlane(tuple(point), tuple(normal)).to_dict()]  # type: ignore[arg-type]
    elif "clip_planes" in msg:
        d["clip"] = msg["clip_planes"]
    return ViewOptions.from_dict(d)


def patient_controls(
    msg: dict[str, Any],
    current: ViewOptions,
    frame: PatientFrame,
    controls: dict[str, Any],
) -> tuple[ViewOptions, dict[str, Any]]:
    """The page's ``options`` event with ``crop`` and ``clip`` / ``clip_planes`` in patient
    space (LPS mm, as :func:`options_from_controls` takes them in the grid frame), converted
    through the volume's direction (:func:`sharecast.render.patient.patient_options`);
    ``controls`` holds the current patient-space ``crop`` and ``clip`` (the grid-frame
    options cannot give them back: an oblique crop becomes planes). Returns the new options
    and controls; ``ValueError`` if invalid or if nothing of the volume would be kept."""
    ctl = {"crop": controls.get("crop"), "clip": list(controls.get("clip", []))}
    if "crop" in msg:
        ctl["crop"] = None if msg["crop"] is None else tuple(msg["crop"])
    if "clip" in msg or "clip_planes" in msg:
        probe = options_from_controls(
            {k: msg[k] for k in ("clip", "clip_planes") if k in msg}, ViewOptions()
        )
        ctl["clip"] = list(probe.clip)
    rest = {k: v for k, v in msg.items() if k not in ("crop", "clip", "clip_planes")}
    base = options_from_controls(rest, replace(current, crop=None, clip=()))
    if ctl["crop"] is None and not ctl["clip"]:
        return base, ctl
    return patient_options(frame, crop=ctl["crop"], clip=list(ctl["clip"] or ()), base=base), ctl


@dataclass(frozen=True)
class XRayDisplay:
    """How the client shows a recovered X-ray ray sum (None window/level: auto)."""

    window: float | None = None
    level: float | None = None
    transmission: bool = False
    colormap: str = "grey"

    def resolve(self, ray_sum: np.ndarray) -> tuple[float, float]:
        """(window, level), the 1st–99th percentile where not set (``auto_window``)."""
        if self.window is not None and self.level is not None:
            return self.window, self.level
        s = np.asarray(ray_sum, dtype=np.float64)
        v = np.exp(-s) if self.transmission else s
        w0, l0 = auto_window(v, s > 0)
        return (w0 if self.window is None else self.window), (
            l0 if self.level is None else self.level
        )

    def apply(self, rec: XRayRecovery) -> tuple[np.ndarray, dict[str, Any]]:
        """The picture (uint8 RGB) and the settings used, window/level resolved."""
        assert rec.ray_sum is not None
        w, lv = self.resolve(rec.ray_sum)
        rgb = rec.picture(w, lv, transmission=self.transmission, colormap=self.colormap)
        info = {
            "window": w,
            "level": lv,
            "transmission": self.transmission,
            "colormap": self.colormap,
            "auto": self.window is None or self.level is None,
        }
        return rgb, info


def encode_png(rgb: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb), "RGB").save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


@dataclass
class Settings:
    """Viewer options (CLI flags of ``sharecast viewer``)."""

    width: int = 512
    height: int = 512
    target_fps: float = 12.0
    #: also cap the fast-frame time at this / 1.5 (off: the frame rate decides the size)
    target_latency_ms: float | None = None
    min_size: int = 96
    settle_s: float = 0.25
    probe_s: float = 1.0
    background: str = "black"
    space: str = "LPS"
    up: str = "+z"
    azimuth: float = 30.0
    elevation: float = 15.0
    projection: str = "perspective"
    #: verify frames: correct up to this many wrong share images per pixel, an explicit
    #: assumption (None: the coalition-safe default radius, max(0, r - 2k + 1))
    correct: int | None = None
    #: the settled frames' ray termination: "vtk" (VTK's threshold, remaining transparency
    #: < 255/32768, as fast frames) or "exact" (the scheme's default τ); the page can switch
    termination: str = "vtk"

    def __post_init__(self) -> None:
        if self.termination not in TERMINATIONS:
            raise ValueError(f"termination is one of {TERMINATIONS}, got {self.termination!r}")


class Session:
    """See the module docstring."""

    def __init__(
        self,
        client: FrameClient,
        settings: Settings,
        on_frame: FrameSink,
        on_status: StatusSink,
    ) -> None:
        self.client = client
        self.settings = s = settings
        m = client.manifest
        self._home = initial_view(
            m.shape,
            m.spacing,
            m.origin,
            azimuth=s.azimuth,
            elevation=s.elevation,
            up=s.up,
            projection=s.projection,
        )
        self.state = self._home
        self.world_up = np.asarray(self._home.up, dtype=np.float64)
        self.quality = AdaptiveQuality(
            target_fps=s.target_fps,
            target_latency_ms=s.target_latency_ms,
            min_size=min(s.min_size, max(s.width, s.height)),
            max_size=max(s.width, s.height),
            size=min(192, max(s.width, s.height)),
        )
        self.board = StatusBoard(m)
        self.on_frame, self.on_status = on_frame, on_status
        self.version = 0
        self.eid = 0
        self.settled = True
        self.last: Frame | None = None
        self.dropped = 0
        self._seq = 0
        #: kind -> the last version a frame of that kind was rendered (or failed) for
        self._done: dict[str, int] = {}
        self._wake = asyncio.Event()
        #: kind -> (version, task) of the frame of that kind in flight (at most one each)
        self._tasks: dict[str, tuple[int, asyncio.Task[Frame | None]]] = {}
        self._settle: asyncio.TimerHandle | None = None
        self._workers: list[asyncio.Task[None]] = []
        self._probe_seen: dict[int, str] = {}
        self._fast_ms = self.quality.budget_ms
        self.xray = XRayDisplay()
        self._sends: set[asyncio.Future[None]] = set()
        self.scheme = str(getattr(m.params, "scheme", ""))  # the registry name: "xray", …
        self.presets: tuple[str, ...] = tuple(getattr(m, "preset_names", ()) or ())
        #: the public geometry in patient space (the manifest's direction; D = I without)
        self.frame = PatientFrame.of(m, direction=getattr(m, "direction", None))
        lo, hi = patient_bounds(self.frame)
        #: the page's crop and clip sliders: the patient (LPS) bounds of the voxel centres
        self.box = (
            float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2])
        )  # fmt: skip
        self._controls: dict[str, Any] = {"crop": None, "clip": []}
        try:
            self.interactive_tau = get_scheme(self.scheme).pre_classified
        except Exception:  # noqa: BLE001 - an unknown name: a colour scheme
            self.interactive_tau = True
        # VTK's threshold for every frame unless exact termination was asked (a ray sum
        # terminates nothing: no τ at all)
        vtk = s.termination == "vtk" and self.interactive_tau
        self.options = ViewOptions(tau=INTERACTIVE_TAU) if vtk else ViewOptions()

    # -- life cycle ---------------------------------------------------------------------

    def start(self) -> None:
        self._workers = [asyncio.create_task(self._worker()), asyncio.create_task(self._prober())]
        self._wake.set()  # the first verify frame

    async def stop(self) -> None:
        for t in self._workers:
            t.cancel()
        for _, task in self._tasks.values():
            task.cancel()
        await asyncio.gather(*self._workers, return_exceptions=True)
        await self.client.aclose()

    # -- events -------------------------------------------------------------------------

    def event(self, msg: dict[str, Any]) -> None:
        """Apply one camera event (the WebSocket protocol; see :mod:`.app`)."""
        t = msg.get("t")
        st = self.state
        moving = True
        eid = int(msg.get("eid", self.eid))
        if t == "orbit":
            st = st.orbit(-180.0 * _num(msg, "dx"), -180.0 * _num(msg, "dy"), self.world_up)
        elif t == "pan":
            st = st.pan(2.0 * _num(msg, "dx"), -2.0 * _num(msg, "dy"))
        elif t == "zoom":
            st = st.zoom(min(max(_num(msg, "f"), 0.2), 5.0))
        elif t == "roll":
            st = st.roll(_num(msg, "deg"))
        elif t == "xray":
            self._xray_event(msg)
            return
        elif t in ("end", "refresh"):
            self.eid = eid
            if t == "refresh":
                self._done.pop("verify", None)
            self._settle_now()
            return
        else:
            moving = False
            if t == "reset":
                st = self._home
            elif t == "view":
                st = named_view(
                    self._home, str(msg.get("name")), self.settings.space, self.settings.up
                )
            elif t == "fit":
                if self.last is not None:
                    st = st.fit(self.last.opacity)
            elif t == "projection":
                p = "parallel" if msg.get("value") == "parallel" else "perspective"
                st = replace(st, projection=p)
            elif t == "camera":
                st = ViewState.from_camera(Camera.from_dict(dict(msg["camera"])))
            elif t == "options":
                opts, controls = patient_controls(msg, self.options, self.frame, self._controls)
                if opts.preset and opts.preset not in self.presets:
                    raise ValueError(f"no preset {opts.preset!r}; presets: {self.presets}")
                if self.scheme == "xray" and replace(opts, jitter=True, tau=None) != ViewOptions():
                    raise ValueError(
                        "the xray scheme takes no crop box, clip plane, opacity or preset "
                        "(window/level instead)"
                    )
                self.options, self._controls = opts, controls
                moving = bool(msg.get("live"))
            else:
                raise ValueError(f"unknown event {t!r}")
        self.state = st
        self.version += 1
        self.eid = eid
        verify = self._tasks.get("verify")
        if verify is not None and not verify[1].done():
            verify[1].cancel()  # stale: the camera moved on
        if moving:
            self.settled = False
            if self._settle:
                self._settle.cancel()
            loop = asyncio.get_running_loop()
            self._settle = loop.call_later(self.settings.settle_s, self._settle_now)
        else:
            self._settle_now()
        self._wake.set()

    def _settle_now(self) -> None:
        if self._settle:
            self._settle.cancel()
            self._settle = None
        self.settled = True
        self._wake.set()

    # -- frames -------------------------------------------------------------------------

    def _fast_size(self) -> tuple[int, int]:
        s, w, h = self.quality.size, self.settings.width, self.settings.height
        scale = s / max(w, h)
        return max(16, round(w * scale)), max(16, round(h * scale))

    async def _worker(self) -> None:
        while True:
            await self._wake.wait()
            self._wake.clear()
            await self._collect()
            self._launch()

    async def _collect(self) -> None:
        """Show (or drop) the frames that finished; verify first, so that a fast frame of
        the same camera finishing at the same time is dropped, not shown after it."""
        for kind in ("verify", "fast"):
            entry = self._tasks.get(kind)
            if entry is None or not entry[1].done():
                continue
            del self._tasks[kind]
            v, task = entry
            if task.cancelled():
                self.dropped += 1
                continue
            frame = task.result()
            self._done[kind] = v
            if frame is None:
                continue
            last = self.last
            stale = (kind == "verify" and self.version != v) or (
                kind == "fast" and last is not None and last.kind == "verify" and last.version >= v
            )
            if stale:  # a verify frame finished just as the camera moved, or a fast frame
                self.dropped += 1  # came after the verify frame of its camera
                continue
            self.last = frame
            await self.on_frame(frame)

    def _launch(self) -> None:
        """Ask for the frame the state needs, if it is not in flight or done already."""
        v = self.version
        if self.settled:
            if "verify" in self._tasks or self._done.get("verify") == v:
                return
            fast = self._tasks.get("fast")
            if fast is not None and fast[0] != v:
                fast[1].cancel()  # an older camera: stale (latest request wins)
            self._start("verify", v)
        elif "fast" not in self._tasks and v not in (
            self._done.get("fast"),
            self._done.get("verify"),
        ):
            self._start("fast", v)

    def _start(self, kind: str, version: int) -> None:
        task = asyncio.create_task(self._render(version, kind, self.eid))
        task.add_done_callback(lambda _t: self._wake.set())
        self._tasks[kind] = (version, task)

    async def _render(self, version: int, kind: str, eid: int) -> Frame | None:
        s = self.settings
        w, h = (s.width, s.height) if kind == "verify" else self._fast_size()
        cam = self.state.camera(w, h)
        t0 = time.perf_counter()
        hedge = None
        if kind == "fast":  # ask one more datacenter when one lags far behind the usual time
            hedge = max(HEDGE_FLOOR_S, HEDGE_FACTOR * self._fast_ms / 1e3)
        self._seq += 1
        seq = self._seq
        try:
            correct = s.correct if kind == "verify" else None
            opts = self.options
            if kind == "fast":
                opts = fast_options(opts, self.interactive_tau)
            res = await self.client.view(
                cam,
                mode=kind,
                hedge_after=hedge,
                correct=correct,
                options=opts,
                on_report=self._reporter(seq),
            )
        except NotEnoughShares as exc:
            self.board.update(failed_reports(exc), seq)
            await self.on_status(self.status_message(f"no frame: {exc}"))
            return None
        except Exception as exc:  # the loop must survive any failed frame; say why
            await self.on_status(self.status_message(f"frame failed: {type(exc).__name__}: {exc}"))
            return None
        ms = (time.perf_counter() - t0) * 1e3
        if kind == "fast":
            self._fast_ms = 0.7 * self._fast_ms + 0.3 * ms
        self.board.update(res.reports, seq)
        if kind == "verify":  # fast frames cannot check: keep them off the suspects
            bad = {
                r.x for r in res.reports if r.tampering or r.status in ("invalid", "wrong volume")
            }
            self.client.avoid(bad)
        if kind == "fast" and w * h <= 160 * 160:  # small: a thread hop costs more
            rgb, png, xinfo = self._encode(res)
        else:
            rgb, png, xinfo = await asyncio.to_thread(self._encode, res)
        if kind == "fast":  # the whole frame as the rate sees it: request, recovery, PNG
            self.quality.observe(max(w, h), (time.perf_counter() - t0) * 1e3)
        return Frame(
            seq,
            kind,
            version,
            eid,
            cam,
            rgb,
            res.recovery.opacity,
            png,
            guarantee_of(res),
            self.board.to_json(),
            ms,
            res.summary(),
            res,
            opts,
            xinfo,
        )

    def _reporter(self, seq: int) -> Callable[[DatacenterReport], None]:
        """``on_report`` for frame ``seq``: a datacenter that failed shows at once."""

        def on_report(r: DatacenterReport) -> None:
            if r.status in ("ok", "cancelled", "not asked"):
                return  # the frame's own update says these, with slow/answered
            before = {row.x: row.state for row in self.board.rows()}.get(r.x)
            self.board.update([r], seq)
            after = {row.x: row.state for row in self.board.rows()}.get(r.x)
            if after != before:
                fut = asyncio.ensure_future(self.on_status(self.status_message()))
                self._sends.add(fut)
                fut.add_done_callback(self._sends.discard)

        return on_report

    def _encode(self, res: ViewResult) -> tuple[np.ndarray, bytes, dict[str, Any] | None]:
        rec = res.recovery
        if isinstance(rec, XRayRecovery) and rec.ray_sum is not None:
            rgb, info = self.xray.apply(rec)
            return rgb, encode_png(rgb), info
        rgb = over_background(res.rgb, res.alpha, self.settings.background)
        return rgb, encode_png(rgb), None

    def _xray_event(self, msg: dict[str, Any]) -> None:
        """New window/level/transmission/colour map: re-render the last frame's picture
        here, from its recovered ray sum — no request to any datacenter."""
        x = self.xray
        window, level = x.window, x.level
        if msg.get("auto"):
            window = level = None
        if "window" in msg:
            window = _num(msg, "window")
            if not window > 0:
                raise ValueError("window must be positive")
        if "level" in msg:
            level = _num(msg, "level")
        cmap = str(msg.get("colormap", x.colormap))
        if cmap not in COLORMAPS:
            raise ValueError(f"colour map must be one of {COLORMAPS}")
        transmission = bool(msg.get("transmission", x.transmission))
        if transmission != x.transmission and "window" not in msg:
            window = level = None  # another quantity: back to its auto window
        self.xray = XRayDisplay(window, level, transmission, cmap)
        last = self.last
        if last is None or not isinstance(last.result.recovery, XRayRecovery):
            return
        rgb, png, info = self._encode(last.result)
        self.eid = int(msg.get("eid", self.eid))
        self.last = frame = replace(last, rgb=rgb, png=png, xray=info, eid=self.eid)
        task: asyncio.Future[None] = asyncio.ensure_future(self.on_frame(frame))
        self._sends.add(task)
        task.add_done_callback(self._sends.discard)

    def status_message(self, error: str = "") -> dict[str, Any]:
        return {"t": "status", "status": self.board.to_json(), "error": error[:2000]}

    # -- liveness -----------------------------------------------------------------------

    async def _prober(self) -> None:
        while True:
            await asyncio.sleep(self.settings.probe_s)
            try:
                seen = await self.client.probe()
            except Exception as exc:  # noqa: BLE001 - the probe must never stop the viewer
                await self.on_status(self.status_message(f"probe failed: {exc}"))
                continue
            changed = {x: why for x, why in seen.items() if self._probe_seen.get(x) != why}
            first = not self._probe_seen
            self._probe_seen = seen
            if not changed or first and not any(seen.values()):
                continue
            rows = {r.x: r for r in self.board.rows()}
            for x, why in changed.items():
                if why:
                    self.board.mark(x, "down", why, self._seq)
                elif rows[x].state == "down":
                    self.board.mark(x, "reachable", "health check answers again", self._seq)
            await self.on_status(self.status_message())
            if self.settled:  # re-check the image with the new set of datacenters
                self._done.pop("verify", None)
                self._wake.set()


def _num(msg: dict[str, Any], key: str) -> float:
    v = float(msg.get(key, 0.0))
    if not math.isfinite(v):
        raise ValueError(f"{key} must be finite")
    return v
