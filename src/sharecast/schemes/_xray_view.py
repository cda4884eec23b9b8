"""Client-side view of a recovered X-ray ray sum: transmission, window/level, colour map.

All of it runs on the client after recovery, so it can change per view without new share
images (the datacenters never see these settings):

    v = Ŝ, or v = exp(−Ŝ) with ``transmission`` (the fraction of the beam that gets through)
    g = clip((v − (level − window/2)) / window, 0, 1)
    rgb = colormap(g)

Without a window/level the 1st–99th percentile of v over the pixels whose ray met the
volume (Ŝ > 0) is shown (computed on the client, from the recovered image only).
Colour maps: ``grey`` (0 black, 1 white), ``inverted`` (1 − g: a film radiograph with
``transmission``, bone white), ``hot`` (black–red–yellow–white).
"""

from __future__ import annotations

import numpy as np

COLORMAPS = ("grey", "inverted", "hot")


def auto_window(v: np.ndarray, hit: np.ndarray) -> tuple[float, float]:
    """(window, level) spanning the 1st–99th percentile of ``v[hit]`` (or all of v)."""
    sel = v[hit] if hit.any() else v.reshape(-1)
    if sel.size == 0:
        return 1.0, 0.5
    lo, hi = (float(x) for x in np.percentile(sel, [1.0, 99.0]))
    if not hi > lo:
        hi = lo + 1e-9
    return hi - lo, (hi + lo) / 2


def window_level(v: np.ndarray, window: float, level: float) -> np.ndarray:
    """g = clip((v − (level − window/2)) / window, 0, 1), float64."""
    if not window > 0:
        raise ValueError(f"window must be positive, got {window}")
    out: np.ndarray = np.clip((v - (level - window / 2.0)) / window, 0.0, 1.0)
    return out


def colorize(g: np.ndarray, colormap: str = "grey") -> np.ndarray:
    """uint8 (H, W, 3) of g in [0, 1] through a colour map of :data:`COLORMAPS`."""
    if colormap == "grey":
        rgb = np.repeat(g[..., None], 3, axis=-1)
    elif colormap == "inverted":
        rgb = np.repeat(1.0 - g[..., None], 3, axis=-1)
    elif colormap == "hot":
        rgb = np.stack(
            [np.clip(3 * g, 0, 1), np.clip(3 * g - 1, 0, 1), np.clip(3 * g - 2, 0, 1)], -1
        )
    else:
        raise ValueError(f"colour map must be one of {COLORMAPS}, got {colormap!r}")
    out: np.ndarray = np.floor(rgb * 255.0 + 0.5).astype(np.uint8)
    return out


def picture(
    ray_sum: np.ndarray,
    window: float | None = None,
    level: float | None = None,
    *,
    transmission: bool = False,
    colormap: str = "grey",
) -> np.ndarray:
    """uint8 (H, W, 3) picture of a ray sum Ŝ (H, W) (module docstring)."""
    s = np.asarray(ray_sum, dtype=np.float64)
    v = np.exp(-s) if transmission else s
    if window is None or level is None:
        w0, l0 = auto_window(v, s > 0)
        window = w0 if window is None else window
        level = l0 if level is None else level
    return colorize(window_level(v, float(window), float(level)), colormap)
