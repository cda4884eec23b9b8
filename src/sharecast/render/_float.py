"""Float compositing, a sample arithmetic of :mod:`sharecast.render._loop`: the plain
renderer and the SR-MSSS / SR-RSS share renderers.

Front to back over the samples s_1, s_2, … of a ray (DESIGN §1; the paper's eq. 5
indexes back to front, it is the same sum):

    O_i = A_{s_i} · T_i,   T_{i+1} = T_i · (1 − A_{s_i}),   T_1 = 1,
    C   = Σ_i O_i · C_{s_i},   C_s = Σ_v D_v C_v   (paper eqs. 1, 3, 5),
    A   = Σ_i O_i = 1 − T.

The values may hold any number of channels of any numeric dtype: uint8 RGB for the
plain renderer, share values for SR-MSSS (3 channels) and SR-RSS (1 channel). Colour
is linear in the voxel values, which is what makes the schemes work.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ._traverse import Voxels, Weights, channel_at, opacity_at

#: float64 accumulators C; a sample with A_s = 0 adds nothing (empty-space skipping is exact)
ACC = np.float64
SKIPS_EMPTY = True


class FloatParams(NamedTuple):
    """Float compositing has no constants of its own (τ and the step are the loop's)."""


PARAMS = FloatParams()


@njit(inline="always", cache=True)
def sample(
    params: FloatParams, acc: np.ndarray, vox: Voxels, b: np.uint64, w: Weights, trans: float
) -> float:
    """acc += O_i·C_s with O_i = A_s·T; returns T·(1 − A_s)."""
    a_s = opacity_at(vox, b, w)
    if a_s > 0.0:
        o_i = a_s * trans
        for ch in range(acc.size):
            acc[ch] += o_i * channel_at(vox, ch, b, w)
        trans = trans * (1.0 - a_s)
    return trans
