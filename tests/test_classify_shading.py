"""Phong shading and the classify() entry point.

Hand values: with base colour c (0..1), d = N·L (or |N·L|), the shaded channel is
C = 255·c·(0.3 + 0.7·d) + 51·d^16 (k_s·255 = 51), rounded half up and clamped to 0..255.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import data_file

from sharecast.classify import (
    Phong,
    RGBAVolume,
    TransferFunction,
    TransferFunctionError,
    classify,
    get_preset,
)
from sharecast.classify._presets import LESION_RGB
from sharecast.classify._shading import shade
from sharecast.volume import Volume

C = (0.4, 0.2, 1.0)


def _const_tf(rgb=C, a=0.5) -> TransferFunction:
    return TransferFunction(color=((0, *rgb),), opacity=((0, a),), name="const")


def _ramp_x(shape=(3, 4, 5), step=10.0, spacing=(1.0, 1.0, 1.0)) -> Volume:
    """f = step·i: ∇f = (step/dx, 0, 0) everywhere, so N = (−1, 0, 0)."""
    i = np.arange(shape[2], dtype=np.float32)
    return Volume(np.broadcast_to(step * i, shape).copy(), spacing=spacing, source="ramp")


def _all_voxels(rgba: RGBAVolume) -> set[tuple[int, ...]]:
    return {tuple(int(c) for c in px) for px in rgba.rgb.reshape(-1, 3)}


def test_known_normal_and_light():
    # N = (−1, 0, 0), L = (−3, 0, 4)/5 → N·L = 0.6, 0.6^16 = 0.000282:
    # R = 102·0.72 + 51·0.000282 = 73.454 → 73; G = 51·0.72 + 0.0144 = 36.734 → 37;
    # B = 255·0.72 + 0.0144 = 183.614 → 184.
    out = classify(_ramp_x(), _const_tf(), light=(-3, 0, 4))
    assert _all_voxels(out) == {(73, 37, 184)}
    # two-sided (default): the opposite light gives the same; one-sided: ambient only,
    # 255·c·0.3 = (30.6, 15.3, 76.5) → (31, 15, 77) (half rounds up)
    assert _all_voxels(classify(_ramp_x(), _const_tf(), light=(3, 0, -4))) == {(73, 37, 184)}
    one = classify(_ramp_x(), _const_tf(), light=(3, 0, -4), phong=Phong(two_sided=False))
    assert _all_voxels(one) == {(31, 15, 77)}


def test_highlight_and_clamping():
    # N·L = 1: C = 255·c + 51 = (153, 102, 306) → blue clamps to 255
    out = classify(_ramp_x(), _const_tf(), light=(-1, 0, 0))
    assert _all_voxels(out) == {(153, 102, 255)}


def test_zero_gradient_gets_ambient_plus_diffuse_and_no_highlight():
    flat = Volume(np.full((2, 3, 4), 7, np.int16))
    assert _all_voxels(classify(flat, _const_tf())) == {(102, 51, 255)}  # 255·c·(0.3 + 0.7)
    assert _all_voxels(classify(flat, _const_tf(), shading=False)) == {(102, 51, 255)}


def test_normals_use_world_units():
    # f = i + j. Spacing (1, 1, 1): ∇f = (1, 1, 0), N·(−x) = 1/√2, d^16 = 1/256:
    #   255·(0.3 + 0.7/√2) + 51/256 = 202.918 → 203.
    # Spacing (1, 2, 1): ∇f = (1, 0.5, 0), N·(−x) = 1/√1.25 = 0.894427, d^16 = 0.8^8:
    #   255·(0.3 + 0.7·0.894427) + 51·0.16777216 = 244.712 → 245.
    k, j, i = np.meshgrid(np.arange(3), np.arange(4), np.arange(5), indexing="ij")
    data = (i + j).astype(np.int16)
    white = _const_tf((1.0, 1.0, 1.0))
    iso = classify(Volume(data), white, light=(-1, 0, 0))
    aniso = classify(Volume(data, spacing=(1, 2, 1)), white, light=(-1, 0, 0))
    assert _all_voxels(iso) == {(203, 203, 203)}
    assert _all_voxels(aniso) == {(245, 245, 245)}


def test_no_shading_rounds_the_base_colour():
    tf = TransferFunction(color=((0, 0.0, 0.0, 0.0), (10, 1.0, 0.5, 0.1)), opacity=((0, 1.0),))
    vol = Volume(np.arange(11, dtype=np.uint8).reshape(1, 1, 11))
    out = classify(vol, tf, shading=False)
    # 255·v/10 · (1, 0.5, 0.1), rounded half up
    expected = [[math.floor(255 * v / 10 * s + 0.5) for s in (1.0, 0.5, 0.1)] for v in range(11)]
    assert out.rgb[0, 0].tolist() == expected


def _slow_reference(vol: Volume, tf: TransferFunction, light, ka=0.3, kd=0.7, ks=0.2, n=16):
    """Per-voxel float64 Python: numpy.gradient, N = −∇f/|∇f|, two-sided Phong, H = L."""
    gz, gy, gx = np.gradient(vol.data.astype(np.float64), *vol.spacing[::-1], edge_order=1)
    L = np.asarray(light, float) / np.linalg.norm(light)
    rgb = np.zeros(vol.shape + (3,), np.int64)
    alpha = np.zeros(vol.shape)
    for idx in np.ndindex(vol.shape):
        g = np.array([gx[idx], gy[idx], gz[idx]])
        mag = math.sqrt(float(g @ g))
        v = float(vol.data[idx])
        alpha[idx] = float(tf.alpha(v, mag)) if tf.gradient_opacity else float(tf.alpha(v))
        c = tf.rgb(v)
        if mag > 0:
            d = min(1.0, abs(float(-g @ L) / mag))
            col = 255 * c * (ka + kd * d) + 255 * ks * d**n
        else:
            col = 255 * c * (ka + kd)
        rgb[idx] = np.clip(np.floor(col + 0.5), 0, 255)
    return rgb, alpha


def test_against_slow_reference_on_a_random_volume():
    rng = np.random.default_rng(3)
    data = rng.integers(-1000, 1400, size=(4, 5, 6)).astype(np.int16)
    data[1:3, 1:4, 1:4] = 150  # a homogeneous "lesion" block
    vol = Volume(data, spacing=(0.8, 1.1, 2.5), meta={"units": "HU", "lesion_range": (140, 160)})
    tf = get_preset("colour-coded", vol)
    out = classify(vol, tf, light=(0.3, -1.0, 0.5))
    ref_rgb, ref_alpha = _slow_reference(vol, tf, (0.3, -1.0, 0.5))
    np.testing.assert_allclose(out.alpha, ref_alpha, rtol=1e-5, atol=1e-6)
    diff = np.abs(out.rgb.astype(np.int64) - ref_rgb)
    assert diff.max() <= 1  # float32 vs float64 at a .5 boundary at worst
    assert (diff == 0).mean() > 0.98


def test_output_types_geometry_and_source():
    vol = Volume(
        np.arange(60, dtype=np.uint8).reshape(3, 4, 5),
        spacing=(0.5, 0.7, 2.0),
        origin=(1.0, -2.0, 3.0),
        source="tiny",
        meta={"patient": "secret"},
    )
    out = classify(vol, "ct-bone")
    assert isinstance(out, RGBAVolume)
    assert out.rgb.dtype == np.uint8 and out.rgb.shape == (3, 4, 5, 3)
    assert out.alpha.dtype == np.float32 and out.alpha.shape == (3, 4, 5)
    assert 0.0 <= out.alpha.min() and out.alpha.max() <= 1.0
    assert out.spacing == vol.spacing and out.origin == vol.origin
    assert "tiny" in out.source and "ct-bone" in out.source and "phong" in out.source
    assert "patient" not in out.meta and "secret" not in out.source
    assert "none" in classify(vol, "ct-bone", shading=False).source


def test_integer_lookup_tables_equal_the_float_path_and_slabs_do_not_matter():
    rng = np.random.default_rng(4)
    data = rng.integers(-1000, 1500, size=(9, 7, 8)).astype(np.int16)
    meta = {"units": "HU", "lesion_range": (140, 160)}
    ints = classify(Volume(data, spacing=(1, 2, 0.5), meta=meta), "colour-coded")
    flts = classify(Volume(data.astype(np.float64), spacing=(1, 2, 0.5), meta=meta), "colour-coded")
    np.testing.assert_array_equal(ints.rgb, flts.rgb)
    np.testing.assert_array_equal(ints.alpha, flts.alpha)
    seen: list[float] = []
    slabs = classify(
        Volume(data, spacing=(1, 2, 0.5), meta=meta),
        "colour-coded",
        slab_voxels=1,
        progress=seen.append,
    )
    np.testing.assert_array_equal(slabs.rgb, ints.rgb)
    np.testing.assert_array_equal(slabs.alpha, ints.alpha)
    assert seen == [(k + 1) / 9 for k in range(9)]


def test_lesion_is_painted_on_the_phantom():
    from sharecast.volume import shepp_logan_phantom

    vol = shepp_logan_phantom(32)
    out = classify(vol, "lesion")
    lesion = (vol.data >= 140) & (vol.data <= 160)
    r, g, b = (out.rgb[..., c].astype(int) for c in range(3))
    assert np.all(out.alpha[lesion] == pytest.approx(0.85))
    assert np.all((g[lesion] < r[lesion] // 2) & (g[lesion] < b[lesion] // 2))
    assert tuple(int(c * 255) for c in LESION_RGB) in _all_voxels(out)  # flat interior
    visible = (out.alpha > 0) & ~lesion
    assert visible.any() and np.all(g[visible] >= r[visible] // 2)  # nowhere else magenta


def test_classify_on_real_uint8_data():
    raw = np.fromfile(data_file("bucky", "bucky_32x32x32_uint8.raw"), np.uint8)
    vol = Volume(raw.reshape(32, 32, 32))
    out = classify(vol, "ct-bone")
    assert out.rgb.shape == (32, 32, 32, 3)
    assert 0 < (out.alpha > 0).mean() < 1


def test_shade_function_directly():
    base = np.full((1, 3), 255.0, np.float32)
    g = np.array([[0.0, 0.0, -2.0]], np.float32)  # N = (0, 0, 1)
    mag = np.array([2.0], np.float32)
    # N·L = 1 → 255 + 51 → 255; with k_s = 0: 255·(0.3 + 0.7) = 255
    assert shade(base, g, mag, (0, 0, 1)).tolist() == [[255, 255, 255]]
    half = shade(base * 0.5, g, mag, (0, 0, 1), Phong(specular=0.0))
    assert half.tolist() == [[128, 128, 128]]  # 127.5 rounds half up


def test_errors():
    vol = _ramp_x()
    with pytest.raises(ValueError, match="light"):
        classify(vol, _const_tf(), light=(0, 0, 0))
    with pytest.raises(ValueError, match="light"):
        classify(vol, _const_tf(), light=(1, 2))
    with pytest.raises(TypeError, match="TransferFunction"):
        classify(vol, 3)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="Volume"):
        classify(vol.data, _const_tf())  # type: ignore[arg-type]
    with pytest.raises(TransferFunctionError, match="lesion_range"):
        classify(vol, _const_tf(), lesion_range=(1, 2))
    with pytest.raises(KeyError, match="unknown preset"):
        classify(vol, "no-such-preset")
    with pytest.raises(ValueError, match="slab_voxels"):
        classify(vol, _const_tf(), slab_voxels=0)
    with pytest.raises(ValueError, match="Phong diffuse"):
        Phong(diffuse=-0.1)
    bad = vol.data.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        classify(Volume(bad), _const_tf())


def test_a_hu_transfer_function_object_is_mapped_like_its_preset_name():
    u8 = Volume(np.arange(240, dtype=np.uint8).reshape(4, 6, 10))
    by_name = classify(u8, "ct-muscle")
    by_object = classify(u8, get_preset("ct-muscle"))  # units HU, mapped in classify
    np.testing.assert_array_equal(by_name.rgb, by_object.rgb)
    np.testing.assert_array_equal(by_name.alpha, by_object.alpha)
    forced = classify(u8, "ct-muscle", mapping="identity")  # uint8 as HU: all soft tissue
    assert not np.array_equal(forced.alpha, by_name.alpha)


def test_bool_and_big_endian_data():
    mask = np.zeros((4, 4, 4), bool)
    mask[1:3, 1:3, 1:3] = True
    out = classify(Volume(mask), "ct-bone")  # True → top of the HU window (3000 HU)
    assert out.alpha[2, 2, 2] == pytest.approx(get_preset("ct-bone").scalar_opacity(3000))
    big = (np.arange(64, dtype=">u2") * 50).reshape(4, 4, 4)
    a = classify(Volume(big), "ct-bone")
    b = classify(Volume(big.astype("<u2")), "ct-bone")
    np.testing.assert_array_equal(a.rgb, b.rgb)
    np.testing.assert_array_equal(a.alpha, b.alpha)
    with pytest.raises(TypeError, match="numeric"):
        classify(Volume(np.zeros((2, 2, 2), complex)), "ct-bone")
