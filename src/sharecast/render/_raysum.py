"""Float ray sum, a sample arithmetic of the engine's traversal
(``engine/csrc/arith.hpp``: ``RaySumArith``): the plain X-ray
(digitally reconstructed radiograph) reference of the ``xray`` scheme.

    S = Σ_i Δ·μ_{s_i},   μ_s = Σ_v D_v μ_v   (a Riemann sum of ∫ μ ds along the ray)

over every sample of the ray's interval inside the box of voxel centres (no opacity, no
skipping, no termination: ``COMPOSITES = False``). Δ is the sample spacing in world units
(mm for medical volumes), so with μ in mm⁻¹ the sum is the dimensionless optical depth.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: the engine's name of this arithmetic
KIND = "raysum"
#: float64 accumulators S (``acc += Δ·μ_s`` per sample)
ACC = np.float64
COMPOSITES = False


class RaySumParams(NamedTuple):
    """The sample spacing Δ (world units)."""

    step: float
