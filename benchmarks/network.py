"""End-to-end frames through 5 local datacenter processes against in-process renders.

What is measured (issue 4): a 256³ volume (bonsai from the shared data, or a 256³ Shepp-Logan
phantom when it is absent) shared with SR-MPVR (3, 5) (``--scheme`` for the others), the 5
share volumes uploaded to 5 real ``sharecast datacenter`` processes on loopback, then frames
at 512² through the network in **fast** mode (k share images, opacity from one) and **verify**
mode (all n, each with opacity, robust decoding), alternated round by round
(``_harness.compare``) with the **anchor**: the in-process ``render_share`` of the same share
volumes for the same view, k of them for fast mode and n for verify mode, one after another
in this process (each render uses every core). The datacenters share this machine's cores,
so that sum is the anchor; the target is end-to-end ≤ 1.2 × that sum + 30 ms (network,
packing, unpacking and recovery must cost little). Concurrent renders in separate processes
keep the cores busier than one parallel kernel at a time, so the ratio can be below 1.
Reported: fps (1 / median), latency median and p95, the datacenters' own render times
(``X-Render-Ms``), wire bytes per frame, and the ratio.

Load: 8 concurrent clients (asyncio, one :class:`AsyncClient` each) for 30 s in verify mode:
frames, errors (any exception, or any datacenter not answering ``ok``, or an unverified
image), latency, and the resident memory of every datacenter and of the client process
sampled each second during the run and, idle, just before and after it (after an untimed
warm-up burst of the same load, and after ``gc.collect()`` + glibc ``malloc_trim``):
"steady" when the idle memory after the run exceeds the idle memory before it by less than
5 % or 32 MiB (what 8 frames in flight hold comes and goes; a leak stays).

``--quick``: a 64³ phantom at 128², 3 rounds, 2 clients for 5 s.
"""

from __future__ import annotations

import asyncio
import ctypes
import gc
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import OUT_DIR, common_parser, compare, dump_json, print_table, quantile  # noqa: E402

# bonsai transfer function of render_vs_vtk.py (data units, uint8 CT of a bonsai tree)
BONSAI_COLOR = (
    (0.0, 0.10, 0.35, 0.10),
    (50.0, 0.20, 0.60, 0.15),
    (90.0, 0.35, 0.70, 0.20),
    (120.0, 0.55, 0.35, 0.15),
    (200.0, 0.80, 0.60, 0.40),
    (255.0, 0.90, 0.90, 0.85),
)
BONSAI_OPACITY = ((0.0, 0.0), (40.0, 0.0), (60.0, 0.08), (100.0, 0.3), (140.0, 0.7), (255.0, 0.9))
MiB = 1 << 20


def load_rgba(data: Path, quick: bool):
    """(RGBA volume, description, orbit up axis)."""
    from sharecast.classify import TransferFunction, classify
    from sharecast.volume import load_volume, shepp_logan_phantom

    path = data / "bonsai" / "bonsai_256x256x256_uint8.raw.gz"
    if not quick and path.exists():
        vol = load_volume(path, spacing=(1.0, 1.0, 1.0))
        tf = TransferFunction(
            color=BONSAI_COLOR, opacity=BONSAI_OPACITY, units="data", name="bonsai-bench"
        )
        return classify(vol, tf), f"bonsai 256³ ({path.name})", "+y"
    n = 64 if quick else 256
    why = "quick" if quick else f"{path} absent"
    return (
        classify(shepp_logan_phantom(n), "colour-coded"),
        f"Shepp-Logan phantom {n}³ ({why})",
        "+z",
    )


def trim_heap() -> None:
    """Collect garbage and hand freed heap back to the OS (glibc ``malloc_trim``), so an idle
    RSS sample shows what is held, not what the allocator keeps cached for reuse."""
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


def rss_mib(pid: int) -> float:
    """Resident set size of a process, MiB (Linux /proc)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


async def load_test(
    manifest,
    client_kw: dict,
    views,
    *,
    clients: int,
    seconds: float,
    mode: str,
    pids: dict[str, int],
    warmup_s: float,
) -> dict:
    from sharecast.net import AsyncClient

    if warmup_s > 0:  # the same load, untimed: connections, allocator working set
        await load_test(
            manifest,
            client_kw,
            views,
            clients=clients,
            seconds=warmup_s,
            mode=mode,
            pids={},
            warmup_s=0,
        )
    stop = time.monotonic() + seconds
    lat: list[float] = []
    errors: list[str] = []
    mem: dict[str, list[float]] = {name: [] for name in pids}

    async def worker(i: int) -> int:
        frames = 0
        async with AsyncClient(manifest, timeout=600.0, **client_kw) as c:
            j = i
            while time.monotonic() < stop:
                t0 = time.perf_counter()
                try:
                    r = await c.view(views[j % len(views)], mode=mode)
                    bad = [f"{d.x}:{d.status}" for d in r.reports if d.status != "ok"]
                    if mode == "verify" and (bad or not r.verified):
                        errors.append(f"client {i}: {bad} verified={r.verified}")
                except Exception as exc:  # noqa: BLE001 - every failure is counted
                    errors.append(f"client {i}: {type(exc).__name__}: {exc}")
                lat.append(time.perf_counter() - t0)
                frames += 1
                j += clients
        return frames

    async def sampler() -> None:
        while time.monotonic() < stop:
            for name, pid in pids.items():
                mem[name].append(rss_mib(pid))
            await asyncio.sleep(1.0)

    trim_heap()
    before = {name: rss_mib(pid) for name, pid in pids.items()}
    t0 = time.perf_counter()
    counts = await asyncio.gather(*(worker(i) for i in range(clients)), sampler())
    wall = time.perf_counter() - t0
    await asyncio.sleep(1.0)
    trim_heap()
    after = {name: rss_mib(pid) for name, pid in pids.items()}
    frames = sum(counts[:-1])
    steady = {}
    for name, xs in mem.items():
        xs = [x for x in xs if x == x] or [float("nan")]
        half = max(1, len(xs) // 2)
        retained = after[name] - before[name]
        steady[name] = {
            "idle_before_mib": before[name],
            "idle_after_mib": after[name],
            "retained_mib": retained,
            "peak_mib": max(xs),
            "peak_first_half_mib": max(xs[:half]),
            "peak_second_half_mib": max(xs[half:]),
            "steady": retained < max(32.0, 0.05 * before[name]),
        }
    return {
        "clients": clients,
        "seconds": wall,
        "mode": mode,
        "frames": frames,
        "fps": frames / wall,
        "errors": len(errors),
        "error_samples": errors[:5],
        "latency_median_s": statistics.median(lat) if lat else None,
        "latency_p95_s": quantile(lat, 0.95) if lat else None,
        "memory": steady,
    }


def main(argv: list[str] | None = None) -> int:
    p = common_parser(__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=None, help="image side (default 512; quick 128)")
    p.add_argument("--scheme", choices=["mpvr", "msss", "rss"], default="mpvr")
    p.add_argument("--clients", type=int, default=None, help="load clients (default 8)")
    p.add_argument("--load-seconds", type=float, default=None, help="load duration (30)")
    p.add_argument("--load-mode", choices=["verify", "fast"], default="verify")
    args = p.parse_args(argv)
    size = args.size or (128 if args.quick else 512)
    runs = args.runs or (3 if args.quick else 9)
    clients = args.clients or (2 if args.quick else 8)
    seconds = args.load_seconds or (5.0 if args.quick else 30.0)

    from sharecast.net import Client, manifest_for, start_datacenters, upload_shares
    from sharecast.render import Geometry, PreparedOpacity, orbit
    from sharecast.schemes import default_params, recover, render_share, share_volume

    rgba, source, up = load_rgba(args.data, args.quick)
    params = default_params(args.scheme)
    k, n = params.k, params.n
    print(
        f"volume: {source}; {params.describe()}; {size}² images; {os.cpu_count()} CPUs", flush=True
    )
    t0 = time.perf_counter()
    shares = share_volume(rgba, params, volume_id="bench")
    share_s = time.perf_counter() - t0
    prep = PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
    views = [
        orbit(
            rgba.alpha.shape,
            rgba.spacing,
            rgba.origin,
            azimuth=60.0 + 23.0 * i,
            elevation=15.0,
            width=size,
            height=size,
            up=up,
        )
        for i in range(8)
    ]
    out: dict = {
        "volume": source,
        "scheme": params.describe(),
        "image": [size, size],
        "datacenters": n,
        "k": k,
        "share_s": share_s,
    }
    with tempfile.TemporaryDirectory(prefix="sharecast-net-bench-") as tmp:
        t0 = time.perf_counter()
        dcs = start_datacenters(
            n,
            tmp,
            timeout=300.0,
            extra_args=[
                "--log-level",
                "warning",
                "--max-queue",
                "64",
                "--queue-wait",
                "600",
                "--per-client",
                "64",
            ],
        )
        out["start_s"] = time.perf_counter() - t0
        try:
            t0 = time.perf_counter()
            ups = upload_shares(shares, dcs.endpoints, dcs.owner_key, ca=dcs.ca)
            out["upload_s"] = time.perf_counter() - t0
            out["upload_mib"] = sum(u.nbytes for u in ups) / MiB
            print(
                f"started {n} datacenters in {out['start_s']:.1f} s; uploaded "
                f"{out['upload_mib']:.0f} MiB in {out['upload_s']:.1f} s",
                flush=True,
            )
            manifest = manifest_for(shares[0], params, shares[0].volume_id, ups, dcs.owner_key)
            client_kw = {"key": dcs.client_key, "owner_key": dcs.owner_public, "ca": dcs.ca}
            state = {"i": -1}
            last: dict = {}

            def view():
                return views[state["i"] % len(views)]

            def local_k():
                state["i"] += 1  # the first candidate of a round picks the round's view
                for sv in shares[:k]:
                    render_share(sv, view(), prepared=prep)

            def local_n():
                for sv in shares:
                    render_share(sv, view(), prepared=prep)

            with Client(manifest, timeout=600.0, **client_kw) as client:
                frames: dict[str, list] = {"fast": [], "verify": []}

                def net(mode):
                    def go():
                        r = client.view(view(), mode=mode)
                        frames[mode].append(r)
                        last[mode] = r

                    return go

                cmp = compare(
                    {
                        f"in-process {k} renders": local_k,
                        "network fast": net("fast"),
                        f"in-process {n} renders": local_n,
                        "network verify": net("verify"),
                    },
                    runs=runs,
                    warmup=args.warmup,
                    meta={"volume": source, "image": size, "scheme": args.scheme},
                )
                # correctness, outside the timing: the network image is the in-process one
                v = client.view(views[0], mode="verify")
                local = [render_share(sv, views[0], prepared=prep) for sv in shares]
                same = bool(np.array_equal(v.rgb, recover(local).rgb))
            print_table(cmp, f"{source}, {size}², {params.describe()}")
            res: dict = {}
            for mode, anchor_name, need in (
                ("fast", f"in-process {k} renders", k),
                ("verify", f"in-process {n} renders", n),
            ):
                tnet, tloc = cmp[f"network {mode}"], cmp[anchor_name]
                rs = frames[mode][-runs:]
                server = [sum(d.render_ms or 0 for d in r.reports if d.status == "ok") for r in rs]
                target = 1.2 * tloc.median + 0.030
                res[mode] = {
                    "fps": 1.0 / tnet.median,
                    "latency_median_s": tnet.median,
                    "latency_p95_s": quantile(tnet.times, 0.95),
                    "anchor_sum_of_renders_s": tloc.median,
                    "renders": need,
                    "ratio_to_anchor": tnet.median / tloc.median,
                    "target_s": target,
                    "meets_target": tnet.median <= target,
                    "server_render_ms_sum_median": statistics.median(server),
                    "bytes_per_frame": rs[-1].bytes_received,
                    "bits_per_pixel": rs[-1].bits_per_pixel,
                }
            out.update(comparison=cmp, modes=res, network_equals_in_process=same)
            for mode, r in res.items():
                print(
                    f"{mode:>6}: {r['fps']:.2f} fps, latency median "
                    f"{r['latency_median_s'] * 1e3:.0f} ms, "
                    f"p95 {r['latency_p95_s'] * 1e3:.0f} ms; anchor (sum of "
                    f"{r['renders']} renders) {r['anchor_sum_of_renders_s'] * 1e3:.0f} ms; "
                    f"ratio {r['ratio_to_anchor']:.3f}; target ≤ {r['target_s'] * 1e3:.0f} ms: "
                    f"{'met' if r['meets_target'] else 'NOT met'}; datacenters' render "
                    f"times (overlapping) sum to {r['server_render_ms_sum_median']:.0f} ms; "
                    f"{r['bytes_per_frame'] / MiB:.2f} MiB/frame "
                    f"({r['bits_per_pixel']:.1f} bits/pixel)",
                    flush=True,
                )
            print(f"network image == in-process recovery: {same}", flush=True)
            pids = {f"dc{d.index}": d.proc.pid for d in dcs}
            pids["client"] = os.getpid()
            print(f"load: {clients} clients, {seconds:g} s, {args.load_mode} mode ...", flush=True)
            load = asyncio.run(
                load_test(
                    manifest,
                    client_kw,
                    views,
                    clients=clients,
                    seconds=seconds,
                    mode=args.load_mode,
                    pids=pids,
                    warmup_s=2.0 if args.quick else 10.0,
                )
            )
            out["load"] = load
            mem = ", ".join(
                f"{name} idle {m['idle_before_mib']:.0f} -> "
                f"{m['idle_after_mib']:.0f} MiB (peak {m['peak_mib']:.0f})"
                for name, m in load["memory"].items()
            )
            print(
                f"load: {load['frames']} frames in {load['seconds']:.1f} s "
                f"({load['fps']:.2f} fps), {load['errors']} errors, latency median "
                f"{(load['latency_median_s'] or 0) * 1e3:.0f} ms, p95 "
                f"{(load['latency_p95_s'] or 0) * 1e3:.0f} ms; memory {mem}; steady: "
                f"{all(m['steady'] for m in load['memory'].values())}",
                flush=True,
            )
            if load["error_samples"]:
                print("  errors:", *load["error_samples"], sep="\n    ")
        finally:
            dcs.stop()
    path = dump_json(args.json or OUT_DIR / "network.json", out)
    print(f"figures -> {path}")
    ok = same and out["load"]["errors"] == 0
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
