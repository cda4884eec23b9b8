"""SR-MSSS: how far shifts within the residual tolerance move a "verified" image (issue 22).

For each data set (default ``cthead``), the presets ``ct-bone`` and ``ct-skin`` and three
views, one (3, 5) SR-MSSS sharing and its 5 share images; then

* honest: the recovery from all 5, and how many colour values its guarantee counts as
  within the share tolerance of a level boundary (``tolerance_caveat``);
* attacked: the worst two-colluder move within the tolerance (datacenters 1 and 2 move
  by D_1 = −(8T_4 + 3T_5), D_2 = −(T_5 + 3T_4), T_o the residual tolerance of share o,
  which lowers C by 15T_4 + 6T_5: ``tests/test_forgery_regression.py``), only where
  both stay ≥ 0.

Printed per view: values, values changed against the honest recovery, the largest change
in levels, the largest C shift, and the values the guarantee counts as in doubt; at the
end the totals, and whether every changed value was counted.  Example::

    .venv/bin/python benchmarks/msss_tolerance.py --size 128
"""

from __future__ import annotations

import argparse
import dataclasses
import glob
import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_CAVEAT = re.compile(r"(\d+) colour value\(s\) lie within the share tolerance \(±([^)]+)\)")


def _doubt(text: str) -> int:
    m = _CAVEAT.search(text)
    return int(m.group(1)) if m else 0


def main(argv: list[str] | None = None) -> int:
    from sharecast.classify import classify
    from sharecast.render import Geometry, PreparedOpacity, orbit
    from sharecast.schemes import default_params, recover, render_share, share_volume
    from sharecast.schemes.msss import share_precision
    from sharecast.volume import load_volume

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--datasets", nargs="*", default=["cthead"])
    args = ap.parse_args(argv)
    p = default_params("msss")
    tot = changed = doubt_h = doubt_a = 0
    worst_levels, worst_shift, covered = 0, 0.0, True
    for name in args.datasets:
        files = sorted(glob.glob(str(args.data / name / "*.raw*")))
        if not files:
            continue
        vol = load_volume(files[0])
        for preset in ("ct-bone", "ct-skin"):
            rgba = classify(vol, preset)
            shares = share_volume(rgba, p)
            g = Geometry.of(rgba)
            prep = PreparedOpacity.build(rgba.alpha, g)
            for az, el in ((0, 0), (37, 21), (120, -30)):
                cam = orbit(
                    g.shape, g.spacing, g.origin, azimuth=az, elevation=el,
                    width=args.size, height=args.size,
                )  # fmt: skip
                ims = [render_share(sv, cam, prepared=prep) for sv in shares]
                honest = recover(ims)
                dl = [share_precision(im.values, p.precision) for im in ims]
                t4 = dl[3] + dl[0] + 3 * dl[1] + 3 * dl[2]
                t5 = dl[4] + 3 * dl[0] + 8 * dl[1] + 6 * dl[2]
                d1, d2 = 0.999 * (8 * t4 + 3 * t5), 0.999 * (t5 + 3 * t4)
                hit = (ims[0].values > d1) & (ims[1].values > d2)
                forged = list(ims)
                for i, d in ((0, d1), (1, d2)):
                    v = np.where(hit, ims[i].values - d, ims[i].values)
                    forged[i] = dataclasses.replace(ims[i], values=v)
                r = recover(forged)
                diff = np.abs(r.rgb.astype(int) - honest.rgb.astype(int))
                n_ch = int((diff > 0).sum())
                shift = float(np.where(hit, 15 * t4 + 6 * t5, 0.0).max())
                dh, da = _doubt(honest.guarantee.text), _doubt(r.guarantee.text)
                tot += diff.size
                changed += n_ch
                doubt_h += dh
                doubt_a += da
                worst_levels = max(worst_levels, int(diff.max()))
                worst_shift = max(worst_shift, shift)
                covered &= da >= n_ch
                print(
                    f"{name} {preset} ({az}, {el}): {diff.size} values, honest in doubt {dh}; "
                    f"attacked: level {r.guarantee.level.value}, changed {n_ch} "
                    f"(max {int(diff.max())} level), C shift up to {shift:.2e}, in doubt {da}",
                    flush=True,
                )
            del shares
    print(
        f"TOTAL {tot} values; honest: {doubt_h} in doubt ({doubt_h / max(tot, 1):.3%}); "
        f"attacked: {changed} changed ({changed / max(tot, 1):.3%}), at most {worst_levels} "
        f"level, C shift ≤ {worst_shift:.2e}, {doubt_a} in doubt; every change counted: {covered}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
