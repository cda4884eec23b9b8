"""The float line integral, a sample arithmetic of the engine's one traversal.

``render/_raysum.py`` (``engine/csrc/arith.hpp``: ``RaySumArith``): an X-ray-style line
integral Σ_i C_{s_i}·step over every sample of the ray, which ignores the opacity, never
terminates and must not be skipped (``COMPOSITES = False``) — the shape of the
secret-shared X-ray scheme, in float. Known answers from a linear ramp (trilinear
interpolation is exact on it).
"""

from __future__ import annotations

import numpy as np
import pytest

from sharecast.render import Geometry, PreparedOpacity, _raysum, look_at
from sharecast.render._loop import cast_rays
from sharecast.render._raysum import RaySumParams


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
        _raysum, RaySumParams(step), vals, prep.grids, geom, cam,
        step=step, tau=0.0, skip=True,
    )  # fmt: skip
    k = np.arange(round((n - 1) / step) + 1)
    assert c.dtype == np.float64 and c.shape == (1, 1, 1)
    assert c[0, 0, 0] == pytest.approx(step * np.sum(k * step), rel=1e-12)
    assert a[0, 0] == 0.0  # T stays 1: no opacity was composited


def test_every_arithmetic_module_names_an_engine_instance():
    """Each sample arithmetic of ``render/`` is one instance of the engine's traversal."""
    from sharecast import engine
    from sharecast.render import _fixed, _fixed_packed, _float, _xray

    kinds = [m.KIND for m in (_float, _fixed, _fixed_packed, _raysum, _xray)]
    assert sorted(kinds) == sorted(engine.ARITHMETICS)


def test_an_unknown_arithmetic_is_refused():
    vals = np.zeros((2, 2, 2, 1))
    alpha = np.zeros((2, 2, 2), dtype=np.float32)
    geom = Geometry(alpha.shape)
    prep = PreparedOpacity.build(alpha, geom)
    cam = look_at((-5.0, 0.5, 0.5), (0.0, 0.5, 0.5), width=1, height=1, projection="parallel")

    class Bogus:
        KIND = "bogus"
        ACC = np.float64
        COMPOSITES = False

    with pytest.raises(ValueError, match="arith"):
        cast_rays(
            Bogus, RaySumParams(1.0), vals, prep.grids, geom, cam, step=1.0, tau=0.0, skip=False
        )
