"""The compiled renderer against known answers and against the slow numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_file

from sharecast.classify import RGBAVolume
from sharecast.render import (
    Camera,
    Geometry,
    PreparedOpacity,
    composite,
    look_at,
    max_samples_per_ray,
    orbit,
    render,
    save_png,
)
from sharecast.render.reference import reference_composite


def _line_volume(colors, alphas) -> tuple[np.ndarray, np.ndarray]:
    """A 3-wide grid whose centre line (y = z = 1) holds the given samples along x."""
    n = len(alphas)
    col = np.zeros((3, 3, n, 3), dtype=np.float64)
    alp = np.zeros((3, 3, n), dtype=np.float32)
    for i, (c, a) in enumerate(zip(colors, alphas, strict=True)):
        col[1, 1, i] = c
        alp[1, 1, i] = a
    return col, alp


def _axis_camera(n: int) -> Camera:
    # one pixel, a parallel ray along +x through the voxel centres (x, 1, 1)
    return look_at(
        (-5.0, 1.0, 1.0),
        (0.0, 1.0, 1.0),
        (0.0, 0.0, 1.0),
        width=1,
        height=1,
        projection="parallel",
        parallel_scale=1.0,
    )


def test_appendix_a_compositing_known_answer():
    """Paper Appendix A: front to back, s2 first (A = 0.3, C = (104.375, 48.875, 93.25)),
    then s1 (A = 0.406 as printed, C = (42.875, 70.375, 142.25)): the paper prints
    pixel opacity 0.5842 and colour (43, 34, 68)."""
    col, alp = _line_volume(
        [(104.375, 48.875, 93.25), (42.875, 70.375, 142.25), (0, 0, 0)], [0.3, 0.406, 0.0]
    )
    prep = PreparedOpacity.build(alp, Geometry(alp.shape))
    c, a = composite(col, prep, _axis_camera(3), tau=0.0)
    assert a[0, 0] == pytest.approx(0.5842, abs=1e-6)
    assert np.floor(c[0, 0]).astype(int).tolist() == [43, 34, 68]
    # the unfloored composite by hand: 0.3·C_s2 + 0.7·0.406·C_s1
    expect = 0.3 * np.array([104.375, 48.875, 93.25]) + 0.7 * 0.406 * np.array(
        [42.875, 70.375, 142.25]
    )
    np.testing.assert_allclose(c[0, 0], expect, atol=1e-5)


def test_trilinear_midpoint_known_answer():
    """A sample at the centre of a cell has weights 1/8: A_s is the mean of 8 corners."""
    alp = np.zeros((2, 2, 2), dtype=np.float32)
    alp[:] = [[[0.1, 0.2], [0.3, 0.4]], [[0.5, 0.6], [0.7, 0.8]]]
    col = np.zeros((2, 2, 2, 1))
    col[..., 0] = np.arange(8).reshape(2, 2, 2)
    prep = PreparedOpacity.build(alp, Geometry(alp.shape))
    # a ray along +z through (0.5, 0.5): step 1 from eye at z = -3 samples z = 0 and 1 only,
    # so use step 0.5: samples at z = 0, 0.5, 1; check the single sample z = 0.5 via a
    # step that lands only there (eye at z = -2.5, step 3 → t = 3 → z = 0.5)
    cam = look_at(
        (0.5, 0.5, -2.5), (0.5, 0.5, 0.0), (0.0, 1.0, 0.0), width=1, height=1, projection="parallel"
    )
    c, a = composite(col, prep, cam, step=3.0, tau=0.0)
    assert a[0, 0] == pytest.approx(0.45, abs=1e-7)
    assert c[0, 0, 0] == pytest.approx(0.45 * 3.5, abs=1e-6)


def test_pixel_centres_and_row_order():
    """Row 0 is the top of the image: a bright slab at high z shows in the top rows."""
    alp = np.zeros((16, 16, 16), dtype=np.float32)
    alp[12:, :, :] = 0.5  # top (high z) quarter
    rgb = np.full((16, 16, 16, 3), 200, dtype=np.uint8)
    vol = RGBAVolume(rgb, alp)
    g = Geometry.of(vol)
    cam = orbit(
        g.shape, g.spacing, azimuth=0, elevation=0, width=32, height=32, projection="parallel"
    )
    img = render(vol, cam, tau=0.0)
    rows = img.alpha.mean(axis=1)
    lit = np.nonzero(rows > 0)[0]
    assert lit.size > 0 and lit.max() < 16  # only the upper half of the image is lit
    assert rows[lit].min() > 0.3


def _random_rgba(shape, seed, empty_fraction=0.4, spacing=(1.0, 1.0, 1.0)):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, shape + (3,), dtype=np.uint8)
    alpha = (rng.random(shape) ** 3 * 0.4).astype(np.float32)
    alpha[rng.random(shape) < empty_fraction] = 0
    alpha[:, :, : shape[2] // 3] = 0  # a large empty region for skipping
    return RGBAVolume(rgb, alpha, spacing=spacing)


def _compare(vol: RGBAVolume, cam: Camera, tau: float, step=None):
    g = Geometry.of(vol)
    img = render(vol, cam, tau=tau, step=step)
    c, a = reference_composite(vol.rgb, vol.alpha, g, cam, tau=tau, step=step)
    assert np.abs(np.floor(c) - img.rgb.astype(float)).max() <= 1
    assert np.abs(c - img.color).max() < 1e-6
    assert np.abs(a - img.alpha).max() < 1e-5
    return img


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
@pytest.mark.parametrize("az,el", [(0, 0), (37, 21), (200, -60), (90, 90)])
def test_kernel_matches_reference_random(projection, az, el):
    vol = _random_rgba((14, 17, 20), seed=az + 7, spacing=(1.0, 0.7, 1.6))
    g = Geometry.of(vol)
    cam = orbit(
        g.shape,
        g.spacing,
        azimuth=az,
        elevation=el,
        zoom=1.3,
        width=40,
        height=30,
        projection=projection,
    )
    img = _compare(vol, cam, tau=0.0)
    assert (img.alpha > 0).mean() > 0.2


def _raw_rgba(path, dims, *, lo: float, hi: float) -> RGBAVolume:
    """A simple ramp classification, independent of sharecast.classify."""
    v = np.fromfile(path, dtype=np.uint8).reshape(dims[::-1]).astype(np.float32)
    a = np.clip((v - lo) / (hi - lo), 0.0, 1.0) * 0.3
    rgb = np.stack([v, 255 - v, np.abs(128 - v) * 2], axis=-1).clip(0, 255).astype(np.uint8)
    return RGBAVolume(rgb, a.astype(np.float32))


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
@pytest.mark.parametrize("az,el", [(30, 20), (135, -40)])
def test_kernel_matches_reference_bucky(projection, az, el):
    vol = _raw_rgba(data_file("bucky", "bucky_32x32x32_uint8.raw"), (32, 32, 32), lo=30, hi=200)
    g = Geometry.of(vol)
    cam = orbit(
        g.shape, g.spacing, azimuth=az, elevation=el, width=48, height=48, projection=projection
    )
    for tau in (0.0, 0.5e-6, 0.05):
        _compare(vol, cam, tau=tau)


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
def test_kernel_matches_reference_ironprot(projection):
    vol = _raw_rgba(
        data_file("ironprot", "ironprot_68x68x68_uint8.raw"), (68, 68, 68), lo=20, hi=180
    )
    g = Geometry.of(vol)
    cam = orbit(
        g.shape, g.spacing, azimuth=60, elevation=30, width=40, height=40, projection=projection
    )
    _compare(vol, cam, tau=0.5e-6, step=0.8)


def test_skipping_is_bit_identical():
    """The two-grid skipping (no distance grid; the distance grid: test_render_skip.py)."""
    vol = _random_rgba((24, 20, 28), seed=3, empty_fraction=0.7)
    g = Geometry.of(vol)
    for shift, coarse in ((0, 0), (1, 3), (2, 2), (3, 5), (4, 4), (2, 4)):
        prep = PreparedOpacity.build(
            vol.alpha, g, shift=shift, coarse_shift=coarse, dist_shift=None
        )
        for az in (0, 45, 170, 290):
            cam = orbit(g.shape, g.spacing, azimuth=az, elevation=az / 10 - 10, width=32, height=32)
            c1, a1 = composite(vol.rgb, prep, cam, skip=True)
            c0, a0 = composite(vol.rgb, prep, cam, skip=False)
            assert np.array_equal(c1, c0) and np.array_equal(a1, a0)


def test_termination_exactness():
    """Termination at τ = 0 is no termination; kernel and reference agree at any τ,
    and a terminated ray stops with T < τ, so the colour lost is below 255·τ."""
    vol = _random_rgba((16, 16, 16), seed=5, empty_fraction=0.0)
    vol = RGBAVolume(vol.rgb, np.clip(vol.alpha * 4, 0, 1).astype(np.float32))
    g = Geometry.of(vol)
    cam = orbit(g.shape, g.spacing, azimuth=10, elevation=5, width=24, height=24)
    prep = PreparedOpacity.build(vol.alpha, g)
    c_full, a_full = composite(vol.rgb, prep, cam, tau=0.0)
    for tau in (1e-2, 1e-4, 0.5e-6):
        c, a = composite(vol.rgb, prep, cam, tau=tau)
        assert np.abs(c - c_full).max() <= 255 * tau
        assert np.abs(a - a_full).max() <= tau
        cr, ar = reference_composite(vol.rgb, vol.alpha, g, cam, tau=tau)
        assert np.abs(cr - c).max() < 1e-6


def test_max_samples_bound_and_errors():
    g = Geometry((10, 20, 30), (1.0, 1.0, 2.0))
    assert max_samples_per_ray(g, 1.0) == int(np.floor(np.linalg.norm([29 * 1, 19, 9 * 2]))) + 1
    with pytest.raises(ValueError, match="step"):
        max_samples_per_ray(g, 0.0)
    with pytest.raises(ValueError, match="coincide"):
        look_at((1, 1, 1), (1, 1, 1))
    with pytest.raises(ValueError, match="parallel"):
        look_at((0, 0, 0), (0, 0, 1), up=(0, 0, 1))
    with pytest.raises(ValueError, match="width"):
        look_at((0, 0, 0), (1, 0, 0), width=0)
    with pytest.raises(ValueError, match="finite"):
        look_at((0, float("nan"), 0), (1, 0, 0))
    with pytest.raises(ValueError, match="at least 2"):
        Geometry((1, 5, 5))


def test_png_output(tmp_path):
    from PIL import Image

    vol = _random_rgba((12, 12, 12), seed=9)
    g = Geometry.of(vol)
    img = render(vol, orbit(g.shape, g.spacing, azimuth=20, width=20, height=10))
    p1 = save_png(tmp_path / "a.png", img.rgb, img.alpha)
    p2 = save_png(tmp_path / "b.png", img.rgb, img.alpha, background="white")
    a = Image.open(p1)
    b = Image.open(p2)
    assert a.mode == "RGBA" and a.size == (20, 10)
    assert b.mode == "RGB"
    arr = np.asarray(b)
    empty = img.alpha == 0
    assert (arr[empty] == 255).all()


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
@pytest.mark.parametrize("az,el", [(30, 15), (200, -30)])
def test_kernel_matches_reference_phantom(projection, az, el):
    from sharecast.classify import classify
    from sharecast.volume import shepp_logan_phantom

    vol = classify(shepp_logan_phantom(40), "colour-coded")
    g = Geometry.of(vol)
    cam = orbit(
        g.shape,
        g.spacing,
        g.origin,
        azimuth=az,
        elevation=el,
        width=40,
        height=40,
        projection=projection,
    )
    img = _compare(vol, cam, tau=0.5e-6)
    assert (img.alpha > 0).mean() > 0.1


def test_termination_on_real_data_changes_at_most_one_level_rarely():
    """At τ = 0.5·10^−6 the colour a terminated ray leaves out is below 255·τ ≈ 1.3·10^−4,
    so ⌊C⌋ can only change where C sits that close below an integer: measured on ironprot
    from four views, the images with and without termination are identical (the CT head
    shows 1 differing value in 4·128²·3 at azimuth 250). The SR-MPVR share images are
    bit-identical either way (tests/test_schemes.py)."""
    from sharecast.classify import classify
    from sharecast.volume import load_volume

    rgba = classify(load_volume(data_file("ironprot", "ironprot_68x68x68_uint8.raw")), "ct-bone")
    g = Geometry.of(rgba)
    prep = PreparedOpacity.build(rgba.alpha, g)
    for az in (0, 60, 135, 250):
        cam = orbit(g.shape, g.spacing, g.origin, azimuth=az, elevation=20, width=64, height=64)
        a = render(rgba, cam, prepared=prep)
        b = render(rgba, cam, prepared=prep, tau=0.0)
        diff = np.abs(a.rgb.astype(int) - b.rgb.astype(int))
        assert diff.max() <= 1 and (diff > 0).mean() <= 1e-4
        assert np.abs(a.alpha - b.alpha).max() <= 0.5e-6
