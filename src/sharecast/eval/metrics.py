"""Image quality of a recovered image against the plain one: PSNR, max error, exact pixels.

Both images are ``uint8 (H, W, 3)`` rendered colours ⌊C⌋ (associated colour, i.e. over a
black background). With the per-channel error e = recovered − plain over all H·W·3 values,

    MSE  = mean(e²),   PSNR = 10·log10(255² / MSE) dB,

and PSNR = ∞ **exactly** when the images are identical (MSE = 0); no epsilon is added, so
a finite PSNR always means at least one value differs. Max error is max |e|; exact pixels
are the pixels whose three channels all agree, counted over the pixels the plain image's
rays hit (pixel opacity > 0) — background pixels are black in both and would only inflate
the figure.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

PEAK = 255.0


def _pair(recovered: np.ndarray, plain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(recovered)
    b = np.asarray(plain)
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    if a.size == 0:
        raise ValueError("empty images")
    return a.astype(np.int64), b.astype(np.int64)


def mse(recovered: np.ndarray, plain: np.ndarray) -> float:
    """Mean squared error over every value (0..255 scale)."""
    a, b = _pair(recovered, plain)
    return float(np.mean((a - b) ** 2))


def psnr(recovered: np.ndarray, plain: np.ndarray, *, peak: float = PEAK) -> float:
    """10·log10(peak² / MSE) in dB; ``math.inf`` exactly when the images are equal."""
    m = mse(recovered, plain)
    if m == 0.0:
        return math.inf
    return 10.0 * math.log10(peak * peak / m)


def format_psnr(value: float, digits: int = 2) -> str:
    """``"∞ (identical)"`` for an infinite PSNR, else the dB figure."""
    if math.isinf(value):
        return "∞ (identical)"
    return f"{value:.{digits}f} dB"


@dataclass(frozen=True)
class ImageQuality:
    """How a recovered image differs from the plain one (see the module docstring)."""

    psnr_db: float
    max_error: int
    mean_abs_error: float
    exact_pixels: float  # fraction of covered pixels with all channels equal
    covered_pixels: int  # pixels with opacity > 0 in the plain image
    differing_values: int  # channel values that differ, whole image

    @property
    def identical(self) -> bool:
        return self.differing_values == 0

    def psnr_text(self) -> str:
        return format_psnr(self.psnr_db)

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["psnr_db"] = None if math.isinf(self.psnr_db) else self.psnr_db  # JSON has no ∞
        d["identical"] = self.identical
        return d


def compare_images(
    recovered: np.ndarray, plain: np.ndarray, plain_alpha: np.ndarray | None = None
) -> ImageQuality:
    """:class:`ImageQuality` of ``recovered`` against ``plain`` (alpha: the plain opacity)."""
    a, b = _pair(recovered, plain)
    err = np.abs(a - b)
    pixel_exact = (err == 0).all(axis=-1)
    if plain_alpha is None:
        covered = np.ones(pixel_exact.shape, dtype=bool)
    else:
        covered = np.asarray(plain_alpha) > 0
        if covered.shape != pixel_exact.shape:
            raise ValueError(f"alpha shape {covered.shape} != image {pixel_exact.shape}")
    ncov = int(covered.sum())
    exact = float(pixel_exact[covered].mean()) if ncov else 1.0
    return ImageQuality(
        psnr(recovered, plain),
        int(err.max()),
        float(err.mean()),
        exact,
        ncov,
        int((err != 0).sum()),
    )


def difference_image(recovered: np.ndarray, plain: np.ndarray) -> np.ndarray:
    """Per-pixel max over channels of |recovered − plain|, int64 (H, W)."""
    a, b = _pair(recovered, plain)
    out: np.ndarray = np.abs(a - b).max(axis=-1)
    return out
