"""Pictures side by side with captions (matplotlib): rendered images, share images and
difference maps in a grid, one row per scheme or data set.

A difference panel shows max over R, G, B of |recovered − plain| per pixel on a colour
scale from 0 to its maximum (at least 1), with a colour bar in 0..255 levels, so "all
black" means identical and a single differing value is visible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: inches per panel edge and dots per inch: a 512² image is shown at about 400 pixels.
PANEL_IN = 2.9
DPI = 140


@dataclass(frozen=True)
class Panel:
    """One picture: an RGB uint8 image (``kind="rgb"``) or a 2-D error map (``"diff"``)."""

    image: np.ndarray
    title: str
    caption: str = ""
    kind: str = "rgb"


def _agg() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def picture_grid(
    path: Path,
    rows: Sequence[Sequence[Panel | None]],
    *,
    row_labels: Sequence[str],
    title: str,
    panel_in: float = PANEL_IN,
    dpi: int = DPI,
) -> Path:
    """Write a grid of panels (``None`` leaves a cell empty) to ``path``."""
    plt = _agg()
    nrows = len(rows)
    ncols = max(len(r) for r in rows)
    if len(row_labels) != nrows:
        raise ValueError(f"{nrows} rows but {len(row_labels)} row labels")
    fig, axes = plt.subplots(
        nrows,
        ncols,
        figsize=(ncols * panel_in + 0.6, nrows * (panel_in + 0.55) + 0.5),
        squeeze=False,
        layout="constrained",
    )
    for i, row in enumerate(rows):
        for j in range(ncols):
            ax = axes[i][j]
            ax.set_xticks([])
            ax.set_yticks([])
            p = row[j] if j < len(row) else None
            if p is None:
                ax.set_axis_off()
                continue
            if p.kind == "diff":
                vmax = max(1.0, float(np.max(p.image)))
                im = ax.imshow(
                    p.image, cmap="inferno", vmin=0.0, vmax=vmax, interpolation="nearest"
                )
                cb = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)
                cb.set_label("|error| (levels of 255)", fontsize=7)
                cb.ax.tick_params(labelsize=7)
            else:
                ax.imshow(p.image, interpolation="nearest")
            ax.set_title(p.title, fontsize=8.5)
            if p.caption:
                ax.set_xlabel(p.caption, fontsize=7.5)
            if j == 0:
                ax.set_ylabel(row_labels[i], fontsize=9)
    fig.suptitle(title, fontsize=10.5)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, facecolor="white", pil_kwargs={"compress_level": 4})
    plt.close(fig)
    return path
