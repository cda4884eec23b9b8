"""Clinical-size volumes end to end (issue 12): ``sharecast share`` on 512×512×N int16 CT
volumes resampled from the CT head, streamed (the default) against the whole-volume path
(``--dense``) in the same run.

For each size and scheme it runs ``sharecast share`` in a subprocess and reports wall
time, µs per voxel, the subprocess's peak RSS (its own ``VmHWM``, polled), bytes on disk
per share (datacenter), and bytes per non-empty voxel (opacity > 0, public) per
datacenter.  The volumes are written as raw files into a temporary folder
(never into the project) and removed at the end; the CT head comes from ``--data``
(``cthead/cthead_256x256x113_uint16_be.raw.gz``), and the benchmark says so and skips
when it is absent.

Stages (``--stages``): ``share``, then the datacenter half: ``publish`` (``sharecast
publish --shares`` of that folder to n local datacenter processes: upload time, owner and
datacenter peak RSS, bytes on disk per datacenter) and ``view`` (fast and verify frames,
first and steady, through the client; datacenter peak RSS while rendering). Each stage
is a function ``stage_NAME(ctx, case) -> dict`` registered in :data:`STAGES`; each gets
the share folder the ``share`` stage left.

Run (the figures in README.md / SECURITY.md)::

    .venv/bin/python benchmarks/large_volume.py --json benchmarks/out/large_volume.json
    .venv/bin/python benchmarks/large_volume.py --quick          # 128² × 64, a smoke run
    .venv/bin/python benchmarks/large_volume.py --sizes 512 --schemes mpvr \
        --dense-sizes "" --stages share,publish,view       # the clinical run, end to end
"""

from __future__ import annotations

import gzip
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import common_parser, dump_json, environment  # noqa: E402

CTHEAD = "cthead/cthead_256x256x113_uint16_be.raw.gz"
SCHEMES = ("mpvr", "msss", "rss", "xray")


@dataclass
class Context:
    """What every stage sees: the temporary folder, the options, the results so far."""

    tmp: Path
    args: Any
    results: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class Case:
    """One volume file and one scheme, shared one way (``mode``: streamed or dense)."""

    volume: Path
    shape: tuple[int, int, int]
    spacing: tuple[float, float, float]
    scheme: str
    mode: str
    out: Path


def build_volume(data: Path, shape: tuple[int, int, int], dest: Path) -> tuple[Path, Any]:
    """A CT-like int16 volume (HU ≈ stored − 1024) of ``shape`` (nz, ny, nx), trilinearly
    resampled from the CT head, written slab by slab as ``dest/ct_NXxNYxNZ_int16.raw``.
    Returns the path and the spacing (x, y, z) that keeps the head's physical size."""
    src_path = data / CTHEAD
    with gzip.open(src_path, "rb") as g:
        src = np.frombuffer(g.read(), dtype=">u2").reshape(113, 256, 256).astype(np.float32)
    nz, ny, nx = shape
    sz, sy, sx = src.shape

    def axis(n_out: int, n_in: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pos = np.linspace(0.0, n_in - 1.0, n_out)
        i0 = np.floor(pos).astype(np.int64)
        i1 = np.minimum(i0 + 1, n_in - 1)
        return i0, i1, (pos - i0).astype(np.float32)

    yi0, yi1, yw = axis(ny, sy)
    xi0, xi1, xw = axis(nx, sx)
    zi0, zi1, zw = axis(nz, sz)
    # x-y first (all source planes, 2× in each axis), then z, one output slab at a time
    xy = src[:, yi0] * (1 - yw)[None, :, None] + src[:, yi1] * yw[None, :, None]
    xy = xy[:, :, xi0] * (1 - xw)[None, None, :] + xy[:, :, xi1] * xw[None, None, :]
    path = dest / f"ct_{nx}x{ny}x{nz}_int16.raw"
    out = np.memmap(path, dtype="<i2", mode="w+", shape=shape)
    for z0 in range(0, nz, 64):
        z1 = min(nz, z0 + 64)
        w = zw[z0:z1][:, None, None]
        slab = xy[zi0[z0:z1]] * (1 - w) + xy[zi1[z0:z1]] * w
        out[z0:z1] = np.clip(np.rint(slab) - 1024, -1024, 32767).astype(np.int16)
    out.flush()
    del out
    spacing = (1.0 * sx / nx, 1.0 * sy / ny, 2.0 * (sz - 1) / max(1, nz - 1))
    return path, spacing


def _vm_hwm(pid: int, field: str = "VmHWM") -> int:
    """``VmHWM`` (peak resident set; ``field="VmRSS"``: the current one) of a running
    process in bytes, or -1."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return -1


def run_measured(cmd: list[str], timeout: float) -> tuple[int, float, int, str, float]:
    """Run ``cmd``; return (exit status, wall s, peak RSS bytes, output tail, CPU s: user
    + system of that child, from ``os.wait4``).

    Peak RSS is the child's own ``VmHWM`` (``/proc/PID/status``, polled every 20 ms until
    it exits: a per-process high-water mark that starts afresh at ``exec``).  Not
    ``ru_maxrss``: on Linux ``exec`` carries the forking parent's mark into it."""
    t0 = time.perf_counter()
    log = tempfile.TemporaryFile()
    p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    deadline = t0 + timeout
    peak = -1
    while True:
        peak = max(peak, _vm_hwm(p.pid))
        pid, status, ru = os.wait4(p.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() > deadline:
            p.kill()
            pid, status, ru = os.wait4(p.pid, 0)
            break
        time.sleep(0.02)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    log.seek(0)
    tail = log.read().decode(errors="replace")[-2000:]
    log.close()
    return p.returncode, wall, peak, tail, ru.ru_utime + ru.ru_stime


def stage_share(ctx: Context, case: Case) -> dict[str, Any]:
    """``sharecast share`` of the case (streamed, or ``--dense``): time, memory, bytes."""
    cmd = [
        sys.executable,
        "-m",
        "sharecast.cli",
        "share",
        str(case.volume),
        "--spacing",
        *(f"{s:.6g}" for s in case.spacing),
        "--scheme",
        case.scheme,
        "-o",
        str(case.out),
    ]
    if case.mode == "dense":
        cmd.append("--dense")
    else:
        cmd += ["--brick-size", str(ctx.args.brick_size)]
    rc, wall, rss, tail, cpu = run_measured(cmd, ctx.args.timeout)
    nvox = int(np.prod(case.shape))
    row: dict[str, Any] = {
        "stage": "share",
        "mode": case.mode,
        "brick_size": None if case.mode == "dense" else ctx.args.brick_size,
        "scheme": case.scheme,
        "shape_zyx": list(case.shape),
        "voxels": nvox,
        "exit": rc,
        "wall_s": round(wall, 2),
        "us_per_voxel": round(wall / nvox * 1e6, 3),
        "cpu_s": round(cpu, 2),
        "cpu_us_per_voxel": round(cpu / nvox * 1e6, 3),
        "peak_rss_gib": round(rss / 2**30, 3) if rss >= 0 else None,
    }
    if rc != 0:
        row["error"] = tail.strip().splitlines()[-1] if tail.strip() else f"exit {rc}"
        return row
    sizes = [f.stat().st_size for f in sorted(case.out.glob("share_*/share.bin"))]
    meta = json.loads((case.out / "params.json").read_text())
    fmt = meta.get("format", {})
    row["bytes_per_share"] = int(np.mean(sizes)) if sizes else None
    row["shares"] = len(sizes)
    nonzero = fmt.get("voxels_nonzero_opacity")
    if nonzero:
        row["nonzero_voxels"] = nonzero
        row["bytes_per_nonzero_voxel"] = round(row["bytes_per_share"] / nonzero, 3)
    if "bricks" in fmt:
        row["bricks_present"] = f"{fmt['bricks_present']}/{fmt['bricks']}"
    row["bytes_per_voxel"] = round(row["bytes_per_share"] / nvox, 3)
    return row


def csprng_comparison(values: int = 6_000_000, rounds: int = 3) -> dict[str, Any]:
    """Coefficient draws (SR-MPVR's q, 42 bits) from ``os.urandom`` (today's source) and
    from ChaCha20 keyed from ``os.urandom`` (the streamed path's), alternating; medians."""
    from sharecast.field._random import SystemRandomness
    from sharecast.schemes import default_params

    q = default_params("mpvr").q  # type: ignore[attr-defined]
    ids = np.arange(values // 2)
    srcs = {"os.urandom": SystemRandomness(fast=False), "chacha20": SystemRandomness()}
    for r in srcs.values():
        r.uniform(q, ids[:1000], 2)  # warm up (numba, OpenSSL)
    times: dict[str, list[float]] = {k: [] for k in srcs}
    for _ in range(rounds):
        for k, r in srcs.items():
            t0 = time.perf_counter()
            r.uniform(q, ids, 2)
            times[k].append(time.perf_counter() - t0)
    out = {k: round(values / float(np.median(v)) / 1e6, 1) for k, v in times.items()}
    return {"stage": "csprng", "M_values_per_s": out}


def _dir_bytes(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def stage_publish(ctx: Context, case: Case) -> dict[str, Any]:
    """``sharecast publish --shares`` of the share folder to n local datacenter processes
    (plain HTTP on loopback, ``--cache-mb`` as given): upload time, the owner's and every
    datacenter's peak RSS, bytes on disk per datacenter. Leaves the cluster running for
    the ``view`` stage (``ctx.cluster``)."""
    from sharecast.net import start_datacenters

    files = sorted(case.out.glob("share_*/share.bin"))
    n = len(files)
    row: dict[str, Any] = {"stage": "publish", "mode": case.mode, "scheme": case.scheme,
                           "shape_zyx": list(case.shape), "datacenters": n}  # fmt: skip
    root = ctx.tmp / f"dcs_{case.scheme}_{case.mode}_{case.shape[0]}"
    extra = ["--log-level", "warning", "--cache-mb", str(ctx.args.cache_mb)]
    dcs = start_datacenters(n, root, tls=False, extra_args=extra, timeout=900)
    ctx.cluster = dcs  # type: ignore[attr-defined]
    manifest = root / "m.json"
    cmd = [
        sys.executable,
        "-m",
        "sharecast.cli",
        "publish",
        "--shares",
        str(case.out),
        "--key",
        str(dcs.keys.owner_key_file),
        "--manifest",
        str(manifest),
        "--quiet",
    ]
    for ep in dcs.endpoints:
        cmd += ["--datacenter", ep]
    rc, wall, rss, tail, cpu = run_measured(cmd, ctx.args.timeout)
    row.update(exit=rc, upload_s=round(wall, 2), owner_peak_rss_gib=round(rss / 2**30, 3),
               owner_cpu_s=round(cpu, 2))  # fmt: skip
    if rc != 0:
        row["error"] = tail.strip().splitlines()[-1] if tail.strip() else f"exit {rc}"
        return row
    ctx.manifest = manifest  # type: ignore[attr-defined]
    row["sent_bytes"] = sum(f.stat().st_size for f in files)
    row["dc_peak_rss_gib"] = [round(_vm_hwm(d.proc.pid) / 2**30, 3) for d in dcs]
    disk = [_dir_bytes(d.store / "volumes") for d in dcs]
    row["dc_disk_bytes"] = disk
    nonzero = case_nonzero(case)
    if nonzero:
        row["dc_disk_bytes_per_nonzero_voxel"] = round(float(np.mean(disk)) / nonzero, 3)
    for meta_file in sorted((dcs[0].store / "volumes").glob("*/zarr.json")):
        meta = json.loads(meta_file.read_text())["attributes"]["sharecast"]
        b, held = int(meta.get("brick_size", 0)), int(meta.get("pool_brick", 0))
        if b and nonzero:  # how much of what is stored and held carries opacity
            row["stored_bricks"] = f"{meta['present']} of {b}³"
            row["nonzero_share_of_stored"] = round(nonzero / (meta["present"] * b**3), 3)
        if held and nonzero:
            row["held_bricks"] = f"{meta['pool_present']} of {held}³"
            row["nonzero_share_of_held"] = round(nonzero / (meta["pool_present"] * held**3), 3)
    return row


def case_nonzero(case: Case) -> int | None:
    try:
        fmt = json.loads((case.out / "params.json").read_text()).get("format", {})
    except OSError:
        return None
    v = fmt.get("voxels_nonzero_opacity")
    return int(v) if v else None


def stage_view(ctx: Context, case: Case) -> dict[str, Any]:
    """Frames of the published volume (512² pixels, orbit views) through the client in
    fast and verify mode: the first frame (bricks loaded lazily from the stores) and the
    median of the steady frames after it; every datacenter's peak RSS and the bytes per
    present-brick voxel it holds. Stops the cluster."""
    from sharecast.net import Client
    from sharecast.render import orbit

    dcs = getattr(ctx, "cluster", None)
    row: dict[str, Any] = {"stage": "view", "mode": case.mode, "scheme": case.scheme,
                           "shape_zyx": list(case.shape)}  # fmt: skip
    if dcs is None or not hasattr(ctx, "manifest"):
        row["error"] = "no published volume (run the publish stage first)"
        return row
    try:
        size = 128 if ctx.args.quick else 512
        sx, sy, sz = case.spacing
        nz, ny, nx = case.shape
        cams = [
            orbit((nz, ny, nx), (sx, sy, sz), (0.0, 0.0, 0.0), azimuth=30.0 + 7 * i,
                  elevation=15.0, width=size, height=size, up="-z")
            for i in range(ctx.args.frames + 1)
        ]  # fmt: skip
        idle = [_vm_hwm(d.proc.pid, "VmRSS") for d in dcs]  # before any brick is loaded
        row["dc_idle_rss_gib"] = [round(v / 2**30, 3) for v in idle]
        with Client(ctx.manifest, key=dcs.client_key, owner_key=dcs.owner_public) as c:
            for mode in ("fast", "verify"):
                times = []
                for cam in cams:
                    t0 = time.perf_counter()
                    c.view(cam, mode=mode)
                    times.append(time.perf_counter() - t0)
                row[f"{mode}_first_s"] = round(times[0], 3)
                row[f"{mode}_steady_s"] = round(float(np.median(times[1:])), 3)
        row["dc_peak_rss_gib"] = [round(_vm_hwm(d.proc.pid) / 2**30, 3) for d in dcs]
        present = json.loads((case.out / "params.json").read_text()).get("format", {})
        nonzero = case_nonzero(case)
        if nonzero:
            peak = max(_vm_hwm(d.proc.pid) for d in dcs)
            row["dc_peak_bytes_per_nonzero_voxel"] = round(peak / nonzero, 2)
            # what rendering adds to an idle datacenter (issue 12 point 4: the per-voxel
            # part, beside a fixed overhead)
            above = max(_vm_hwm(d.proc.pid) - i for d, i in zip(dcs, idle, strict=True))
            row["dc_render_bytes_per_nonzero_voxel"] = round(above / nonzero, 2)
        if "bricks_present" in present:
            row["bricks_present"] = present["bricks_present"]
    finally:
        dcs.stop()
        del ctx.cluster  # type: ignore[attr-defined]
    return row


#: the stages in order: the owner's ``share``, then the datacenter half
STAGES: dict[str, Callable[[Context, Case], dict[str, Any]]] = {
    "share": stage_share,
    "publish": stage_publish,
    "view": stage_view,
}


def _print(row: dict[str, Any]) -> None:
    keys = (
        "stage",
        "mode",
        "scheme",
        "shape_zyx",
        "wall_s",
        "us_per_voxel",
        "cpu_s",
        "peak_rss_gib",
        "bytes_per_share",
        "bytes_per_nonzero_voxel",
        "bricks_present",
        "upload_s",
        "owner_peak_rss_gib",
        "dc_peak_rss_gib",
        "dc_disk_bytes",
        "dc_disk_bytes_per_nonzero_voxel",
        "stored_bricks",
        "nonzero_share_of_stored",
        "held_bricks",
        "nonzero_share_of_held",
        "fast_first_s",
        "fast_steady_s",
        "verify_first_s",
        "verify_steady_s",
        "dc_peak_bytes_per_nonzero_voxel",
        "dc_render_bytes_per_nonzero_voxel",
        "error",
    )
    print("  ".join(f"{k}={row[k]}" for k in keys if k in row), flush=True)


def main(argv: list[str] | None = None) -> int:
    p = common_parser(__doc__.splitlines()[0])
    p.add_argument(
        "--sizes",
        default="256,512,1024",
        help="slice counts of the 512×512×N volumes (default 256,512,1024)",
    )
    p.add_argument(
        "--schemes",
        default="mpvr,msss,rss,xray",
        help="schemes for the first size (default all four)",
    )
    p.add_argument(
        "--big-schemes",
        default="mpvr",
        help="schemes for the larger sizes (default mpvr)",
    )
    p.add_argument(
        "--dense-sizes",
        default="256",
        help="sizes also run through today's whole-volume path, --dense (default 256; "
        "it needs ~170 bytes/voxel: 512 slices do not fit this machine)",
    )
    p.add_argument("--dense-schemes", default="mpvr", help="schemes run --dense (default mpvr)")
    p.add_argument("--brick-size", type=int, default=32, help="streamed brick edge (default 32)")
    p.add_argument("--stages", default="share", help=f"comma list of {sorted(STAGES)}")
    p.add_argument("--timeout", type=float, default=1800.0, help="per command (s)")
    p.add_argument("--tmp", type=Path, default=None, help="temporary folder (default system)")
    p.add_argument("--cache-mb", type=int, default=4096, help="datacenters' --cache-mb")
    p.add_argument("--frames", type=int, default=3, help="steady frames per view mode")
    args = p.parse_args(argv)
    data = Path(args.data)
    if not (data / CTHEAD).is_file():
        print(f"skipped: the CT head {data / CTHEAD} is absent (give --data DIR)")
        return 0
    stages = [s.strip() for s in args.stages.split(",") if s.strip()]
    unknown = [s for s in stages if s not in STAGES]
    if unknown:
        p.error(f"unknown stages {unknown}; known: {sorted(STAGES)}")
    xy = 128 if args.quick else 512
    sizes = [64] if args.quick else [int(s) for s in args.sizes.split(",") if s]
    dense_sizes = {64} if args.quick else {int(s) for s in args.dense_sizes.split(",") if s}
    schemes = [s for s in args.schemes.split(",") if s]
    big = [s for s in args.big_schemes.split(",") if s]
    dense_schemes = [s for s in args.dense_schemes.split(",") if s]
    env = environment()
    print(f"large_volume: {env}", flush=True)
    rng_row = csprng_comparison(600_000 if args.quick else 6_000_000)
    print(f"csprng (42-bit values, M/s): {rng_row['M_values_per_s']}", flush=True)
    with tempfile.TemporaryDirectory(prefix="sharecast-large-", dir=args.tmp) as tdir:
        tmp = Path(tdir)
        ctx = Context(tmp, args)
        ctx.results.append(rng_row)
        for i, nz in enumerate(sizes):
            t0 = time.perf_counter()
            vol, spacing = build_volume(data, (nz, xy, xy), tmp)
            print(f"built {vol.name} in {time.perf_counter() - t0:.1f} s", flush=True)
            shape = (nz, xy, xy)
            todo: list[tuple[str, str]] = []
            for s in schemes if i == 0 else big:
                if nz in dense_sizes and s in dense_schemes:
                    todo.append((s, "dense"))  # alternating: today's path, then streamed
                todo.append((s, "streamed"))
            for s, mode in todo:
                case = Case(vol, shape, spacing, s, mode, tmp / f"out_{s}_{mode}_{nz}")
                for st in stages:
                    row = STAGES[st](ctx, case)
                    row["volume"] = vol.name
                    ctx.results.append(row)
                    _print(row)
                shutil.rmtree(case.out, ignore_errors=True)
            vol.unlink()
    if args.json:
        dump_json(args.json, {"results": ctx.results})  # dump_json adds the environment
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
