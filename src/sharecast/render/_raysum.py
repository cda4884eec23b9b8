"""Float ray sum, a sample arithmetic of :mod:`sharecast.render._loop`: the plain X-ray
(digitally reconstructed radiograph) reference of the ``xray`` scheme.

    S = Σ_i Δ·μ_{s_i},   μ_s = Σ_v D_v μ_v   (a Riemann sum of ∫ μ ds along the ray)

over every sample of the ray's interval inside the box of voxel centres (no opacity, no
skipping, no termination: ``COMPOSITES = False``). Δ is the sample spacing in world units
(mm for medical volumes), so with μ in mm⁻¹ the sum is the dimensionless optical depth.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ._traverse import Voxels, Weights, channel_at

#: float64 accumulators S
ACC = np.float64
COMPOSITES = False


class RaySumParams(NamedTuple):
    """The sample spacing Δ (world units)."""

    step: float


@njit(inline="always", cache=True)
def add(
    p: RaySumParams, acc: np.ndarray, vox: Voxels, b: np.uint64, w: Weights, weight: float
) -> None:
    """acc += Δ·Σ_v D_v μ_v for every channel (``weight`` is 1)."""
    for ch in range(acc.size):
        acc[ch] += p.step * channel_at(vox, ch, b, w)


@njit(inline="always", cache=True)
def merge(p: RaySumParams, total: float, part: float) -> float:
    """Two stretches of a ray combined: S = S_front + S_back."""
    return total + part
