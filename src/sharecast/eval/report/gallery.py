"""Section 9 — every data set of the shared folder with the default view (the gallery), and
the jitter before/after (:mod:`sharecast.eval.measure.jitter`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..measure import gallery as gallery_measure
from ..measure import jitter as jitter_measure
from ..results import Results
from . import prose
from .figures import Figures
from .markdown import figure, table

if TYPE_CHECKING:
    from PIL.Image import Image

RGB = NDArray[np.uint8]


def zoom(img: RGB, factor: int = 3) -> RGB:
    """The centre of ``img`` enlarged ``factor`` times (nearest neighbour), same size."""
    h, w = img.shape[:2]
    ch, cw = h // (2 * factor), w // (2 * factor)
    crop = img[h // 2 - ch : h // 2 + ch, w // 2 - cw : w // 2 + cw]
    return np.repeat(np.repeat(crop, factor, axis=0), factor, axis=1)[:h, :w]


def jitter_canvas(rows: Sequence[tuple[RGB, RGB, str]], size: int) -> Image:
    """The figure: per row (off, on, label) four tiles — off, on, 3× zoom of each."""
    from PIL import Image, ImageDraw

    pad = 18
    canvas = Image.new("RGB", (4 * size, max(len(rows), 1) * (size + pad)), (40, 40, 40))
    draw = ImageDraw.Draw(canvas)
    for r, (off, on, what) in enumerate(rows):
        tiles = [off, on, zoom(off), zoom(on)]
        labels = [f"{what}: fixed start", "jitter (default)", "fixed start, 3x", "jitter, 3x"]
        for i, (t, lab) in enumerate(zip(tiles, labels, strict=True)):
            canvas.paste(
                Image.fromarray(np.ascontiguousarray(t), "RGB"), (i * size, r * (size + pad) + pad)
            )
            draw.text((i * size + 4, r * (size + pad) + 3), lab, fill=(230, 230, 230))
    return canvas


def gallery_canvas(tiles: Sequence[tuple[RGB, str]], size: int, *, columns: int = 4) -> Image:
    """The gallery figure: the renders in a grid, each labelled."""
    from PIL import Image, ImageDraw

    pad = 16
    rows = max(1, math.ceil(len(tiles) / columns))
    canvas = Image.new("RGB", (columns * size, rows * (size + pad)), (40, 40, 40))
    draw = ImageDraw.Draw(canvas)
    for i, (img, label) in enumerate(tiles):
        r, c = divmod(i, columns)
        canvas.paste(
            Image.fromarray(np.ascontiguousarray(img), "RGB"), (c * size, r * (size + pad) + pad)
        )
        draw.text((c * size + 4, r * (size + pad) + 2), label, fill=(230, 230, 230))
    return canvas


def figures(r: Results, images: Mapping[str, np.ndarray], out: Path) -> Figures:
    figs: Figures = {}
    if r.gallery is not None:
        tiles = [(images[gallery_measure.image_key(e.name)], e.name) for e in r.gallery.entries]
        path = out / "fig9a_gallery.png"
        gallery_canvas(tiles, r.gallery.size).save(path)
        figs["gallery"] = path
    if r.jitter is not None:
        rows = [
            (
                images[jitter_measure.image_key(j.name, j.step, "off")],
                images[jitter_measure.image_key(j.name, j.step, "on")],
                j.label,
            )
            for j in r.jitter.rows
        ]
        path = out / "fig9b_jitter_before_after.png"
        jitter_canvas(rows, r.jitter.size).save(path)
        figs["jitter"] = path
    return figs


def write(r: Results, figs: Figures, out: Path) -> str:
    lines = ["## 9. Every data set, and the ray-start jitter", ""]
    g = r.gallery
    if g is None:
        lines += ["The gallery was not measured (not configured, or no data set found).", ""]
    else:
        lines += [prose.gallery_sentence(g), ""]
        rows = [
            [
                e.name,
                "×".join(str(v) for v in e.dims),
                e.dtype,
                " ".join(f"{v:g}" for v in e.spacing),
                e.preset,
                e.up,
                pct_text(e.opaque_voxels),
            ]
            for e in g.entries
        ]
        lines += [
            table(
                [
                    "data set",
                    "dims (x×y×z)",
                    "dtype",
                    "spacing",
                    "classification",
                    "up",
                    "voxels with opacity > 0",
                ],
                rows,
                align="lllllll",
            ),  # fmt: skip
            "",
        ]
        if "gallery" in figs:
            cap = (
                "Every data set of the shared folder, default view (`sharecast render` "
                "without `--view`: the orbit at azimuth 30°, elevation 15°, the box framed), "
                "upright."
            )
            lines += [figure(figs["gallery"], out, cap, number="Figure 9a"), ""]
    j = r.jitter
    if j is None:
        lines += ["The jitter before/after was not measured (the MR head and CT head absent).", ""]
    else:
        lines += [prose.jitter_sentence(j), ""]
        if "jitter" in figs:
            cap = (
                "Fixed ray start (`ViewOptions(jitter=False)`) against the default per-pixel "
                "offset, and a 3× zoom of the centre of each "
                "(`benchmarks/jitter_before_after.py` draws it larger)."
            )
            lines += [figure(figs["jitter"], out, cap, number="Figure 9b"), ""]
    return "\n".join(lines)


def pct_text(v: float) -> str:
    return f"{100 * v:.1f} %"
