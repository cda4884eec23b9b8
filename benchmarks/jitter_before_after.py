"""Before/after figure of the per-pixel ray-start offset (``ViewOptions.jitter``).

A fixed ray start puts sample i of every ray at the same distance i·step from the eye, so
sample shells are concentric spheres: on smooth surfaces seen obliquely they show up as
wood-grain rings and moiré. The default jitter starts the ray of pixel (c, r) at
j(c, r)·step, j a hash of the pixel index (public), so the same points are sampled by the
plain renderer and every share renderer and recovery stays exact.

Rendered per row at ``--size``² (MR head and CT head at the default step, the smallest
spacing; the CT head again at step 3, a coarse interactive step; ``--step`` overrides all):
jitter off | jitter on | a 3× zoom of the centre of each. Written to
``docs/figures/jitter_before_after.png``. Example (about a minute on 2 cores)::

    .venv/bin/python benchmarks/jitter_before_after.py
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASES = {  # name: (file under --data, load options, preset, azimuth, elevation, up)
    "headmrvolume": (
        "headmrvolume/headmrvolume_48x62x42_uint8.raw",
        {},
        "mr-default",
        30,
        10,
        "+z",
    ),
    "cthead": (
        "cthead/cthead_256x256x113_uint16_be.raw.gz",
        {"spacing": (1.0, 1.0, 2.0)},
        "ct-skin",
        35,
        20,
        "-z",
    ),
}
#: the step of each row (world units; None: the smallest spacing): the CT head also at a
#: coarse step of 3, as a fast interactive frame would use, where the rings are plain
ROWS = (("headmrvolume", None), ("cthead", None), ("cthead", 3.0))


def render_pair(name: str, data: Path, size: int, step: float | None):
    from sharecast.classify import classify
    from sharecast.render import Geometry, PreparedOpacity, ViewOptions, orbit, render
    from sharecast.volume import load_volume

    f, opts, preset, az, el, up = CASES[name]
    vol = load_volume(data / f, **opts)
    rgba = classify(vol, preset)
    g = Geometry.of(rgba)
    cam = orbit(
        g.shape, g.spacing, g.origin, azimuth=az, elevation=el, width=size, height=size, up=up
    )
    prep = PreparedOpacity.build(rgba.alpha, g)
    off = render(rgba, cam, step=step, prepared=prep, options=ViewOptions(jitter=False))
    on = render(rgba, cam, step=step, prepared=prep)
    return off.rgb, on.rgb


def zoom(img: np.ndarray, factor: int = 3) -> np.ndarray:
    h, w = img.shape[:2]
    ch, cw = h // (2 * factor), w // (2 * factor)
    crop = img[h // 2 - ch : h // 2 + ch, w // 2 - cw : w // 2 + cw]
    return np.repeat(np.repeat(crop, factor, axis=0), factor, axis=1)[:h, :w]


def main(argv: list[str] | None = None) -> int:
    from PIL import Image, ImageDraw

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
        tiles = [off, on, zoom(off), zoom(on)]
        what = f"{name}, step {step:g}" if step else f"{name}, default step"
        labels = [f"{what}: fixed start", "jitter (default)", "fixed start, 3x", "jitter, 3x"]
        rows.append((tiles, labels))
    s, pad = args.size, 18
    canvas = Image.new("RGB", (4 * s, len(rows) * (s + pad)), (40, 40, 40))
    draw = ImageDraw.Draw(canvas)
    for r, (tiles, labels) in enumerate(rows):
        for i, (t, lab) in enumerate(zip(tiles, labels, strict=True)):
            canvas.paste(Image.fromarray(t, "RGB"), (i * s, r * (s + pad) + pad))
            draw.text((i * s + 4, r * (s + pad) + 3), lab, fill=(230, 230, 230))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
