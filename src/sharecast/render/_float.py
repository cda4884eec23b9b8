"""Float compositing, a sample arithmetic of the engine's traversal
(``engine/csrc/arith.hpp``: ``FloatArith``): the plain renderer and the SR-MSSS / SR-RSS
share renderers.

    C = Σ_i O_i · C_{s_i},   C_s = Σ_v D_v C_v   (paper eqs. 1, 3, 5)

with O_i from the loop's front-to-back recurrence. The values may hold any number of
channels (1 .. 8) of the engine's value dtypes: uint8 RGB for the plain renderer, share
values for SR-MSSS (3 channels) and SR-RSS (1 channel). Colour is linear in the voxel
values, which is what makes the schemes work. Each value is converted to float64 before it
is multiplied by its weight; the 8 corners are summed in corner order, then
``acc += O_i·C_s``; two consecutive brick segments merge as ``C_front + C_back``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: the engine's name of this arithmetic
KIND = "float"
#: float64 accumulators C; compositing by opacity (skipping and termination are exact)
ACC = np.float64
COMPOSITES = True


class FloatParams(NamedTuple):
    """Float compositing has no constants of its own (τ and the step are the loop's)."""


PARAMS = FloatParams()
