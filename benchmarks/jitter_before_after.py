"""Before/after figure of the per-pixel ray-start offset (``ViewOptions.jitter``).

A fixed ray start puts sample i of every ray at the same distance i·step from the eye, so
sample shells are concentric spheres: on smooth surfaces seen obliquely they show up as
wood-grain rings and moiré. The default jitter starts the ray of pixel (c, r) at
j(c, r)·step, j a hash of the pixel index (public), so the same points are sampled by the
plain renderer and every share renderer and recovery stays exact.

Rendered per row at ``--size``² (MR head and CT head at the default step, the smallest
spacing; the CT head again at step 3, a coarse interactive step; ``--step`` overrides all):
jitter off | jitter on | a 3× zoom of the centre of each. Written to
``docs/figures/jitter_before_after.png`` (the rendering and the drawing are the report's:
:mod:`sharecast.eval.measure.jitter`, :func:`sharecast.eval.report.gallery.jitter_canvas`).
Example (about a minute on 2 cores)::

    .venv/bin/python benchmarks/jitter_before_after.py
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sharecast.eval.measure.jitter import CASES, ROWS, render_pair, row_label
from sharecast.eval.report.gallery import jitter_canvas

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    p.add_argument("--size", type=int, default=384)
    p.add_argument("--step", type=float, default=None)
    p.add_argument(
        "--out", type=Path, default=ROOT / "docs" / "figures" / "jitter_before_after.png"
    )
    p.add_argument("--datasets", nargs="+", default=list(CASES), choices=list(CASES))
    args = p.parse_args(argv)
    rows = []
    for name, row_step in ROWS:
        if name not in args.datasets:
            continue
        step = args.step if args.step is not None else row_step
        off, on = render_pair(name, args.data, args.size, step)
        rows.append((off, on, row_label(name, step)))
    canvas = jitter_canvas(rows, args.size)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
