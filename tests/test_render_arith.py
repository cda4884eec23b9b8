"""A new sample arithmetic plugs into the one ray loop without touching it.

This test module is itself a sample arithmetic (``ACC``, ``COMPOSITES``, ``add``): an
X-ray-style line integral Σ_i C_{s_i}·step over every sample of the ray, which ignores the
opacity, never terminates and must not be skipped (``COMPOSITES = False``) — the shape of
the secret-shared X-ray scheme, in float.
"""

from __future__ import annotations

import sys
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit

from sharecast.render import Geometry, PreparedOpacity, look_at
from sharecast.render._loop import cast_rays
from sharecast.render._traverse import channel_at

ACC = np.float64
COMPOSITES = False


class LineParams(NamedTuple):
    step: float


@njit(inline="always", cache=True)
def add(p, acc, vox, b, w, weight):
    for ch in range(acc.size):
        acc[ch] += channel_at(vox, ch, b, w) * p.step * weight


@pytest.mark.parametrize("step", [1.0, 0.5, 0.25])
def test_line_integral_of_a_ramp(step):
    """Values v = x on a 3-wide grid of n voxels along x, all opacity 0: a parallel ray
    along +x through y = z = 1 samples p_x = 0, step, 2·step, …, n−1 (trilinear
    interpolation is exact on a linear ramp), so the sum is step·Σ_k k·step."""
    n = 9
    vals = np.broadcast_to(np.arange(n, dtype=np.float64), (3, 3, n))[..., None].copy()
    alpha = np.zeros((3, 3, n), dtype=np.float32)  # every block empty: skipping would drop all
    geom = Geometry(alpha.shape)
    prep = PreparedOpacity.build(alpha, geom)
    cam = look_at((-5.0, 1.0, 1.0), (0.0, 1.0, 1.0), width=1, height=1, projection="parallel")
    c, a = cast_rays(
        sys.modules[__name__], LineParams(step), vals, prep.grids, geom, cam,
        step=step, tau=0.0, skip=True,
    )  # fmt: skip
    k = np.arange(round((n - 1) / step) + 1)
    assert c.dtype == np.float64 and c.shape == (1, 1, 1)
    assert c[0, 0, 0] == pytest.approx(step * np.sum(k * step), rel=1e-12)
    assert a[0, 0] == 0.0  # T stays 1: no opacity was composited
