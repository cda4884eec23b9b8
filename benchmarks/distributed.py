"""Scale-out of one datacenter over a Dask LocalCluster: frame time and per-worker memory for
1 and 2 workers whose memory limit is too small for the whole volume, and a model for
2048³ on N machines.

Volume: the CT head (256×256×113, ``ct-bone``) classified, then resampled (trilinear, the
pre-classified RGBA) to ``--size``³ (default 512³, a CT-like volume), shared with SR-MPVR
(d = 4, f = 6; only share 1 is drawn — exactly distributed as share 1 of a (3, 5)
sharing — and stored: 24 bytes + 4 of opacity per voxel), and
written into a share store with 64³ chunks (the bricked layout of issue 12) in a temp dir.

Per configuration (LocalCluster, processes, one thread per worker, ``--memory-limit`` per
worker: by default 0.95 × the bytes of the present bricks, so one worker *cannot* hold the
volume in memory and must spill to disk, while two can), the datacenter's own front end
(:class:`sharecast.net.dask_backend.ClusterVolumes`) loads the bricks on the workers, then
renders ``--runs`` frames at ``--image``² (SR-MPVR ``render_share``, the datacenter's path):
frame time (median), its parts (front-end opacity pass, brick renders on the cluster,
compositing), per-worker peak RSS, managed bytes and bytes spilled to disk. Every frame is
checked bit-identical against the first configuration's.

Model (printed with its measured inputs): a frame at the same image size through an
S³ volume costs ``(S/512)·t_plan + (S/512)·W/N + (S/512)·t_comp + transfer``: the number
of samples per ray grows with S, the pixels do not; W is the measured worker time of all
brick renders of one frame (seconds on this machine), N the machines (each like this one);
transfer = segments·(32 + 24) bytes over the network (measured segment count × S/512).
Memory per machine: present-brick bytes × (S/512)³ / N; the front end holds the opacity
(4 bytes per voxel).

Run: ``.venv/bin/python benchmarks/distributed.py`` (``--size 256`` for a quicker run).
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

_HERE = str(Path(__file__).resolve().parent)
# this file is named like the ``distributed`` package: running it as a script puts its
# folder first on sys.path, where it would shadow the package; move the folder to the end
# (``_harness`` still imports, here and in spawned children)
sys.path[:] = [d for d in sys.path if str(Path(d or ".").resolve()) != _HERE] + [_HERE]
from _harness import common_parser, dump_json  # noqa: E402

from sharecast.classify import classify  # noqa: E402
from sharecast.eval.datasets import DATASETS  # noqa: E402
from sharecast.field import uniform_mod_q  # noqa: E402
from sharecast.render import orbit  # noqa: E402
from sharecast.render.bricked import brick_box  # noqa: E402
from sharecast.schemes import ShareVolume, default_params, render_share  # noqa: E402
from sharecast.volume import load_volume  # noqa: E402
from sharecast.volume.bricks import BrickGrid  # noqa: E402

GiB = float(1 << 30)


def resample(a: np.ndarray, size: int) -> np.ndarray:
    """Trilinear resampling of a (nz, ny, nx) array to size³ (cell-centred, edge-clamped),
    one axis at a time, float32."""
    out = np.asarray(a, dtype=np.float32)
    for axis in range(3):
        n = out.shape[axis]
        x = np.clip((np.arange(size) + 0.5) * (n / size) - 0.5, 0.0, n - 1.0)
        i0 = np.minimum(np.floor(x).astype(np.int64), n - 2)
        f = (x - i0).astype(np.float32)
        shape = [1, 1, 1]
        shape[axis] = size
        f = f.reshape(shape)
        out = np.take(out, i0, axis=axis) * (1 - f) + np.take(out, i0 + 1, axis=axis) * f
    return out


def build_volume(data: Path, size: int) -> tuple[Any, np.ndarray, np.ndarray, tuple, tuple]:
    """(params, share-1 values (S,S,S,3) int64, alpha float32, spacing, origin)."""
    spec = DATASETS["cthead"]
    vol = load_volume(data / spec.file, spacing=spec.spacing)
    rgba = classify(vol, "ct-bone")
    nz, ny, nx = rgba.alpha.shape
    fz, fy, fx = size / nz, size / ny, size / nx
    alpha = np.clip(resample(rgba.alpha, size), 0.0, 1.0).astype(np.float32)
    alpha[alpha < 1e-4] = 0.0  # keep empty space empty after interpolation
    rgb = np.empty((size, size, size, 3), dtype=np.uint8)
    for c in range(3):
        ch = resample(rgba.rgb[..., c].astype(np.float32), size)
        rgb[..., c] = np.clip(np.rint(ch), 0, 255).astype(np.uint8)
    del rgba
    spacing = (vol.spacing[0] / fx, vol.spacing[1] / fy, vol.spacing[2] / fz)
    p = default_params("mpvr")
    flat = rgb.reshape(-1, 3)
    values = np.empty((flat.shape[0], 3), dtype=np.int64)
    block = 1 << 21
    for b0 in range(0, flat.shape[0], block):
        # share 1 of a fresh (3, 5) sharing: F(1) = C + a_1 + a_2 mod q with a_i uniform
        # (CSPRNG), distributed exactly as C + u mod q, u uniform; one datacenter needs no
        # other share, so only this one is drawn (5x faster than shamir_split here)
        u = uniform_mod_q((min(block, flat.shape[0] - b0), 3), p.q)
        values[b0 : b0 + block] = (flat[b0 : b0 + block].astype(np.int64) + u) % p.q
    return p, values.reshape(size, size, size, 3), alpha, spacing, tuple(vol.origin)


def write_bricked_store(root: Path, sv: ShareVolume) -> str:
    """A share store holding ``sv`` with 64³ chunks (the ``ShareStore`` layout and index)."""
    import zarr
    from zarr.codecs import BytesCodec, Crc32cCodec

    from sharecast.net.store import ShareStore, VolumeInfo, _triple, write_index

    with ShareStore(root, fsync=False):
        pass  # creates the layout
    info = VolumeInfo(
        sv.volume_id, sv.x, sv.params, sv.shape, _triple(sv.spacing, float),
        _triple(sv.origin, float), str(sv.values.dtype), "0" * 64, 0, time.time(), "",
    )  # fmt: skip
    path = root / "volumes" / sv.volume_id
    g = zarr.open_group(
        str(path), mode="w", zarr_format=3, attributes={"sharecast": info.to_dict()}
    )
    for name, arr, chunks in (
        ("values", sv.values, (64, 64, 64, 3)),
        ("alpha", sv.alpha, (64, 64, 64)),
    ):
        z = g.create_array(
            name, shape=arr.shape, chunks=chunks, dtype=arr.dtype,
            serializer=BytesCodec(), compressors=[Crc32cCodec()], fill_value=0,
        )  # fmt: skip
        z[...] = arr
    write_index(path)
    return sv.volume_id


def present_bytes(alpha: np.ndarray, itemsize: int, channels: int) -> int:
    """Bytes the workers hold: the boxes (brick + halo) of the present bricks."""
    grid = BrickGrid(alpha.shape, 64)
    total = 0
    for idx in grid.present_indices(grid.occupancy(alpha)):
        n = int(np.prod([s.stop - s.start for s in brick_box(grid, idx)]))
        total += n * (itemsize * channels + 4)
    return total


def _worker_memory(dask_worker: Any) -> dict[str, float]:
    """Peak RSS, managed bytes, and what the worker keeps on disk (spilled) now."""
    import resource

    hwm = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    try:  # VmHWM: this process's own high-water mark (ru_maxrss survives exec on Linux)
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                hwm = float(line.split()[1]) * 1024.0
    except OSError:
        pass
    data = dask_worker.data
    spilled = getattr(data, "spilled_total", None)
    slow = getattr(data, "slow", None)
    return {
        "peak_rss": hwm,
        "managed": float(dask_worker.state.nbytes),
        "spilled_bytes": float(getattr(spilled, "memory", 0) if spilled is not None else 0),
        "spilled_keys": float(len(slow) if slow is not None else 0),
    }


def run_config(
    root: Path, vid: str, workers: int, limit: int, cam: Any, runs: int
) -> dict[str, Any]:
    import dask
    from distributed import Client, LocalCluster, get_task_stream, wait

    from sharecast.net.dask_backend import ClusterVolumes, DaskBackend
    from sharecast.net.store import ShareStore

    out: dict[str, Any] = {"workers": workers, "memory_limit": limit}
    mem_cfg = {
        "distributed.worker.memory.target": 0.85,
        "distributed.worker.memory.spill": 0.9,
        "distributed.worker.memory.pause": 0.95,
        "distributed.worker.memory.terminate": 0.99,
    }
    with dask.config.set(mem_cfg):
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, memory_limit=limit,
            dashboard_address=None, local_directory=str(root.parent / "dask-scratch"),
        )  # fmt: skip
        client = Client(cluster)
    store = ShareStore(root, fsync=False)
    try:
        backend = DaskBackend(client=client, timeout_s=900)
        t0 = time.perf_counter()
        backend.warm()
        out["warm_s"] = time.perf_counter() - t0
        vols = ClusterVolumes(store, backend, 64)
        t0 = time.perf_counter()
        loaded = vols.get(vid)
        remote = vols.remote(vid)
        assert remote is not None
        wait(list(remote._bricks.values()))
        out["load_s"] = time.perf_counter() - t0
        out["bricks_present"] = len(remote.present)
        frames, parts, images = [], [], []
        for r in range(runs + 1):
            with get_task_stream(client) as ts:
                t0 = time.perf_counter()
                im = render_share(loaded.sv, cam, prepared=loaded.prepared)
                dt = time.perf_counter() - t0
            if r == 0:
                images.append(im.values)
                continue  # warm-up frame
            frames.append(dt)
            work = 0.0
            for rec in ts.data:
                if "sharecast-render" in str(rec.get("key", "")):
                    for ss in rec.get("startstops", []):
                        if ss.get("action") == "compute":
                            work += ss["stop"] - ss["start"]
            parts.append({**remote.last_timings, "worker_s": work})
        out["frame_s"] = statistics.median(frames)
        out["frames_s"] = frames
        for k in ("plan_s", "bricks_s", "composite_s", "worker_s", "bricks", "segments"):
            out[k] = statistics.median(p[k] for p in parts)
        out["workers_memory"] = client.run(_worker_memory)
        out["image"] = images[0]
    except Exception as exc:  # a configuration that cannot render is a result too
        out["failed"] = f"{type(exc).__name__}: {exc}"
    finally:
        store.close()
        client.close()
        cluster.close()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = common_parser(__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512, help="volume edge after resampling")
    ap.add_argument("--image", type=int, default=512, help="image edge in pixels")
    ap.add_argument("--memory-limit", type=float, default=None, help="GiB per worker")
    ap.add_argument("--workers", default="2,1", help="configurations, e.g. 2,1")
    args = ap.parse_args(argv)
    runs = args.runs or (1 if args.quick else 3)
    size = 128 if args.quick else args.size
    t0 = time.perf_counter()
    p, values, alpha, spacing, origin = build_volume(args.data, size)
    sv = ShareVolume(p, 1, values, alpha, spacing, origin, "ct")
    need = present_bytes(alpha, 8, 3)
    if args.memory_limit:
        limit = int(args.memory_limit * GiB)
    else:  # below the bricks' bytes (one worker cannot hold them); 2 GiB for a smoke run
        limit = int(2 * GiB) if args.quick else int(0.95 * need)
    cam = orbit(sv.shape, spacing, origin, azimuth=30, elevation=15, width=args.image,
                height=args.image)  # fmt: skip
    results: dict[str, Any] = {
        "size": size, "image": args.image, "present_brick_bytes": need,
        "volume_bytes": int(values.nbytes + alpha.nbytes), "memory_limit": limit,
    }  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="sharecast-dist-") as tmp:
        root = Path(tmp) / "store"
        vid = write_bricked_store(root, sv)
        del values, sv
        results["build_s"] = time.perf_counter() - t0
        print(f"{size}³ SR-MPVR share 1: {results['volume_bytes'] / GiB:.2f} GiB, present "
              f"bricks {need / GiB:.2f} GiB, worker limit {limit / GiB:.2f} GiB "
              f"(built in {results['build_s']:.0f} s)", flush=True)  # fmt: skip
        configs = [int(w) for w in args.workers.split(",")]
        ref = None
        for w in configs:
            res = run_config(root, vid, w, limit, cam, runs)
            img = res.pop("image", None)
            if img is not None:
                ref = img if ref is None else ref
                res["bit_identical"] = bool(np.array_equal(img, ref))
            results[f"workers_{w}"] = res
            print(json.dumps(res, indent=1, default=float), flush=True)
    model(results, configs)
    if args.json:
        dump_json(args.json, results)
    return 0


def model(results: dict[str, Any], configs: list[int]) -> None:
    base = next(
        (results[f"workers_{w}"] for w in configs if "frame_s" in results[f"workers_{w}"]), None
    )
    if base is None:
        print("no configuration rendered: no model")
        return
    s = results["size"]
    grow = 2048 / s
    t_plan, t_comp, work = base["plan_s"], base["composite_s"], base["worker_s"]
    seg = base["segments"]
    per_brick = work / max(1.0, base["bricks"])
    mem = results["present_brick_bytes"] * grow**3
    print(f"\nmodel for 2048³ at {results['image']}² (inputs measured at {s}³ on this machine):")
    print(f"  opacity pass t_plan = {t_plan:.3f} s, compositing t_comp = {t_comp:.3f} s, "
          f"brick work W = {work:.3f} s ({base['bricks']:.0f} bricks, {per_brick * 1e3:.1f} ms "
          f"each), segments {seg:.0f}")  # fmt: skip
    print(f"  frame(N) ≈ {grow:.0f}·t_plan + {grow:.0f}·W/N + {grow:.0f}·t_comp + "
          f"{grow:.0f}·segments·56 B / bandwidth")  # fmt: skip
    for n in (1, 4, 16, 64):
        net = grow * seg * 56 / 1.25e9  # 10 Gbit/s
        f = grow * t_plan + grow * work / n + grow * t_comp + net
        print(
            f"  N = {n:3d}: ≈ {f:6.2f} s per frame, {mem / n / GiB:7.1f} GiB of bricks per machine"
        )
    print(f"  front end: opacity {4 * 2048**3 / GiB:.0f} GiB (4 B/voxel) + the plan")


if __name__ == "__main__":
    raise SystemExit(main())
