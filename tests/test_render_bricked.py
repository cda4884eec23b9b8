"""Brick rendering with sort-last compositing (render.bricked) against the single pass.

Every check is bit-for-bit: the bricked image of any arithmetic equals the one loop's
image rendered with the same brick segment size (``segment_size``), share images and the
images recovered from them included; recovered images stay within ±1 of the plain render.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import data_file

from sharecast.classify import classify
from sharecast.render import (
    INTERACTIVE_TAU,
    ClipPlane,
    Geometry,
    PreparedOpacity,
    ViewOptions,
    composite,
    look_at,
    orbit,
    render,
)
from sharecast.render import bricked as bk
from sharecast.render._loop import current_segment, segment_size
from sharecast.render._traverse import march_of
from sharecast.render.rays import RayCamera
from sharecast.render.shares import render_raysum_mod_q
from sharecast.schemes import default_params, get_scheme, recover, render_share, share_volume
from sharecast.schemes.xray import MuVolume
from sharecast.volume import Volume, load_volume, shepp_logan_phantom
from sharecast.volume.bricks import BrickGrid


def _phantom():
    return classify(shepp_logan_phantom(40), "colour-coded")


def _views(g: Geometry, size=(40, 32)):
    """Parallel and perspective views; the last is close up, so brick order varies per pixel."""
    out = [
        orbit(g.shape, g.spacing, g.origin, azimuth=az, elevation=el, width=size[0],
              height=size[1], projection=pr)
        for az, el, pr in ((30, 20, "perspective"), (200, -35, "parallel"), (95, 70, "perspective"))
    ]  # fmt: skip
    sp = np.array(g.spacing)
    centre = np.array(g.origin) + (np.array(g.shape[::-1], dtype=float) - 1) / 2.0 * sp
    ext = np.array(g.shape[::-1]) * sp
    eye = centre + [0.01 * ext[0], -0.56 * ext[1], 0.02 * ext[2]]
    out.append(look_at(tuple(eye), tuple(centre), width=size[0], height=size[1], fov_y=100.0))
    return out


def _bricked_sv(sv, size):
    return dataclasses.replace(sv, values=bk.bricked_values(sv.values, size))


def test_segment_size_default_and_validation():
    assert current_segment() == 64
    with segment_size(8):
        assert current_segment() == 8
    assert current_segment() == 64
    with pytest.raises(ValueError, match="power of two"):
        with segment_size(12):
            pass


@pytest.mark.parametrize("size", [8, 16])
def test_plain_bricked_is_bit_identical(size):
    rgba = _phantom()
    g = Geometry.of(rgba)
    prep = PreparedOpacity.build(rgba.alpha, g)
    options = (
        ViewOptions(),
        ViewOptions(jitter=False, tau=INTERACTIVE_TAU),
        ViewOptions(opacity_scale=2.5, clip=(ClipPlane((20.0, 20.0, 20.0), (0.3, 1.0, -0.2)),)),
    )
    with segment_size(size):
        for cam in _views(g):
            for opt in options:
                c0, a0 = composite(rgba.rgb, prep, cam, options=opt)
                src = bk.bricked_values(rgba.rgb, size)
                c1, a1 = composite(src, prep, cam, options=opt)
                assert np.array_equal(c0, c1) and np.array_equal(a0, a1)
                assert len(src.rendered) > 4  # several bricks took part
    # and the segmented single pass differs from the unsegmented one by rounding only
    cam = _views(g)[0]
    with segment_size(size):
        c_seg, _ = composite(rgba.rgb, prep, cam)
    c_one, _ = composite(rgba.rgb, prep, cam)  # 40³: one 64-brick, no segments
    assert np.abs(c_one - c_seg).max() < 1e-9 and c_one.max() > 10


def test_sort_last_reads_uint8_opacity_as_k_over_255():
    """Regression (found while recording the golden images on 7015050): the brick pass
    converted a uint8 brick opacity u to float32 u instead of u/255, so a sort-last render
    of an opacity held as uint8 (the store's layout whenever A = k/255 exactly, what a
    Dask worker passes) was wrong by up to 149 levels. It must equal the dense render."""
    rgba = _phantom()
    g = Geometry.of(rgba)
    a8 = np.rint(rgba.alpha * 255).astype(np.uint8)
    exact = (a8.astype(np.float32) / np.float32(255)).astype(np.float32)
    prep8 = PreparedOpacity.build(a8, g)
    cam = _views(g)[0]
    with segment_size(8):
        c0, a0 = composite(rgba.rgb, prep8, cam)
        c1, a1 = composite(bk.bricked_values(rgba.rgb, 8), prep8, cam)
        c2, _ = composite(rgba.rgb, PreparedOpacity.build(exact, g), cam)
    assert np.array_equal(c0, c1) and np.array_equal(a0, a1)
    assert np.array_equal(c0, c2) and c0.max() > 10


def test_brick_order_differs_per_pixel_in_the_close_up():
    """In the close-up perspective view some rays cross the brick columns in +x order and
    others in −x order (the eye lies inside the volume's x range), so no single sort of
    the bricks serves every pixel: the tests above cover per-pixel visibility orders."""
    rgba = _phantom()
    g = Geometry.of(rgba)
    prep = PreparedOpacity.build(rgba.alpha, g)
    march = march_of(g.default_step(), 0.5e-6, True, g.shape, g.spacing, g.origin, ViewOptions())
    grid = BrickGrid(g.shape, 8)
    signs = []
    for cam in (_views(g)[-1], _views(g)[1]):
        plan = bk.plan_bricks(prep.grids, g, cam, march, grid)
        steps: set[int] = set()
        for r in range(plan.width * plan.height):
            bx = [grid.unflat(int(b))[2] for b in plan.brick[plan.ptr[r] : plan.ptr[r + 1]]]
            steps.update(int(np.sign(b - a)) for a, b in zip(bx[:-1], bx[1:], strict=True))
        signs.append(steps - {0})
        assert plan.pixel_bounds(plan.bricks()[0]) is not None
    assert signs[0] == {-1, 1}  # close up: both directions
    assert len(signs[1]) == 1  # parallel: one direction for every ray


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
def test_share_images_bricked_are_bit_identical(scheme):
    rgba = _phantom()
    g = Geometry.of(rgba)
    p = default_params(scheme)
    svs = share_volume(rgba, p)
    with segment_size(8):
        for cam in _views(g, size=(24, 20))[::2] + _views(g, size=(24, 20))[-1:]:
            one = [render_share(sv, cam) for sv in svs]
            two = [render_share(_bricked_sv(sv, 8), cam) for sv in svs]
            for a, b in zip(one, two, strict=True):
                assert np.array_equal(a.values, b.values) and a.values.dtype == b.values.dtype
                assert np.array_equal(a.opacity, b.opacity) and a.binding == b.binding
            r1, r2 = recover(one), recover(two)
            plain = render(rgba, cam, tau=p.tau)
            assert np.array_equal(r1.rgb, r2.rgb) and r2.verified
            assert np.abs(r2.rgb.astype(int) - plain.rgb).max() <= 1


def test_xray_ray_sum_bricked_is_exact():
    xr = get_scheme("xray")
    p = xr.params()
    mu = shepp_logan_phantom(24).data.astype(np.float64)
    mv = MuVolume(np.clip(np.floor(mu / mu.max() * 5000), 0, 10_000).astype(np.int64), p.d)
    sv = share_volume(mv, p)[0]
    g = Geometry(sv.shape, sv.spacing, sv.origin)
    for cam in _views(g, size=(16, 12)):
        one = render_raysum_mod_q(sv.values, g, cam, q=p.q, f=p.f)
        two = render_raysum_mod_q(bk.bricked_values(sv.values, 8), g, cam, q=p.q, f=p.f)
        assert np.array_equal(one, two) and one.any()


def test_plan_in_chunks_and_refusals(monkeypatch):
    rgba = _phantom()
    g = Geometry.of(rgba)
    prep = PreparedOpacity.build(rgba.alpha, g)
    cam = _views(g)[0]
    march = march_of(g.default_step(), 0.5e-6, True, g.shape, g.spacing, g.origin, ViewOptions())
    grid = BrickGrid(g.shape, 16)
    whole = bk.plan_bricks(prep.grids, g, cam, march, grid)
    monkeypatch.setattr(bk, "PLAN_CHUNK_BYTES", 28 * 9 * 37)  # chunks of 37 rays
    parts = bk.plan_bricks(prep.grids, g, cam, march, grid)
    for name in ("ptr", "brick", "t_entry", "i0", "i1", "alpha", "order", "starts"):
        assert np.array_equal(getattr(whole, name), getattr(parts, name)), name
    # a brick's segments rendered against another brick's voxels are refused
    from sharecast.render import _float

    tasks = bk.brick_tasks(_float, _float.PARAMS, whole, g, cam, march)
    f0, f1 = list(tasks)[:2]
    box = bk.brick_box(grid, tasks[f1].brick)
    wrong = tasks[f0]._replace(brick=tasks[f1].brick)
    with pytest.raises(ValueError, match="leave the brick"):
        bk.render_brick(wrong, rgba.rgb[box], rgba.alpha[box])
    with pytest.raises(ValueError, match="missing"):
        bk.composite_partials(_float, _float.PARAMS, whole, {}, 3)
    with pytest.raises(ValueError, match="does not match"):
        bk.plan_bricks(prep.grids, g, cam, march, BrickGrid((8, 8, 8), 4))
    assert isinstance(tasks[f0].cam, RayCamera)


def test_real_data_all_schemes_bricked():
    """CT head (every other voxel, 128×128×57) in 32-voxel bricks (4×4×2), two views
    (one a close perspective), all three schemes: bricked share images equal the single
    pass's, recovered images equal and within ±1 of the plain render."""
    vol = load_volume(data_file("cthead", "cthead_256x256x113_uint16_be.raw.gz"))
    sub = np.ascontiguousarray(vol.data[::2, ::2, ::2])
    vol = Volume(sub, tuple(s * 2 for s in vol.spacing), vol.origin, vol.source, dict(vol.meta))
    rgba = classify(vol, "ct-bone")
    g = Geometry.of(rgba)
    cams = [_views(g, size=(48, 40))[0], _views(g, size=(48, 40))[-1]]
    with segment_size(32):
        for scheme in ("mpvr", "msss", "rss"):
            p = default_params(scheme)
            svs = share_volume(rgba, p)[: p.k]
            prep = PreparedOpacity.build(rgba.alpha, g)
            for cam in cams:
                one = [render_share(sv, cam, prepared=prep) for sv in svs]
                two = [render_share(_bricked_sv(sv, 32), cam, prepared=prep) for sv in svs]
                for a, b in zip(one, two, strict=True):
                    assert np.array_equal(a.values, b.values), scheme
                r1, r2 = recover(one), recover(two)
                plain = render(rgba, cam, tau=p.tau, prepared=prep)
                assert np.array_equal(r1.rgb, r2.rgb), scheme
                assert np.abs(r2.rgb.astype(int) - plain.rgb).max() <= 1, scheme
                assert (plain.alpha > 0).mean() > 0.1
