"""The adversary harness at scale: ≥ 10,000 coalition forgeries, counted per scheme.

The same cases as ``tests/test_forgery_property.py`` (which runs 300 of them in
``make test``): every scheme (SR-MPVR, SR-MSSS, SR-RSS, X-ray) over 11 (k, n), coalitions
of 1..k − 1 datacenters, 8 strategies (random values, extreme finite values, NaN/±inf,
polynomial shifts through chosen honest subsets, opacity-only and consistent opacity
shifts, single targeted pixels, shifts within the residual tolerance), recovered from all
n share images with the default coalition-safe radius. Hypothesis draws the cases (not
derandomised: a new sample each run; ``--seed`` fixes it).

Counted per scheme: cases, the level each recovery reached (verified, corrected,
detected, unchecked), and the two violations of the property, which must stay at 0:

* ``wrong accepted``: a coalition the guarantee covers got a wrong image labelled verified
  or corrected (for SR-MSSS / SR-RSS: a value off by more than, or at more places than,
  the guarantee's own tolerance text states);
* ``honest named``: a datacenter outside the coalition was named.

Run: ``.venv/bin/python benchmarks/adversary.py`` (``--cases 10000``). Exit 1 on any
violation.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import common_parser, dump_json  # noqa: E402


def _cases_module():
    """tests/test_forgery_property.py: the honest images, the forgeries and the rule."""
    path = ROOT / "tests" / "test_forgery_property.py"
    spec = importlib.util.spec_from_file_location("forgery_property", path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv: list[str] | None = None) -> int:
    ap = common_parser(__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=None, help="default 10,000 (--quick: 500)")
    ap.add_argument("--seed", type=int, default=None, help="fix hypothesis's sample")
    args = ap.parse_args(argv)
    if args.cases is None:
        args.cases = 500 if args.quick else 10_000
    m = _cases_module()
    from sharecast.schemes import Level, recover

    counts: dict[str, Counter[str]] = defaultdict(Counter)
    examples: list[str] = []

    def violation(scheme: str, what: str, detail: str) -> None:
        counts[scheme][what] += 1
        if len(examples) < 10:
            examples.append(f"{scheme}: {what}: {detail}")

    @settings(
        max_examples=args.cases,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(data=st.data())
    def one(data) -> None:
        i = data.draw(st.integers(0, len(m.CONFIGS) - 1))
        scheme, k, n, _ = m.CONFIGS[i]
        size = data.draw(st.integers(1, k - 1))
        coalition = data.draw(
            st.lists(st.integers(1, n), min_size=size, max_size=size, unique=True)
        )
        strategy = data.draw(st.sampled_from(m.STRATEGIES))
        _, good = m.honest(i)
        with np.errstate(all="ignore"):
            forged = m._forge(i, coalition, strategy, data)
        r = recover(forged)
        g = r.guarantee
        c = counts[scheme]
        c["cases"] += 1
        c[g.level.name.lower()] += 1
        if g.level is Level.FAILED:
            violation(scheme, "failed", g.text)
        if not set(r.named) <= set(coalition):
            violation(scheme, "honest named", f"{r.named} vs coalition {coalition} ({strategy})")
        if g.level not in (Level.VERIFIED, Level.CORRECTED) or len(coalition) > g.detects:
            return
        wrong = not np.array_equal(r.opacity, good.opacity)
        diff = np.abs(r.rgb.astype(int) - good.rgb.astype(int))
        if scheme in ("mpvr", "xray"):
            wrong |= bool(diff.any())
            if scheme == "xray":
                wrong |= not np.array_equal(r.ray_sum_fixed, good.ray_sum_fixed)
        elif diff.any():
            cav = m._CAVEAT.search(g.text)
            wrong |= cav is None or not (
                int(cav.group(1)) >= int((diff > 0).sum()) and int(cav.group(2)) >= diff.max()
            )
        if wrong:
            violation(scheme, "wrong accepted", f"{strategy}, coalition {coalition}: {g.text}")

    run = one if args.seed is None else seed(args.seed)(one)
    t0 = time.perf_counter()
    run()
    dt = time.perf_counter() - t0
    cols = ["cases", "verified", "corrected", "detected", "unchecked", "wrong accepted",
            "honest named"]  # fmt: skip
    print(f"{'scheme':8}" + "".join(f"{c:>16}" for c in cols))
    total: Counter[str] = Counter()
    for scheme in sorted(counts):
        total.update(counts[scheme])
        print(f"{scheme:8}" + "".join(f"{counts[scheme][c]:>16}" for c in cols))
    print(f"{'all':8}" + "".join(f"{total[c]:>16}" for c in cols))
    bad = total["wrong accepted"] + total["honest named"] + total["failed"]
    print(f"{total['cases']} cases in {dt:.0f} s; violations: {bad}")
    for e in examples:
        print("  " + e)
    if args.json:
        dump_json(args.json, {s: dict(c) for s, c in counts.items()} | {"seconds": dt})
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
