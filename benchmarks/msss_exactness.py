"""SR-MSSS exactness on the shared data: recovered image vs the plain render, every pixel.

For every data set in ``--data`` (default ``../shared/data``), the presets ``ct-bone`` and
``ct-skin`` (value-mapped onto non-HU data as ``sharecast info`` prints), three views, and
(with ``--jitter both``) the fixed and the jittered ray start: one (3, 5) SR-MSSS sharing,
the 5 share images, and the recovery from **every 3-subset** (10) and from all 5 (the
checked path); each compared channel by channel with the plain render at the same τ.
Printed per mismatch: data set, preset, view, subset size, count, and a few (pixel, plain
C, difference); at the end the totals and the rate.

Before the floor tolerance (``sharecast.render.raycast.FLOOR_EPSILON``) the shared data
showed no mismatch at 160² (60.8 M channel values), while a fully opaque region of one
colour (``tests/test_view_options.py::test_msss_recovery_equals_plain_on_exact_integer_colours``,
the mechanism of the chest-CT report) mismatched on 8 % of its values. Example::

    .venv/bin/python benchmarks/msss_exactness.py --size 160
"""

from __future__ import annotations

import argparse
import glob
import itertools
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    from sharecast.classify import classify
    from sharecast.render import Geometry, PreparedOpacity, ViewOptions, orbit, render
    from sharecast.schemes import default_params, recover, render_share, share_volume
    from sharecast.volume import load_volume

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--datasets", nargs="*", default=None)
    ap.add_argument("--jitter", choices=["on", "off", "both"], default="on")
    args = ap.parse_args(argv)
    names = args.datasets or sorted(p.name for p in args.data.iterdir() if p.is_dir())
    jitters = {"on": (True,), "off": (False,), "both": (False, True)}[args.jitter]
    p = default_params("msss")
    tot = bad = 0
    for name in names:
        files = sorted(glob.glob(str(args.data / name / "*.raw*")))
        if not files:
            continue
        vol = load_volume(files[0])
        for preset in ("ct-bone", "ct-skin"):
            rgba = classify(vol, preset)
            shares = share_volume(rgba, p)
            g = Geometry.of(rgba)
            prep = PreparedOpacity.build(rgba.alpha, g)
            for (az, el), jit in itertools.product(((0, 0), (37, 21), (120, -30)), jitters):
                cam = orbit(
                    g.shape, g.spacing, g.origin, azimuth=az, elevation=el,
                    width=args.size, height=args.size,
                )  # fmt: skip
                opts = ViewOptions(jitter=jit)
                plain = render(rgba, cam, tau=p.tau, prepared=prep, options=opts)
                ims = [render_share(sv, cam, prepared=prep, options=opts) for sv in shares]
                for sub in [*itertools.combinations(ims, p.k), tuple(ims)]:
                    d = recover(list(sub)).rgb.astype(int) - plain.rgb
                    nb = int((d != 0).sum())
                    tot += d.size
                    bad += nb
                    if nb:
                        idx = [tuple(i) for i in np.argwhere(d != 0)[:3]]
                        info = [(i, float(plain.color[i]), int(d[i])) for i in idx]
                        print(name, preset, (az, el), f"jitter={jit}", len(sub), nb, info)
            del shares
        print(f"done {name}", flush=True)
    print(f"TOTAL channel values {tot}, mismatches {bad}, rate {bad / max(tot, 1):.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
