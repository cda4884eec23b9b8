"""Presets (3D Slicer's table, ct-skin, colour-coded) and their mapping onto non-HU data.

The expected colours/opacities are the control points of 3D Slicer's
``Modules/Loadable/VolumeRendering/Resources/presets.xml`` (repository Slicer/Slicer), typed
in here from that file, and hand interpolations between them.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_file

from sharecast.classify import TransferFunctionError, get_preset, list_presets
from sharecast.classify._mapping import HU_WINDOW, robust_range, value_mapping
from sharecast.classify._presets import LESION_OPACITY, LESION_RGB
from sharecast.volume import Volume


def test_required_presets_are_listed():
    names = list_presets()
    for n in [
        "ct-bone",
        "ct-soft-tissue",
        "ct-skin",
        "mr-default",
        "ct-muscle",
        "ct-cardiac",
        "ct-aaa",
        "colour-coded",
    ]:
        assert n in names
    assert get_preset("lesion", lesion_range=(1, 2)).name == "colour-coded"
    assert get_preset("CT-Bone") == get_preset("ct-bone") == get_preset("ct_bone")
    with pytest.raises(KeyError, match="unknown preset 'ct-brain'.*ct-bone"):
        get_preset("ct-brain")


# (preset, HU, expected opacity, expected rgb) — rows of Slicer's presets.xml
SLICER_POINTS = [
    ("ct-bone", -3024, 0.0, (0, 0, 0)),
    ("ct-bone", -16.4458, 0.0, (0.729412, 0.254902, 0.301961)),
    ("ct-bone", 641.385, 0.715686, (0.905882, 0.815686, 0.552941)),
    ("ct-bone", 3071, 0.705882, (1, 1, 1)),
    ("ct-soft-tissue", -167.01, 0.0, (0, 0, 0)),
    ("ct-soft-tissue", -160, 1.0, (0.0556356, 0.0556356, 0.0556356)),
    ("ct-soft-tissue", 240, 1.0, (1, 1, 1)),
    ("ct-muscle", 217.641, 0.676471, (0.882353, 0.603922, 0.290196)),
    ("ct-aaa", 166.222, 0.686275, (0.882353, 0.603922, 0.290196)),
    ("ct-cardiac", 260.439, 0.848214, (0.615686, 0, 0)),
    ("mr-default", 120, 0.3, (0.780392, 0.607843, 0.380392)),
    ("mr-default", 1024, 0.5, (1, 1, 1)),
]


@pytest.mark.parametrize("name, hu, a, rgb", SLICER_POINTS)
def test_slicer_control_points(name, hu, a, rgb):
    tf = get_preset(name)
    assert tf.scalar_opacity(hu) == pytest.approx(a, abs=1e-12)
    np.testing.assert_allclose(tf.rgb(hu), rgb, atol=1e-12)
    assert tf.gradient_opacity is None  # Slicer's "4 0 1 255 1" = no modulation
    assert "presets.xml" in tf.description


def test_slicer_values_between_points_are_linear():
    bone = get_preset("ct-bone")
    mid = (-16.4458 + 641.385) / 2
    assert bone.scalar_opacity(mid) == pytest.approx(0.715686 / 2)
    np.testing.assert_allclose(
        bone.rgb(mid),
        [(0.729412 + 0.905882) / 2, (0.254902 + 0.815686) / 2, (0.301961 + 0.552941) / 2],
    )
    # beyond the last point: clamped
    assert bone.scalar_opacity(5000) == pytest.approx(0.705882)
    assert bone.units == "HU" and get_preset("mr-default").units == "MR"


def test_ct_skin_is_transparent_in_air_and_opaque_in_tissue():
    skin = get_preset("ct-skin")
    assert skin.scalar_opacity(-1000) == 0.0
    assert skin.scalar_opacity(-450) == pytest.approx(0.45)  # halfway up the -600..-300 ramp
    assert skin.scalar_opacity(40) == pytest.approx(0.9)
    np.testing.assert_allclose(skin.rgb(40), [240 / 255, 184 / 255, 160 / 255])


# ---- mapping onto the data ------------------------------------------------------------


def _vol(data, **meta) -> Volume:
    return Volume(np.asarray(data), meta=meta)


def test_mapping_rules():
    hu = np.array([-1024, 0, 40, 1200], np.int16).reshape(1, 1, 4)
    assert value_mapping(_vol(hu), "HU").mode == "identity"  # signed, below -100
    assert value_mapping(_vol(hu.astype(np.float32) + 2000, units="HU"), "HU").mode == "identity"
    ct12 = np.array([0, 1024, 3272], np.uint16).reshape(1, 1, 3)
    m = value_mapping(_vol(ct12), "HU")
    assert (m.mode, m.scale, m.offset) == ("offset", 1.0, 1024.0)
    u8 = np.arange(256, dtype=np.uint8).reshape(1, 16, 16)
    m = value_mapping(_vol(u8), "HU")
    lo, hi = robust_range(u8)
    # numpy's linear percentiles of 0..255: p0.1 = 0.255, p99.9 = 254.745
    assert (lo, hi) == pytest.approx((0.255, 254.745))
    assert m.mode == "linear"
    assert m(HU_WINDOW[0]) == pytest.approx(lo) and m(HU_WINDOW[1]) == pytest.approx(hi)
    # explicit non-HU units are never taken as HU, even when signed
    assert value_mapping(_vol(hu, units="MR"), "HU").mode == "linear"
    # MR presets: relative, unless the volume says MR
    m = value_mapping(_vol(u8), "MR")
    assert m.mode == "linear" and m(0.0) == pytest.approx(lo) and m(1024.0) == pytest.approx(hi)
    assert value_mapping(_vol(u8, units="MR"), "MR").mode == "identity"
    # forced modes
    assert value_mapping(_vol(u8), "HU", "identity").scale == 1.0
    assert value_mapping(_vol(u8), "HU", "offset").offset == 1024.0
    with pytest.raises(ValueError, match="mapping mode"):
        value_mapping(_vol(u8), "HU", "log")
    assert value_mapping(_vol(u8), "data").mode == "identity"
    with pytest.raises(ValueError, match="data units"):
        value_mapping(_vol(u8), "data", "linear")


def test_robust_range_fallbacks():
    assert robust_range(np.full((2, 2, 2), 7.0)) == (7.0, 8.0)
    spike = np.zeros((10, 10, 100), np.uint8)
    spike[0, 0, 0] = 200  # 1 in 10^4 voxels: p0.1 = p99.9 = 0 → min/max
    assert robust_range(spike) == (0.0, 200.0)


def test_preset_adapts_to_uint8_data():
    u8 = np.arange(256, dtype=np.uint8).reshape(1, 16, 16)
    vol = _vol(u8)
    m = value_mapping(vol, "HU")
    hu_bone, mapped = get_preset("ct-bone"), get_preset("ct-bone", vol)
    assert mapped.units == "data" and "linear" in mapped.description
    hu = np.array([-3024.0, -500.0, -16.4458, 300.0, 641.385, 2000.0])
    np.testing.assert_allclose(mapped.scalar_opacity(m(hu)), hu_bone.scalar_opacity(hu), atol=1e-12)
    np.testing.assert_allclose(mapped.rgb(m(hu)), hu_bone.rgb(hu), atol=1e-12)
    # e.g. the bone ramp's top (641.385 HU) lands at 0.255 + 1641.385 · 254.49 / 4000
    assert m(641.385) == pytest.approx(0.255 + (641.385 + 1000) * (254.745 - 0.255) / 4000)


def test_preset_on_unsigned_12_bit_ct_uses_the_offset():
    vol = _vol(np.array([0, 1000, 1665, 3272], np.uint16).reshape(1, 2, 2))
    bone = get_preset("ct-bone", vol)
    assert bone.scalar_opacity(641.385 + 1024) == pytest.approx(0.715686)
    assert get_preset("ct-bone", vol, mapping="identity").scalar_opacity(641.385) == pytest.approx(
        0.715686
    )


# ---- colour-coded ---------------------------------------------------------------------


def test_colour_coded_paints_the_lesion_range_from_meta():
    data = np.array([-1000, 40, 30, 10, 150, 1100], np.int16).reshape(1, 2, 3)
    vol = _vol(data, units="HU", lesion_range=(140, 160))
    cc = get_preset("colour-coded", vol)
    for v in (140, 150, 160):
        assert cc.scalar_opacity(v) == pytest.approx(LESION_OPACITY)
        np.testing.assert_allclose(cc.rgb(v), LESION_RGB)
        # opaque in its homogeneous interior: no gradient modulation there
        assert cc.alpha(v, 0.0) == pytest.approx(LESION_OPACITY)
    # brain, CSF and skin interiors (no gradient) are transparent; air too
    for v in (-1000, 10, 30, 40, 100):
        assert cc.alpha(v, 0.0) == 0.0
    # the skin surface (steep gradient, HU/mm) is faint
    assert cc.alpha(40, 500.0) == pytest.approx(0.12)
    assert cc.alpha(40, 60.0) == pytest.approx(0.12 * 0.5)  # G ramps 0 at 20 → 1 at 100
    # bone: faint everywhere
    assert cc.alpha(1100, 0.0) == pytest.approx(0.08)
    # the lesion colour appears nowhere else
    other = np.array([-1000, -500, 0, 40, 100, 130, 170, 500, 1100])
    assert np.all(np.abs(cc.rgb(other) - LESION_RGB).max(axis=-1) > 0.5)
    # the same with the name alias and an explicit range
    assert get_preset("lesion", vol, lesion_range=(140, 160)) == cc


def test_colour_coded_on_non_hu_data_paints_in_data_values():
    u8 = np.arange(256, dtype=np.uint8).reshape(1, 16, 16)
    cc = get_preset("colour-coded", _vol(u8, lesion_range=(200, 210)))
    assert cc.scalar_opacity(205) == pytest.approx(LESION_OPACITY)
    assert cc.scalar_opacity(180) < 0.2


def test_colour_coded_errors():
    with pytest.raises(TransferFunctionError, match="lesion_range"):
        get_preset("colour-coded")
    with pytest.raises(TransferFunctionError, match="lesion_range"):
        get_preset("colour-coded", _vol(np.zeros((1, 1, 2), np.int16)))
    with pytest.raises(TransferFunctionError, match="two numbers"):
        get_preset("colour-coded", lesion_range=(1, 2, 3))
    with pytest.raises(TransferFunctionError, match="colour-coded"):
        get_preset("ct-bone", lesion_range=(1, 2))


def test_shepp_logan_phantom_lesion():
    from sharecast.volume import shepp_logan_phantom

    vol = shepp_logan_phantom(24)
    assert vol.meta["units"] == "HU" and value_mapping(vol, "HU").mode == "identity"
    cc = get_preset("colour-coded", vol)
    lesion = (vol.data >= 140) & (vol.data <= 160)
    assert lesion.any()
    np.testing.assert_allclose(cc.scalar_opacity(vol.data[lesion]), LESION_OPACITY)
    assert np.all(cc.scalar_opacity(vol.data[~lesion]) < 0.2)


# ---- real data (skipped when ../shared/data is absent) --------------------------------


def test_real_uint8_and_12_bit_data_choose_their_mapping():
    bucky = np.fromfile(data_file("bucky", "bucky_32x32x32_uint8.raw"), np.uint8)
    vol = Volume(bucky.reshape(32, 32, 32))
    assert value_mapping(vol, "HU").mode == "linear"
    headsq = np.fromfile(data_file("headsq", "headsq_quarter_64x64x93_int16_le.raw"), "<i2")
    vol = Volume(headsq.reshape(93, 64, 64), spacing=(3.2, 3.2, 1.5))
    assert value_mapping(vol, "HU").mode == "offset"  # int16 in 0..3926
