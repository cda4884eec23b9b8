"""The interactive viewer under a scripted drag, driven through its WebSocket protocol as the
page drives it (issue 10).

For each data set — the Shepp-Logan phantom (128³, colour-coded) and the UNC CT head
(``cthead``, ct-bone, from ``--data``) — the volume is published with SR-MPVR (3, 5) on 5
local ``sharecast datacenter`` processes (TLS, signed requests: :mod:`sharecast.viewer.demo`),
a viewer is started in this process (full size 512², target 12 frames/s), and a WebSocket
client in another process (as a browser is), with the page's token and Origin

1. waits for the first verify frame, drags for 1 s untimed (warm-up) and lets it settle;
2. drags for ``--seconds`` (10): an ``orbit`` event every 1/60 s (the browser's animation
   frame rate), 0.7° each, as the page sends them while the mouse button is held;
3. releases (``end``) and waits for the verify frame of the final camera; then
   ``--releases`` − 1 more times (default 5 releases in all) drags 1 s, releases and waits.

Printed per data set: event-to-frame latency (for every event: from sending it to the arrival
of the first frame that shows it, p50/p95; and for every frame: from the newest event it
shows), frames per second during the drag, the interactive sizes chosen (the last and the
spread), the time from release to the verified full-resolution frame (the median of the
releases, and their range), its guarantee.
``--min-size 192`` holds the interactive size at 192² or more (the frame rate it gives);
``--latency MS`` also caps the fast-frame time at MS / 1.5 (off: the frame rate decides).
``--dc-threads N`` sets each datacenter's render threads (``NUMBA_NUM_THREADS``; default 0:
numba's, one per core; five datacenters on two cores oversubscribe them, and 1 avoids that —
within the noise of a loaded machine in the runs so far). ``--dc-spin N`` sets the
datacenters' ``GOMP_SPINCOUNT``: they wait passively by default
(:func:`sharecast.net.server.passive_render_threads`); ``--dc-spin 300000`` is libgomp's
default without a wait policy (idle threads spin about 3 ms after every render), how they
ran before — the A/B of that change. ``--termination exact`` renders the settled frames at
the scheme's exact threshold instead of VTK's (``sharecast viewer --termination``).

``--overhead``: the per-request overhead of the fast-mode path instead — the 64³ phantom on
5 local datacenters, ``--runs`` fast frames at 32² (tiny renders) through the viewer's
client: the frame's time minus the slowest asked datacenter's own render time (X-Render-Ms:
render and encode), i.e. signing, TLS, HTTP, request validation, queueing, decoding,
checking and recovery, end to end.
Targets (issue 10, this 2-core machine shared by the 5 datacenters and the viewer):
≥ 10 frames/s at ≥ 192², p50 event-to-frame ≤ 100 ms, verified 512² ≤ 0.7 s after release
on the CT head. ``--quick``: the 64³ phantom only, 256², 3 s.
"""

from __future__ import annotations

import asyncio
import json
import multiprocessing
import statistics
import struct
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import common_parser, dump_json, quantile  # noqa: E402

RATE_HZ = 60.0
STEP = 0.7 / 180.0  # orbit per event, in the viewer's units (180° per image height)


def load(name: str, data: Path, quick: bool) -> tuple[Any, str, str]:
    """(volume, description, up axis)."""
    from sharecast.volume import load_volume, shepp_logan_phantom

    if name == "phantom":
        n = 64 if quick else 128
        return shepp_logan_phantom(n), f"Shepp-Logan phantom {n}³", "+z"
    path = data / "cthead" / "cthead_256x256x113_uint16_be.raw.gz"
    if not path.exists():
        raise FileNotFoundError(f"{path} (the CT head; --data DIR)")
    vol = load_volume(path, dims=(256, 256, 113), dtype=">u2", spacing=(1.0, 1.0, 2.0))
    return vol, "UNC CT head 256×256×113", "-z"


async def drive(page_url: str, seconds: float, releases: int = 5) -> dict[str, Any]:
    import websockets

    url = page_url.replace("http://", "ws://").replace("/?", "/ws?")
    origin = page_url.split("/?", 1)[0]
    sent: dict[int, float] = {}
    frames: list[dict[str, Any]] = []
    eid = 0
    async with websockets.connect(url, origin=origin, max_size=1 << 24) as ws:  # type: ignore[arg-type]

        async def reader() -> None:
            async for m in ws:
                if isinstance(m, bytes):
                    n = struct.unpack(">I", m[:4])[0]
                    h = json.loads(m[4 : 4 + n])
                    h["arrived"] = time.perf_counter()
                    frames.append(h)

        task = asyncio.create_task(reader())

        async def wait_verify(after_eid: int, timeout: float = 60.0) -> dict[str, Any]:
            t_end = time.perf_counter() + timeout
            while time.perf_counter() < t_end:
                for f in reversed(frames):
                    if f["kind"] == "verify" and f["eid"] >= after_eid:
                        return f
                await asyncio.sleep(0.002)
            raise TimeoutError("no verify frame")

        async def drag(duration: float) -> tuple[float, float]:
            nonlocal eid
            t0 = time.perf_counter()
            i = 0
            while (now := time.perf_counter()) - t0 < duration:
                eid += 1
                sent[eid] = now
                await ws.send(json.dumps({"t": "orbit", "dx": STEP, "dy": 0.0, "eid": eid}))
                i += 1
                await asyncio.sleep(max(0.0, t0 + i / RATE_HZ - time.perf_counter()))
            return t0, time.perf_counter()

        await wait_verify(0)
        await drag(1.0)  # warm-up
        eid += 1
        await ws.send(json.dumps({"t": "end", "eid": eid}))
        await wait_verify(eid)
        first_eid = eid + 1
        n0 = len(frames)
        t0, t1 = await drag(seconds)
        eid += 1
        t_release = time.perf_counter()
        sent[eid] = t_release
        await ws.send(json.dumps({"t": "end", "eid": eid}))
        final = await wait_verify(eid)
        main_eid, n1 = eid, len(frames)
        settled = [(final, t_release)]
        for _ in range(releases - 1):  # more releases, each after a 1 s drag
            await drag(1.0)
            eid += 1
            t_rel = time.perf_counter()
            await ws.send(json.dumps({"t": "end", "eid": eid}))
            settled.append((await wait_verify(eid), t_rel))
        task.cancel()
    release_s = [f["arrived"] - t for f, t in settled]
    run = frames[n0:n1]  # the main drag and its release
    fast = [f for f in run if f["kind"] == "fast" and f["arrived"] <= t1 + 0.5]
    in_drag = [f for f in fast if t0 <= f["arrived"] <= t1]
    per_event = []
    for e in range(first_eid, main_eid):
        shown = next((f for f in run if f["eid"] >= e), None)
        if shown is not None:
            per_event.append((shown["arrived"] - sent[e]) * 1e3)
    per_frame = [(f["arrived"] - sent[f["eid"]]) * 1e3 for f in fast if f["eid"] in sent]
    sizes = [f["width"] for f in in_drag]
    return {
        "events": main_eid - first_eid,
        "frames_in_drag": len(in_drag),
        "fps": len(in_drag) / (t1 - t0),
        "event_to_frame_ms": {
            "p50": quantile(per_event, 0.5),
            "p95": quantile(per_event, 0.95),
        },
        "newest_event_to_frame_ms": {
            "p50": quantile(per_frame, 0.5),
            "p95": quantile(per_frame, 0.95),
        },
        "size_last": sizes[-1] if sizes else None,
        "size_median": statistics.median(sizes) if sizes else None,
        "size_min": min(sizes, default=None),
        "size_max": max(sizes, default=None),
        "fast_frame_ms_median": statistics.median(f["elapsed_ms"] for f in in_drag)
        if in_drag
        else None,
        "datacenter_render_ms_median": _median(
            r["render_ms"]
            for f in in_drag
            for r in f["status"]
            if r["frame"] == f["seq"] and r["render_ms"] is not None
        ),
        "release_to_verified_s": statistics.median(release_s),  # median of the releases
        "release_to_verified_all_s": release_s,
        "verified_size": final["width"],
        "verified_ms": statistics.median(f["elapsed_ms"] for f, _ in settled),
        "guarantee": final["guarantee"]["level"],
        "guarantees": sorted({f["guarantee"]["level"] for f, _ in settled}),
    }


def _drive_in_child(page_url: str, seconds: float, releases: int) -> dict[str, Any]:
    return asyncio.run(drive(page_url, seconds, releases))


def _median(values: Any) -> float | None:
    v = list(values)
    return statistics.median(v) if v else None


def dc_env(args: Any) -> dict[str, str] | None:
    """The datacenters' extra environment: render threads, OpenMP spin count."""
    env = {}
    if args.dc_threads:
        env["NUMBA_NUM_THREADS"] = str(args.dc_threads)
    if args.dc_spin is not None:
        env["GOMP_SPINCOUNT"] = str(args.dc_spin)
    return env or None


def run_one(name: str, args: Any) -> dict[str, Any]:
    from sharecast.viewer import Settings, ViewerServer
    from sharecast.viewer.demo import local_volume

    vol, desc, up = load(name, args.data, args.quick)
    size = 256 if args.quick else 512
    print(f"\n== {desc}: publishing on 5 local datacenters ...", flush=True)
    with tempfile.TemporaryDirectory(prefix="sharecast-bench-viewer-") as tmp:
        with local_volume(tmp, volume=vol, up=up, env=dc_env(args)) as demo:
            settings = Settings(
                width=size,
                height=size,
                target_fps=args.fps,
                target_latency_ms=args.latency,
                min_size=min(args.min_size, size),
                up=up,
                termination=args.termination,
            )
            with ViewerServer(demo.manifest, demo.creds, settings) as viewer:
                seconds = 3.0 if args.quick else args.seconds
                # the driver is another process, as a browser is (no shared interpreter lock)
                ctx = multiprocessing.get_context("spawn")
                with ctx.Pool(1) as pool:
                    out = pool.apply(_drive_in_child, (viewer.url, seconds, args.releases))
            # renders the datacenters withdrew: queued for a request whose client went away
            out["renders_withdrawn"] = sum(
                p.log_path.read_text(errors="replace").count("withdrawn: the client went away")
                for p in demo.datacenters
            )
    out["dataset"] = desc
    out["dc_threads"] = args.dc_threads
    out["dc_spincount"] = args.dc_spin
    out["termination"] = args.termination
    out["full_size"] = size
    return out


async def _overhead(demo: Any, runs: int, size: int) -> dict[str, Any]:
    from sharecast.viewer._netclient import FrameClient

    fc = await asyncio.to_thread(FrameClient, demo.manifest, demo.creds)
    cam = fc.camera(azimuth=30, elevation=15, width=size, height=size)
    total, render, per_dc = [], [], []
    try:
        for i in range(runs + 5):
            t0 = time.perf_counter()
            res = await fc.view(cam, mode="fast")
            ms = (time.perf_counter() - t0) * 1e3
            ok = [r for r in res.reports if r.status == "ok" and r.render_ms is not None]
            if i < 5 or not ok:  # warm-up: connections, caches
                continue
            total.append(ms)
            render.append(max(float(r.render_ms or 0.0) for r in ok))
            per_dc += [(r.elapsed_ms or 0.0) - (r.render_ms or 0.0) for r in ok]
    finally:
        await fc.aclose()
    med = statistics.median
    return {
        "size": size,
        "frames": len(total),
        "frame_ms_median": med(total),
        "slowest_render_ms_median": med(render),
        "overhead_ms_median": med(t - r for t, r in zip(total, render, strict=True)),
        "per_request_elapsed_minus_render_ms_median": med(per_dc),
    }


def overhead(runs: int, size: int = 32, env: dict[str, str] | None = None) -> dict[str, Any]:
    from sharecast.viewer.demo import local_volume
    from sharecast.volume import shepp_logan_phantom

    with tempfile.TemporaryDirectory(prefix="sharecast-bench-overhead-") as tmp:
        with local_volume(tmp, volume=shepp_logan_phantom(64), env=env) as demo:
            out = asyncio.run(_overhead(demo, runs, size))
    print(
        f"fast frame {size}² through 5 local datacenters (TLS), {out['frames']} frames: "
        f"{out['frame_ms_median']:.1f} ms median, of which the slowest asked datacenter's "
        f"own render {out['slowest_render_ms_median']:.1f} ms -> overhead "
        f"{out['overhead_ms_median']:.1f} ms per frame; per request (elapsed - render) "
        f"{out['per_request_elapsed_minus_render_ms_median']:.1f} ms"
    )
    return out


def report(r: dict[str, Any]) -> None:
    e, n = r["event_to_frame_ms"], r["newest_event_to_frame_ms"]
    print(
        f"{r['dataset']}: {r['events']} drag events, {r['frames_in_drag']} fast frames "
        f"(render threads per datacenter: {r['dc_threads'] or 'numba default'}; idle threads "
        f"{'spin ' + str(r['dc_spincount']) if r['dc_spincount'] is not None else 'passive'}; "
        f"settled frames' termination: {r['termination']})"
    )
    print(f"  frames/s during the drag        {r['fps']:.1f}")
    print(
        f"  interactive size chosen         last {r['size_last']}², median "
        f"{r['size_median']}², range {r['size_min']}–{r['size_max']} "
        f"(fast frame {r['fast_frame_ms_median']:.0f} ms median, of which the datacenters' "
        f"own render {r['datacenter_render_ms_median'] or 0:.0f} ms)"
    )
    print(f"  event-to-frame (every event)    p50 {e['p50']:.0f} ms, p95 {e['p95']:.0f} ms")
    print(f"  newest event in frame → frame   p50 {n['p50']:.0f} ms, p95 {n['p95']:.0f} ms")
    rel = r["release_to_verified_all_s"]
    print(
        f"  release → verified {r['verified_size']}²      {r['release_to_verified_s']:.2f} s "
        f"median of {len(rel)} releases (range {min(rel):.2f}–{max(rel):.2f} s; "
        f"{'/'.join(r['guarantees'])}; verify frame {r['verified_ms']:.0f} ms median)"
    )
    print(f"  renders withdrawn (client gone)  {r['renders_withdrawn']}")


def main(argv: list[str] | None = None) -> int:
    p = common_parser(__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=10.0, help="drag duration (default 10)")
    p.add_argument("--fps", type=float, default=12.0, help="target frame rate (default 12)")
    p.add_argument(
        "--latency",
        type=float,
        default=None,
        help="also cap the event-to-frame latency at MS (default: off, the frame rate decides)",
    )
    p.add_argument(
        "--overhead", action="store_true", help="measure the per-request overhead instead"
    )
    p.add_argument(
        "--dc-threads",
        type=int,
        default=0,
        help="render threads per datacenter (NUMBA_NUM_THREADS; default 0: numba's, one per "
        "core; 1: five datacenters share the cores without oversubscribing them)",
    )
    p.add_argument(
        "--dc-spin",
        type=int,
        default=None,
        metavar="N",
        help="GOMP_SPINCOUNT for the datacenters: how long idle render threads spin before "
        "they sleep (default: none, the datacenters wait passively; 300000, libgomp's "
        "default without a wait policy, about 3 ms, is how they ran before)",
    )
    p.add_argument(
        "--releases",
        type=int,
        default=5,
        help="releases timed: after the drag, and after each further 1 s drag (default 5)",
    )
    p.add_argument(
        "--termination",
        default="vtk",
        choices=["vtk", "exact"],
        help="the settled frames' ray termination (viewer --termination; default vtk)",
    )
    p.add_argument(
        "--min-size", type=int, default=96, help="smallest interactive size (default 96)"
    )
    p.add_argument(
        "--datasets", nargs="+", default=["phantom", "cthead"], choices=["phantom", "cthead"]
    )
    args = p.parse_args(argv)
    if args.overhead:
        out = overhead(args.runs if args.runs else 60, env=dc_env(args))
        out["dc_spincount"] = args.dc_spin
        if args.json:
            dump_json(args.json, {"viewer_overhead": out})
        return 0
    names = ["phantom"] if args.quick else args.datasets
    results = {}
    for name in names:
        try:
            results[name] = run_one(name, args)
        except FileNotFoundError as exc:
            print(f"{name}: skipped: {exc}")
            continue
        report(results[name])
    if args.json:
        dump_json(args.json, {"viewer": results})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
