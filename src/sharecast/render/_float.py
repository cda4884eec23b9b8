"""Float compositing, a sample arithmetic of :mod:`sharecast.render._loop`: the plain
renderer and the SR-MSSS / SR-RSS share renderers.

    C = Σ_i O_i · C_{s_i},   C_s = Σ_v D_v C_v   (paper eqs. 1, 3, 5)

with O_i from the loop's front-to-back recurrence. The values may hold any number of
channels of any numeric dtype: uint8 RGB for the plain renderer, share values for
SR-MSSS (3 channels) and SR-RSS (1 channel). Colour is linear in the voxel values, which
is what makes the schemes work.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ._traverse import Voxels, Weights, channel_at

#: float64 accumulators C; compositing by opacity (skipping and termination are exact)
ACC = np.float64
COMPOSITES = True


class FloatParams(NamedTuple):
    """Float compositing has no constants of its own (τ and the step are the loop's)."""


PARAMS = FloatParams()


@njit(inline="always", cache=True)
def add(
    params: FloatParams, acc: np.ndarray, vox: Voxels, b: np.uint64, w: Weights, o_i: float
) -> None:
    """acc += O_i·C_s for every channel."""
    for ch in range(acc.size):
        acc[ch] += o_i * channel_at(vox, ch, b, w)


@njit(inline="always", cache=True)
def merge(params: FloatParams, total: float, part: float) -> float:
    """Two consecutive stretches of a ray combined: C = C_front + C_back (the colour shares
    of the back stretch are already weighted by the front's transmittance)."""
    return total + part
