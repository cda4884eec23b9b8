"""Empty-space skipping with the distance grid (``_skip.empty_distance``,
``skip_cube``): the grid is the chessboard distance to the nearest occupied block, and
skipping with it leaves every image bit-identical to the loop without skipping and to the
two-grid skipping, for the float and the fixed-point (SR-MPVR) arithmetic."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sharecast.classify import RGBAVolume
from sharecast.field import choose_q
from sharecast.render import ClipPlane, Geometry, PreparedOpacity, ViewOptions, composite, orbit
from sharecast.render._skip import MAX_DIST, empty_distance
from sharecast.render.shares import render_mod_q


def _brute_distance(occ: np.ndarray) -> np.ndarray:
    """min over occupied blocks o of max_axis |b − o| (chessboard), MAX_DIST if none."""
    pts = np.argwhere(occ > 0)
    out = np.full(occ.shape, MAX_DIST, dtype=np.int64)
    for b in itertools.product(*(range(n) for n in occ.shape)):
        if pts.size:
            out[b] = min(MAX_DIST, int(np.abs(pts - np.array(b)).max(axis=1).min()))
    return out


@pytest.mark.parametrize("shape", [(1, 1, 1), (5, 6, 7), (3, 1, 9), (8, 8, 8), (2, 9, 4)])
@pytest.mark.parametrize("density", [0.0, 0.02, 0.2, 1.0])
def test_empty_distance_is_the_chessboard_distance(shape, density):
    rng = np.random.default_rng(hash((shape, density)) % 2**32)
    occ = (rng.random(shape) < density).astype(np.float32) * rng.random(shape).astype(np.float32)
    got = empty_distance(occ)
    assert got.dtype == np.uint8 and got.shape == shape
    assert np.array_equal(got.astype(np.int64), _brute_distance(occ))


def test_empty_distance_saturates():
    """A 300-block row with one occupied block: distances 0 … 254, then 255 (a shorter
    jump than the true distance, so still exact)."""
    occ = np.zeros((1, 1, 300), dtype=np.float32)
    occ[0, 0, 0] = 0.5
    d = empty_distance(occ)[0, 0].astype(np.int64)
    assert np.array_equal(d, np.minimum(np.arange(300), MAX_DIST))


def _sparse_rgba(shape, seed, spacing):
    """Scattered opaque specks and a blob in empty space: many occupied blocks next to
    empty ones, where a jump that went one sample too far would show."""
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, shape + (3,), dtype=np.uint8)
    alpha = np.zeros(shape, dtype=np.float32)
    specks = rng.random(shape) < 0.004
    alpha[specks] = rng.random(int(specks.sum())).astype(np.float32)
    z, y, x = (s // 2 for s in shape)
    alpha[z - 2 : z + 3, y - 3 : y + 2, x - 1 : x + 4] = 0.3
    return RGBAVolume(rgb, alpha, spacing=spacing)


VIEWS = [(0.0, 0.0, "parallel"), (90.0, 0.0, "parallel"), (0.0, 90.0, "parallel")] + [
    (az, el, proj)
    for az, el in ((33.0, 17.0), (160.0, -40.0), (251.0, 63.0))
    for proj in ("perspective", "parallel")
]
OPTIONS = [
    ViewOptions(),
    ViewOptions(jitter=False),
    ViewOptions(
        crop=(3.0, 25.0, 2.0, 20.0, 1.0, 24.0),
        clip=(ClipPlane((12.0, 10.0, 9.0), (1.0, -0.4, 0.3)),),
        opacity_curve=((0.0, 0.0), (0.2, 0.6), (1.0, 1.0)),
        opacity_scale=1.5,
    ),
]


@pytest.mark.parametrize("dist_shift", [0, 1, 2, 3, 4])
def test_distance_skipping_is_bit_identical(dist_shift):
    vol = _sparse_rgba((26, 23, 29), seed=dist_shift, spacing=(1.0, 0.8, 1.3))
    g = Geometry.of(vol)
    with_dist = PreparedOpacity.build(vol.alpha, g, dist_shift=dist_shift)
    two_grids = PreparedOpacity.build(vol.alpha, g, dist_shift=None)
    assert with_dist.dist.shape == PreparedOpacity.build(vol.alpha, g, shift=dist_shift).bmax.shape
    q = choose_q(4, 6)
    shares = np.random.default_rng(1).integers(0, q, vol.rgb.shape, dtype=np.int64)
    lit = 0
    for (az, el, proj), opt in itertools.product(VIEWS, OPTIONS):
        cam = orbit(g.shape, g.spacing, azimuth=az, elevation=el, width=29, height=23,
                    projection=proj)  # fmt: skip
        for tau in (0.0, 0.03):
            c1, a1 = composite(vol.rgb, with_dist, cam, tau=tau, options=opt)
            c0, a0 = composite(vol.rgb, with_dist, cam, tau=tau, skip=False, options=opt)
            c2, a2 = composite(vol.rgb, two_grids, cam, tau=tau, options=opt)
            assert np.array_equal(c1, c0) and np.array_equal(a1, a0)
            assert np.array_equal(c1, c2) and np.array_equal(a1, a2)
            lit += int((a1 > 0).sum())
        m1, b1 = render_mod_q(shares, with_dist, cam, q=q, d=4, f=6, options=opt)
        m2, b2 = render_mod_q(shares, two_grids, cam, q=q, d=4, f=6, options=opt)
        assert np.array_equal(m1, m2) and np.array_equal(b1, b2)
    assert lit > 1000  # the views do see the specks and the blob


def test_no_opacity_skips_everything():
    """An all-transparent volume: every block at the saturated distance, black images."""
    vol = RGBAVolume(np.full((9, 10, 11, 3), 200, np.uint8), np.zeros((9, 10, 11), np.float32))
    g = Geometry.of(vol)
    prep = PreparedOpacity.build(vol.alpha, g)
    assert (prep.dist == MAX_DIST).all()
    cam = orbit(g.shape, g.spacing, azimuth=20.0, elevation=10.0, width=12, height=12)
    c, a = composite(vol.rgb, prep, cam)
    assert not c.any() and not a.any()
