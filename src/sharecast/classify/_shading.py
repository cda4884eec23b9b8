"""Phong shading with a light fixed in the volume frame (DESIGN §1 step 4, paper section 4.1).

Pre-classification shades each voxel once, independent of the view, so both the light and the
"viewer" are fixed in the volume's world frame (x, y, z as ``Volume.spacing``). The half
vector is ``H = (L + V)/|L + V|`` with the viewer taken at the light (``V = L``), hence
``H = L`` and ``N·H = N·L``: a head-light in the volume frame. Per voxel, with base colour
``c ∈ [0, 1]³`` from the transfer function, normal ``N = −∇f/|∇f|`` and unit light ``L``::

    d = max(0, N·L)          (one-sided)   or   |N·L|   (two-sided, the default: CT
                                                        surfaces face both ways)
    C = 255·c·(k_a + k_d·d) + 255·k_s·d^n              (specular is white)
    C_v = clamp(floor(C + 1/2), 0, 255)                (round half up, to uint8)

Where ``|∇f| ≤ eps`` there is no surface: such voxels get ``d = 1`` for the diffuse term and
**no** specular term, ``C = 255·c·(k_a + k_d)``, so homogeneous interiors are neither black
nor washed out by a highlight. Defaults ``k_a = 0.3, k_d = 0.7, k_s = 0.2, n = 16``
(``k_a + k_d = 1``: a surface facing the light, or a flat interior, keeps its base colour,
plus the highlight). Without shading ``C_v = floor(255·c + 1/2)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._errors import ClassifyError

__all__ = ["Phong", "unit_light", "shade", "quantize"]


@dataclass(frozen=True)
class Phong:
    """Phong coefficients: ambient ``k_a``, diffuse ``k_d``, specular ``k_s``, exponent ``n``."""

    ambient: float = 0.3
    diffuse: float = 0.7
    specular: float = 0.2
    power: float = 16.0
    two_sided: bool = True

    def __post_init__(self) -> None:
        for name in ("ambient", "diffuse", "specular", "power"):
            v = getattr(self, name)
            try:
                ok = math.isfinite(float(v)) and float(v) >= 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ClassifyError(f"Phong {name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))


def unit_light(light: Sequence[float] | np.ndarray) -> np.ndarray:
    """The light direction ``(x, y, z)`` (towards the light, volume frame), normalised."""
    try:
        v = np.asarray(light, dtype=np.float64).reshape(3)
    except (TypeError, ValueError):
        raise ClassifyError(f"light must be three numbers (x, y, z), got {light!r}") from None
    n = float(np.linalg.norm(v))
    if not (math.isfinite(n) and n > 0):
        raise ClassifyError(f"light must be a non-zero finite vector, got {light!r}")
    return v / n


def quantize(col: np.ndarray) -> np.ndarray:
    """``clamp(floor(C + 1/2), 0, 255)`` as uint8 (in place on a float array)."""
    col += 0.5
    np.floor(col, out=col)
    np.clip(col, 0, 255, out=col)
    return col.astype(np.uint8)


def shade(
    base: np.ndarray,
    grad: np.ndarray,
    mag: np.ndarray,
    light: Sequence[float] | np.ndarray,
    phong: Phong | None = None,
    eps: float = 0.0,
) -> np.ndarray:
    """Shaded colour ``C_v`` (uint8, ``base``'s shape) by the module's formula.

    Args:
        base: base colour ``255·c``, float32 ``(..., 3)`` in 0..255.
        grad: gradient ``(..., 3)`` (x, y, z components), float32.
        mag: ``|∇f|`` ``(...)``, float32.
        light: direction towards the light, normalised here.
        phong: coefficients (default :class:`Phong()`).
        eps: gradients with ``|∇f| <= eps`` count as zero (no surface).
    """
    phong = Phong() if phong is None else phong
    L = unit_light(light).astype(np.float32)
    surface = mag > eps
    nl = np.einsum("...i,i->...", grad, -L)  # −∇f·L = |∇f| (N·L)
    np.divide(nl, mag, out=nl, where=surface)
    if phong.two_sided:
        np.abs(nl, out=nl)
    else:
        np.maximum(nl, 0, out=nl)
    np.clip(nl, 0, 1, out=nl)  # |N·L| <= 1 up to float rounding
    nl[~surface] = 1.0
    spec = None
    if phong.specular > 0:
        spec = np.power(nl, np.float32(phong.power))
        spec *= np.float32(255.0 * phong.specular)
        spec[~surface] = 0.0
    nl *= np.float32(phong.diffuse)
    nl += np.float32(phong.ambient)
    col = base * nl[..., None]
    if spec is not None:
        col += spec[..., None]
    return quantize(col)
