"""Render (and scheme) time of two source trees in one run: before/after a change.

Two worker processes, one per tree (``PYTHONPATH=<tree>/src``, this interpreter; or each
tree's own interpreter, ``--before-python`` / ``--after-python``, where a tree is installed
in its own venv: an editable install's import hook outranks ``PYTHONPATH``), each load
the same volumes, build the same :class:`PreparedOpacity` and the same (seeded, non-secret
filler) share volumes, then wait. The parent asks them in turn to render one view and each
worker times its own call; the order alternates per round (before, after; after, before; …)
so slow drifts of a shared machine hit both alike. Reported: median, p10–p90 over the
rounds, the minimum, and the ratios median(after) / median(before) and min / min, for the
wall time and for the worker's CPU time (``time.process_time``: less sensitive to other
processes on a loaded machine, and with ``--threads 1`` the work of the one thread).

Cases per data set (bonsai 256³ and the CT head 256×256×113, ``ct-bone``, orbit azimuth
30°, elevation 15°, ``--size``² pixels, default τ):

* ``plain`` — ``render(rgba, cam, prepared=…)``, 3 uint8 channels;
* ``mpvr`` — ``render_mod_q`` of int64 shares in [0, q) (3 channels, d = 4, f = 6);
* ``float3`` — ``render_float_shares`` of 3 int32 channels (the SR-MSSS share render);
* ``float1`` — ``render_float_shares`` of 1 uint16 channel (the SR-RSS share render).

With ``--cases schemes`` the cases are the schemes' own costs instead, through the
package-level API both sides have (``default_params``, ``share_volume``, ``render_share``,
``recover``), on the embedded phantom (``--phantom``³, the colour-coded preset):
``<scheme> share`` (share creation, CSPRNG included), ``<scheme> recover_k`` (recovery from
k share images, ``--size``²) and ``<scheme> recover_n`` (verified recovery from all n).

``--before-core`` / ``--after-core`` load a given build of the compiled engine
(``_core*.so``, e.g. one configured by hand with other compiler flags) in place of the
installed one, in a tree that has the engine: an A/B of two builds of the same source.
``--before-env`` / ``--after-env KEY=VALUE`` set a variable on one side only, e.g.
``SHARECAST_ISA=base`` against the default (the best instruction set of the CPU).

Only APIs present on both sides are used. Example::

    .venv/bin/python benchmarks/render_before_after.py --before ../render-before/src --rounds 9
    .venv/bin/python benchmarks/render_before_after.py --cases schemes --rounds 7
    # the numba engine of 7015050 (its own venv) against the compiled engine, 2 threads:
    .venv/bin/python benchmarks/render_before_after.py --before-python ../old/.venv/bin/python \
        --threads 2 --size 512 --rounds 7
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve()
DATASETS = {  # name: (file under --data, load_volume options, orbit up axis)
    "bonsai": ("bonsai/bonsai_256x256x256_uint8.raw.gz", {}, "+y"),
    "cthead": ("cthead/cthead_256x256x113_uint16_be.raw.gz", {"spacing": (1.0, 1.0, 2.0)}, "-z"),
}
CASES = ("plain", "mpvr", "float3", "float1")


def scheme_calls(size: int, phantom: int) -> dict[str, object]:
    """The ``--cases schemes`` calls: share creation and recovery of each paper scheme."""
    from sharecast.classify import classify
    from sharecast.render import orbit
    from sharecast.schemes import default_params, recover, render_share, share_volume
    from sharecast.volume import shepp_logan_phantom

    rgba = classify(shepp_logan_phantom(phantom), "colour-coded")
    cam = orbit(
        rgba.alpha.shape, rgba.spacing, rgba.origin, azimuth=30.0, elevation=15.0,
        width=size, height=size,
    )  # fmt: skip
    calls: dict[str, object] = {}
    for s in ("mpvr", "msss", "rss"):
        params = default_params(s)
        shares = share_volume(rgba, params)
        images = [render_share(sv, cam) for sv in shares]
        k = params.k
        calls[f"{s} share"] = lambda r=rgba, p=params: share_volume(r, p)
        calls[f"{s} recover_k"] = lambda im=images[:k]: recover(im, verify=False)
        calls[f"{s} recover_n"] = lambda im=images: recover(im, verify=True)
    return calls


def _load_core(path: str) -> None:
    """Load the engine build at ``path`` as ``sharecast.engine._core`` (before the package)."""
    import importlib.machinery
    import importlib.util

    loader = importlib.machinery.ExtensionFileLoader("sharecast.engine._core", path)
    spec = importlib.util.spec_from_file_location("sharecast.engine._core", path, loader=loader)
    assert spec is not None
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    sys.modules["sharecast.engine._core"] = mod


def worker(data: str, size: int, cases: str = "render", phantom: int = 96) -> None:
    """Set up every case, then answer one case name per stdin line with its seconds."""
    if os.environ.get("SHARECAST_BENCH_CORE"):
        _load_core(os.environ["SHARECAST_BENCH_CORE"])
    import numpy as np

    import sharecast
    from sharecast.classify import classify
    from sharecast.field import choose_q
    from sharecast.render import Geometry, PreparedOpacity, orbit, render
    from sharecast.render.shares import render_float_shares, render_mod_q
    from sharecast.volume import load_volume

    q = choose_q(4, 6)
    rng = np.random.default_rng(1)  # benchmark filler values, not secrets
    calls = {} if cases == "render" else scheme_calls(size, phantom)
    for name, (rel, opts, up) in DATASETS.items() if cases == "render" else ():
        rgba = classify(load_volume(Path(data) / rel, **opts), "ct-bone")
        shape = rgba.alpha.shape
        cam = orbit(
            shape, rgba.spacing, rgba.origin, azimuth=30.0, elevation=15.0,
            width=size, height=size, up=up,
        )  # fmt: skip
        prep = PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
        mpvr = rng.integers(0, q, size=shape + (3,), dtype=np.int64)
        f3 = rng.integers(0, 2**20, size=shape + (3,), dtype=np.int32)
        f1 = rng.integers(0, 2**16, size=shape + (1,), dtype=np.uint16)
        calls[f"{name} plain"] = lambda r=rgba, c=cam, p=prep: render(r, c, prepared=p)
        calls[f"{name} mpvr"] = lambda s=mpvr, c=cam, p=prep: render_mod_q(s, p, c, q=q, d=4, f=6)
        calls[f"{name} float3"] = lambda s=f3, c=cam, p=prep: render_float_shares(s, p, c)
        calls[f"{name} float1"] = lambda s=f1, c=cam, p=prep: render_float_shares(s, p, c)
    for fn in calls.values():  # compile (or load the cache) and warm up
        fn()  # type: ignore[operator]
    print(json.dumps({"ready": list(calls), "sharecast": sharecast.__file__}), flush=True)
    for line in sys.stdin:
        fn = calls[line.strip()]
        t0, c0 = time.perf_counter(), time.process_time()
        fn()  # type: ignore[operator]
        print(time.perf_counter() - t0, time.process_time() - c0, flush=True)


def start(
    src: Path, python: str, core: str | None, extra: list[str], args: argparse.Namespace
) -> tuple[subprocess.Popen[str], list[str]]:
    env = dict(os.environ, PYTHONPATH=str(src))
    for item in extra:
        key, _, value = item.partition("=")
        env[key] = value
    if core:
        env["SHARECAST_BENCH_CORE"] = str(Path(core).resolve())
    if args.threads:  # the numba tree reads the first, the compiled engine the second
        env["NUMBA_NUM_THREADS"] = env["SHARECAST_THREADS"] = str(args.threads)
    cmd = [python, str(HERE), "--worker", "--data", args.data, "--size", str(args.size),
           "--cases", args.cases, "--phantom", str(args.phantom)]  # fmt: skip
    p = subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    hello = json.loads(p.stdout.readline())
    print(f"worker {src}: sharecast from {hello['sharecast']}", flush=True)
    return p, hello["ready"]


def ask(p: subprocess.Popen[str], case: str) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the worker process) of one call."""
    assert p.stdin is not None and p.stdout is not None
    p.stdin.write(case + "\n")
    p.stdin.flush()
    wall, cpu = p.stdout.readline().split()
    return float(wall), float(cpu)


def quantile(xs: list[float], p: float) -> float:
    s = sorted(xs)
    h = (len(s) - 1) * p
    lo = int(h)
    return s[lo] + (h - lo) * (s[min(lo + 1, len(s) - 1)] - s[lo])


def table(metric: str, times: dict[str, dict[str, list[float]]]) -> dict[str, object]:
    """Print and return median, p10, p90, min per side and the after/before ratios."""
    cols = [f"{s} ms: median (p10–p90) min" for s in ("before", "after")]
    print(f"\n{metric} time\n{'case':14} {cols[0]:>32} {cols[1]:>32} {'ratio':>6} {'min ratio':>9}")
    out: dict[str, object] = {}
    for case, sides in times.items():
        row = {}
        for side, xs in sides.items():
            row[side] = {"median": statistics.median(xs), "p10": quantile(xs, 0.1),
                         "p90": quantile(xs, 0.9), "min": min(xs), "runs": xs}  # fmt: skip
        ratio = row["after"]["median"] / row["before"]["median"]
        min_ratio = row["after"]["min"] / row["before"]["min"]
        out[case] = {**row, "ratio": ratio, "min_ratio": min_ratio}
        cells = [
            f"{row[s]['median'] * 1e3:7.1f} ({row[s]['p10'] * 1e3:.0f}–{row[s]['p90'] * 1e3:.0f})"
            f" {row[s]['min'] * 1e3:6.1f}"
            for s in ("before", "after")
        ]
        print(f"{case:14} {cells[0]:>32} {cells[1]:>32} {ratio:6.3f} {min_ratio:9.3f}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default=str(HERE.parents[2] / "render-before" / "src"))
    ap.add_argument("--after", default=str(HERE.parents[1] / "src"))
    ap.add_argument("--data", default=str(HERE.parents[1].parent / "shared" / "data"))
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--before-python", default=sys.executable, help="the before tree's python")
    ap.add_argument("--after-python", default=sys.executable, help="the after tree's python")
    ap.add_argument("--before-core", default=None, help="an engine build (_core*.so) for before")
    ap.add_argument("--after-core", default=None, help="an engine build (_core*.so) for after")
    ap.add_argument("--before-env", action="append", default=[], help="KEY=VALUE, before only")
    ap.add_argument("--after-env", action="append", default=[], help="KEY=VALUE, after only")
    ap.add_argument(
        "--threads", type=int, default=0, help="NUMBA_NUM_THREADS and SHARECAST_THREADS (0: all)"
    )
    ap.add_argument("--cases", choices=["render", "schemes"], default="render")
    ap.add_argument("--phantom", type=int, default=96, help="phantom size for --cases schemes")
    ap.add_argument("--json", default=None)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.data, args.size, args.cases, args.phantom)
        return
    load0 = os.getloadavg()
    t_start = time.perf_counter()
    sides = {"before": Path(args.before), "after": Path(args.after)}
    procs, cases = {}, []
    pythons = {"before": args.before_python, "after": args.after_python}
    cores = {"before": args.before_core, "after": args.after_core}
    for side, src in sides.items():
        extra = args.before_env if side == "before" else args.after_env
        procs[side], cases = start(src, pythons[side], cores[side], extra, args)
    times = {m: {c: {"before": [], "after": []} for c in cases} for m in ("wall", "cpu")}
    for r in range(args.rounds):
        order = ("before", "after") if r % 2 == 0 else ("after", "before")
        for case in cases:
            for side in order:
                wall, cpu = ask(procs[side], case)
                times["wall"][case][side].append(wall)
                times["cpu"][case][side].append(cpu)
    for p in procs.values():
        assert p.stdin is not None
        p.stdin.close()
        p.wait()
    print(
        f"\n{args.size}² px, {args.rounds} rounds alternating, render threads "
        f"{args.threads or 'default'}; load average at start {load0}, at end "
        f"{os.getloadavg()}; {time.perf_counter() - t_start:.0f} s in all"
    )
    out = {m: table(m, times[m]) for m in times}
    if args.json:
        Path(args.json).write_text(json.dumps({"load": load0, "cases": out}, indent=1))


if __name__ == "__main__":
    main()
