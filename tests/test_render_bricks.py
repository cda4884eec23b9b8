"""Bricked voxel storage: the pool of present bricks renders bit-identically to the dense
volume in every arithmetic (plain float, SR-MPVR fixed point, float shares), for several
views, both projections and the view-time controls (crop, clip, jitter, opacity)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_file

from sharecast.classify import classify
from sharecast.field import choose_q
from sharecast.render import ClipPlane, Geometry, PreparedOpacity, ViewOptions, composite, orbit
from sharecast.render.bricks import BrickPool, bricked, exact_u8
from sharecast.render.shares import render_float_shares, render_mod_q
from sharecast.volume import load_volume, shepp_logan_phantom
from sharecast.volume.bricks import BrickGrid

Q = choose_q(4, 6)


def _u8_alpha(alpha: np.ndarray) -> np.ndarray:
    """The wire's uint8 opacity decoded (float32(u)/255), as the datacenter holds it."""
    return np.rint(alpha.astype(np.float64) * 255).astype(np.uint8).astype(np.float32) / 255


def _volume(name: str):
    if name == "phantom":
        rgba = classify(shepp_logan_phantom(48), "colour-coded")
        up = "+z"
    else:
        path = data_file("cthead", "cthead_256x256x113_uint16_be.raw.gz")
        vol = load_volume(path, spacing=(1.0, 1.0, 2.0))
        rgba = classify(vol, "ct-bone")
        up = "-z"
    return rgba, up


def _options(rgba):
    """No controls, jitter, and a crop box with a clip plane and an opacity change."""
    nz, ny, nx = rgba.alpha.shape
    sp, org = np.asarray(rgba.spacing), np.asarray(rgba.origin)
    ext = org + sp * (np.array([nx, ny, nz]) - 1)
    lo, hi = org + 0.15 * (ext - org), org + 0.8 * (ext - org)
    mid = tuple(float(v) for v in (org + ext) / 2)
    return (
        ViewOptions(jitter=False),
        ViewOptions(jitter=True),
        ViewOptions(
            crop=(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]),
            clip=(ClipPlane(mid, (0.3, -0.5, 1.0)),),
            opacity_scale=0.7,
        ),
    )


def _cameras(rgba, up, size):
    shape = rgba.alpha.shape
    for az, el, proj in (
        (30.0, 15.0, "perspective"),
        (200.0, -40.0, "parallel"),
        (95.0, 80.0, "perspective"),
    ):
        yield orbit(
            shape, rgba.spacing, rgba.origin, azimuth=az, elevation=el, width=size, height=size,
            up=up, projection=proj,
        )  # fmt: skip


@pytest.mark.parametrize("name", ["phantom", "cthead"])
@pytest.mark.parametrize("size", [16, 64])
def test_bricked_pool_renders_bit_identically(name, size):
    rgba, up = _volume(name)
    alpha = _u8_alpha(rgba.alpha)
    geom = Geometry(alpha.shape, rgba.spacing, rgba.origin)
    dense = PreparedOpacity.build(alpha, geom)
    rng = np.random.default_rng(7)  # test filler values, not secrets
    shares = rng.integers(0, Q, size=alpha.shape + (3,), dtype=np.int64)
    f1 = rng.integers(0, 2**16, size=alpha.shape + (1,), dtype=np.uint16)
    pool_rgb, prep = bricked(rgba.rgb, alpha, geom, size=size)
    pool_sh, prep_sh = bricked(shares, alpha, geom, size=size)
    pool_f1, _ = bricked(f1, alpha, geom, size=size)
    occ = BrickGrid(alpha.shape, size).occupancy(alpha)
    assert prep.alpha.dtype == np.uint8  # exact k/255 opacity is held as one byte
    assert pool_rgb.shape[0] == occ.sum() * size**3
    if name == "cthead":
        assert not occ.all()  # really sparse
    for cam in _cameras(rgba, up, 48):
        for opts in _options(rgba):
            c0, a0 = composite(rgba.rgb, dense, cam, options=opts)
            c1, a1 = composite(pool_rgb, prep, cam, options=opts)
            assert np.array_equal(c0, c1) and np.array_equal(a0, a1)
            m0 = render_mod_q(shares, dense, cam, q=Q, d=4, f=6, options=opts)
            m1 = render_mod_q(pool_sh, prep_sh, cam, q=Q, d=4, f=6, options=opts)
            assert np.array_equal(m0[0], m1[0]) and np.array_equal(m0[1], m1[1])
        s0 = render_float_shares(f1, dense, cam)
        s1 = render_float_shares(pool_f1, prep, cam)
        assert np.array_equal(s0[0], s1[0]) and np.array_equal(s0[1], s1[1])
    # the per-brick skip grids equal the whole-volume ones
    assert np.array_equal(prep.bmax, dense.bmax) and np.array_equal(prep.cmax, dense.cmax)


def test_float_opacity_and_unchecked_bricks_still_identical():
    """Opacity that is not k/255 stays float32 in the pool, and the fixed-point wide path
    (every product through mulmod) reads the pool like the fast one."""
    rgba, up = _volume("phantom")
    geom = Geometry(rgba.alpha.shape, rgba.spacing, rgba.origin)
    assert exact_u8(rgba.alpha) is None
    dense = PreparedOpacity.build(rgba.alpha, geom)
    pool, prep = bricked(rgba.rgb, rgba.alpha, geom, size=8)
    assert prep.alpha.dtype == np.float32
    big_q = 2**61 - 1  # a prime above the fast path's bound: the checked mulmod path
    for cam in _cameras(rgba, up, 32):
        assert np.array_equal(composite(rgba.rgb, dense, cam)[0], composite(pool, prep, cam)[0])
        vals = rgba.rgb.astype(np.int64)
        pv, pp = bricked(vals, rgba.alpha, geom, size=8)
        m0 = render_mod_q(vals, dense, cam, q=big_q, d=4, f=6)
        m1 = render_mod_q(pv, pp, cam, q=big_q, d=4, f=6)
        assert np.array_equal(m0[0], m1[0])


def test_pool_slots_in_any_order():
    """The table, not the slot order, places a brick: a pool filled in shuffled slot order
    (as an LRU cache fills it) renders like the dense volume; a dense array is refused
    where the pool is expected."""
    rgba, up = _volume("phantom")
    alpha = _u8_alpha(rgba.alpha)
    geom = Geometry(alpha.shape, rgba.spacing, rgba.origin)
    grid = BrickGrid(alpha.shape, 16)
    present = list(grid.present_indices(grid.occupancy(alpha)))
    order = np.random.default_rng(3).permutation(len(present))  # test shuffle, not secret
    pool = BrickPool(geom, slots=len(present) + 2, channels=3, dtype=np.uint8, size=16)
    a8 = exact_u8(alpha)
    for slot, j in enumerate(order):
        idx = present[j]
        pool.put(int(slot) + 2, idx, rgba.rgb[grid.slices(idx)], a8[grid.slices(idx)])
    dense = PreparedOpacity.build(alpha, geom)
    for cam in _cameras(rgba, up, 32):
        c0, t0 = composite(rgba.rgb, dense, cam)
        c1, t1 = composite(pool.values, pool.prepared, cam)
        assert np.array_equal(c0, c1) and np.array_equal(t0, t1)
    with pytest.raises(ValueError, match="brick pool"):
        composite(rgba.rgb, pool.prepared, cam)


def test_reusing_a_slot_unmaps_only_the_brick_it_held():
    """A slot handed to another brick drops the brick it held from the table, and only
    that one (also after the brick moved to another slot)."""
    geom = Geometry((8, 8, 8))
    pool = BrickPool(geom, slots=2, channels=3, dtype=np.int64, size=4)
    grid = pool.grid
    v = np.ones((4, 4, 4, 3), np.int64)
    a = np.ones((4, 4, 4), np.uint8)
    A, B, C = (0, 0, 0), (0, 0, 1), (1, 1, 1)
    pool.put(0, A, v, a)
    pool.put(0, B, v * 2, a)  # slot 0 reused: A is gone
    assert pool.slot_of(A) == -1 and pool.slot_of(B) == 0
    pool.put(1, A, v * 3, a)
    pool.put(0, C, v * 4, a)  # B is gone, A (slot 1) stays
    assert pool.slot_of(B) == -1 and pool.slot_of(A) == 1 and pool.slot_of(C) == 0
    pool.put(1, C, v * 5, a)  # C moves to slot 1: A is gone, slot 0 no longer maps C
    assert pool.slot_of(A) == -1 and pool.slot_of(C) == 1
    pool.put(0, B, v * 6, a)  # slot 0's old brick C now lives in slot 1: untouched
    assert pool.slot_of(C) == 1 and pool.slot_of(B) == 0
    assert (pool.table >= 0).sum() == 2 and grid.nbricks == 8
