"""Image output: PNG (RGBA, or RGB over a background) and side-by-side figures.

The renderer's colour C = Σ O_i C_{s_i} is *associated* (premultiplied by the pixel
opacity A). For a straight-alpha RGBA PNG the colour is C / A; over a background
colour b the visible colour is C + (1 − A)·b.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image

#: A colour: a name, ``#rrggbb``, or an (r, g, b) triple of 0..255.
ColorSpec = str | Sequence[int]


def parse_color(spec: ColorSpec) -> tuple[int, int, int]:
    """``"black"``, ``"white"``, ``"#rrggbb"`` or an (r, g, b) triple → uint8 triple."""
    named = {
        "black": (0, 0, 0),
        "white": (255, 255, 255),
        "grey": (128, 128, 128),
        "gray": (128, 128, 128),
    }
    if isinstance(spec, str):
        s = spec.strip().lower()
        if s in named:
            return named[s]
        if s.startswith("#") and len(s) == 7:
            try:
                return (int(s[1:3], 16), int(s[3:5], 16), int(s[5:7], 16))
            except ValueError:
                pass
        raise ValueError(f"unknown colour {spec!r}: use a name (black, white, grey) or #rrggbb")
    rgb = tuple(int(v) for v in spec)
    if len(rgb) != 3 or not all(0 <= v <= 255 for v in rgb):
        raise ValueError(f"a colour needs three values 0..255, got {spec!r}")
    return rgb[0], rgb[1], rgb[2]


def over_background(
    rgb: np.ndarray, alpha: np.ndarray, background: ColorSpec = (0, 0, 0)
) -> np.ndarray:
    """Visible colour ``C + (1 − A)·b`` as uint8 (H, W, 3)."""
    b = np.asarray(parse_color(background), dtype=np.float64)
    out = rgb.astype(np.float64) + (1.0 - np.asarray(alpha, dtype=np.float64))[..., None] * b
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def straight_rgba(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Straight-alpha RGBA uint8 (H, W, 4): colour C / A, alpha round(255·A)."""
    a = np.asarray(alpha, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(a[..., None] > 0, rgb.astype(np.float64) / a[..., None], 0.0)
    out = np.empty(rgb.shape[:2] + (4,), dtype=np.uint8)
    out[..., :3] = np.clip(np.round(c), 0, 255).astype(np.uint8)
    out[..., 3] = np.clip(np.round(a * 255.0), 0, 255).astype(np.uint8)
    return out


def save_png(
    path: str | Path,
    rgb: np.ndarray,
    alpha: np.ndarray | None = None,
    *,
    background: ColorSpec | None = None,
) -> Path:
    """Write a rendered image: RGB over ``background`` if given, else straight RGBA
    (or plain RGB when no alpha is given)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if alpha is None:
        img = Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8), "RGB")
    elif background is not None:
        img = Image.fromarray(over_background(rgb, alpha, background), "RGB")
    else:
        img = Image.fromarray(straight_rgba(rgb, alpha), "RGBA")
    img.save(path)
    return path
