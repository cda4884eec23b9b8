"""Record the golden render outputs into ``tests/golden/golden.npz`` (+ ``golden.json``).

Made from today's numba engine (commit 7015050: ``render/_loop.py`` and its sample
arithmetics) before it is replaced by another engine that must reproduce every output
bit for bit (``tests/test_engine_golden.py``). Every case is defined once in
``tests/golden/cases.py``.

``golden.npz`` (compressed) holds ``case/<name>/<output>`` per stored case (a case with
``same_as`` is checked against its twin, not stored), the stored share volumes
``input/<scheme>-<data set>/x<x>`` and ``…/alpha``, and one JSON string ``_meta``: the
commit, per case its definition and its outputs' dtypes and shapes, per share set its
geometry and nonce, the digests of the classified inputs. ``golden.json`` is a small
readable record of the same provenance (commit, versions, counts, the npz's sha256).

Each case is rendered twice: a case whose two renders differ is reported as not
reproducible and fails the run. Regenerate only when an output change is intended (say
so in the commit), from the repository root::

    python -m tests.golden.make_golden            # writes golden.npz and golden.json
    python -m tests.golden.make_golden --check    # recompute and compare, write nothing
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import hashlib
import io
import json
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

if __package__:
    from . import cases as gc
else:  # run as a path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from golden import cases as gc  # type: ignore[no-redef]

#: the commit whose engine produced the stored outputs
SOURCE_COMMIT = "7015050"
#: every stored sharing's nonce (the shares' own is random; fixed so the file is too)
NONCE = "60" * 16
#: SeededRandomness seed of each stored sharing (test-only coefficients; the shares are
#: stored, so the test never re-shares)
SHARE_SEED = 2100


def _git(*args: str) -> str:
    r = subprocess.run(["git", *args], capture_output=True, text=True, cwd=gc.ROOT)
    return r.stdout.strip()


def _check_constants() -> None:
    """The constants of cases.py are today's scheme defaults (written out so that the
    goldens do not move with a default; this says when one has moved)."""
    from sharecast.field import choose_q, mpvr_fast_path_ok
    from sharecast.schemes import default_params, get_scheme

    mp, ms, rs = default_params("mpvr"), default_params("msss"), default_params("rss")
    xp = get_scheme("xray").params()
    got = {
        "mpvr q, d, f": ((mp.q, mp.d, mp.f), (gc.Q, gc.D, gc.F)),
        "choose_q(5, 8)": (choose_q(5, 8), gc.Q_58),
        "msss share max": (ms.volume_share_max, gc.HASHED["msss"][2]),
        "msss dtype": (get_scheme("msss").volume_dtype(ms), np.dtype(gc.HASHED["msss"][1])),
        "rss share max": (rs.volume_share_max, gc.HASHED["rss"][2]),
        "rss dtype": (get_scheme("rss").volume_dtype(rs), np.dtype(gc.HASHED["rss"][1])),
        "xray q, f": ((xp.q, xp.f), (gc.XRAY_Q, gc.XRAY_F)),
    }
    for what, (now, written) in got.items():
        if now != written:
            print(f"note: {what} is now {now}, the cases use {written}")
    assert not mpvr_fast_path_ok(gc.Q_58, gc.D_58, gc.F_58)
    assert mpvr_fast_path_ok(gc.Q, gc.D, gc.F) and gc.Q_SMALL < 2**11


def _share_sets() -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Share the small volumes once (SeededRandomness): the stored share volumes."""
    from sharecast.field._random import SeededRandomness
    from sharecast.schemes import MuVolume, share_volume

    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, Any] = {}
    for i, key in enumerate(gc.SHARE_SETS):
        scheme, data = key.split("-")
        inp = gc.load_inputs(data)
        rgba, scalar = gc.small_rgba(inp)
        src: Any = rgba
        if scheme == "xray":  # μ^(d) = (v − min)·mu_max // (max − min), integers
            v = scalar.astype(np.int64)
            lo, hi = int(v.min()), int(v.max())
            mu = (v - lo) * gc.SCHEME_PARAMS["xray"]["mu_max"] // max(hi - lo, 1)
            src = MuVolume(mu, gc.SCHEME_PARAMS["xray"]["d"], rgba.spacing, rgba.origin)
        svs = share_volume(
            src, gc.scheme_params(scheme), volume_id=f"golden-{key}",
            randomness=SeededRandomness(SHARE_SEED + i),
        )  # fmt: skip
        svs = [dataclasses.replace(sv, sharing_nonce=NONCE) for sv in svs]
        a, m = gc.share_arrays(svs, key)
        arrays.update(a)
        meta[key] = m
    return arrays, meta


def _same(x: dict[str, np.ndarray], y: dict[str, np.ndarray]) -> bool:
    return x.keys() == y.keys() and all(
        x[k].dtype == y[k].dtype and x[k].shape == y[k].shape and x[k].tobytes() == y[k].tobytes()
        for k in x
    )


def _summary() -> dict[str, dict[str, int]]:
    out: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    for c in gc.CASES:
        out["arithmetic"][c.arith] += 1
        out["projection"][c.projection] += 1
        out["layout"][c.layout.rstrip("0123456789")] += 1
        out["data set"][c.data] += 1
        out["options"]["default" if c.options is None else "+".join(sorted(c.options))] += 1
    return {k: dict(sorted(v.items())) for k, v in out.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the stored file only")
    ap.add_argument("--out", type=Path, default=gc.GOLDEN)
    args = ap.parse_args(argv)
    _check_constants()
    t0 = time.perf_counter()
    arrays, share_meta = _share_sets()
    shares = {k: gc.share_volumes(arrays, m, k) for k, m in share_meta.items()}
    results: dict[str, dict[str, np.ndarray]] = {}
    cases_meta: dict[str, Any] = {}
    problems = []
    for case in gc.CASES:
        inp = gc.load_inputs(case.data)
        svs = shares.get(case.share_set) if case.op == "scheme" else None
        t = time.perf_counter()
        out = gc.compute(case, inp, svs)
        dt = time.perf_counter() - t
        note = ""
        if not _same(out, gc.compute(case, inp, svs)):
            problems.append(f"{case.name}: two renders on this commit differ")
            note = "NOT REPRODUCIBLE"
        if case.same_as is not None:
            if not _same(out, results[case.same_as]):
                problems.append(f"{case.name}: differs from its declared twin {case.same_as}")
                note += f" != {case.same_as}"
            else:
                note += f" = {case.same_as}"
        else:
            results[case.name] = out
            for k, v in out.items():
                arrays[f"case/{case.name}/{k}"] = v
        cases_meta[case.name] = {
            "case": case.to_meta(),
            "outputs": {k: [v.dtype.str, list(v.shape)] for k, v in out.items()},
        }
        print(f"{case.name:42s} {dt * 1e3:8.1f} ms {note}", flush=True)
    elapsed = time.perf_counter() - t0
    print(f"{len(gc.CASES)} cases ({len(results)} stored) in {elapsed:.1f} s")
    for p in problems:
        print("PROBLEM:", p)
    src_dirty = bool(_git("status", "--porcelain", "--", "src"))
    meta: dict[str, Any] = {
        "source_commit": SOURCE_COMMIT,
        "src_commit": _git("log", "-1", "--format=%H", "--", "src"),
        "src_dirty": src_dirty,
        "image": [gc.W, gc.H],
        "inputs": {k: gc.load_inputs(k).digests() for k in gc.DATASETS},
        "share_sets": share_meta,
        "cases": cases_meta,
    }
    arrays["_meta"] = np.array(json.dumps(meta, sort_keys=True))
    if args.check:
        with np.load(args.out, allow_pickle=False) as old:
            bad = [
                k
                for k in arrays
                if k != "_meta" and (k not in old or not _same({k: old[k]}, {k: arrays[k]}))
            ]
            bad += [k for k in old.files if k not in arrays]
        print("same as the stored file" if not bad else f"differ: {bad}")
        return 1 if bad or problems else 0
    if problems:
        return 1
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    data = buf.getvalue()
    args.out.write_bytes(data)
    try:  # the goldens were recorded with the numba engine of 7015050
        import numba

        engine_version = f"numba {numba.__version__}"
    except ImportError:
        from sharecast import engine

        engine_version = f"sharecast.engine ({engine.build()}, kernels {engine.isa()})"
    record = {
        "what": "golden outputs of the render engine (tests/golden/cases.py)",
        "source_commit": SOURCE_COMMIT,
        "src_commit": meta["src_commit"],
        "src_dirty": src_dirty,
        "made_at_head": _git("rev-parse", "HEAD"),
        "made_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "engine": engine_version,
        "machine": platform.machine(),
        "npz": args.out.name,
        "npz_bytes": len(data),
        "npz_sha256": hashlib.sha256(data).hexdigest(),
        "cases": len(gc.CASES),
        "stored_cases": len(results),
        "summary": _summary(),
    }
    out_json = args.out.with_suffix(".json")
    out_json.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out} ({len(data) / 1e6:.2f} MB) and {out_json.name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
