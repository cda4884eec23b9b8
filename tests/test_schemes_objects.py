"""The Scheme objects and their parameter classes: the contract, the registry, the rules."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from sharecast import wire
from sharecast.classify import RGBAVolume
from sharecast.render import Geometry, PreparedOpacity, orbit
from sharecast.schemes import (
    MPVRParams,
    MSSSParams,
    ParameterError,
    RSSParams,
    Scheme,
    SchemeParams,
    get_scheme,
    recover,
    render_share,
    schemes,
    share_volume,
)
from sharecast.schemes.mpvr import fixed_point_render

NAMES = {"mpvr": "SR-MPVR", "msss": "SR-MSSS", "rss": "SR-RSS"}


def _rgba(seed: int = 3) -> RGBAVolume:
    rng = np.random.default_rng(seed)
    shape = (9, 8, 10)
    rgb = rng.integers(0, 256, shape + (3,), dtype=np.uint8)
    alpha = (rng.random(shape) ** 2 * 0.5).astype(np.float32)
    alpha[rng.random(shape) > 0.5] = 0
    return RGBAVolume(rgb, alpha, spacing=(1.0, 0.9, 1.1))


def _cam(rgba: RGBAVolume):
    g = Geometry.of(rgba)
    return orbit(g.shape, g.spacing, g.origin, azimuth=20.0, elevation=25.0, width=13, height=12)


def test_registry_and_identity():
    assert [s.name for s in schemes()] == ["mpvr", "msss", "rss", "xray"]
    for s in schemes():
        assert isinstance(s, Scheme) and get_scheme(s.name) is s
        assert s.display_name == NAMES.get(s.name, "X-ray") and s.reveals
        p = s.params()
        assert isinstance(p, s.params_type) and p.scheme == s.name
        assert s.check(p) is p
        assert SchemeParams.from_dict(p.to_dict()) == p
    assert get_scheme("mpvr").corrects and not get_scheme("rss").corrects
    assert [s.wire_code for s in schemes()] == [1, 2, 3, 4]
    with pytest.raises(ParameterError, match="unknown scheme 'aes'"):
        get_scheme("aes")
    with pytest.raises(ParameterError, match="needs MSSSParams"):
        get_scheme("msss").check(MPVRParams(3, 5))
    with pytest.raises(ParameterError, match="unknown scheme parameter"):
        SchemeParams.from_dict({"scheme": "rss", "k": 4, "n": 5, "q": 7})
    legacy = {"scheme": "mpvr", "k": 3, "n": 5, "d": 4, "f": 6, "q": 2560000000013, "g": 2}
    legacy |= {"coef_min": -1, "coef_max": -1, "precision": 64}  # sharecast 0.1 manifests
    assert SchemeParams.from_dict(legacy) == MPVRParams(3, 5)
    with pytest.raises(ParameterError, match="parameters of 'rss', expected 'mpvr'"):
        MPVRParams.from_dict({"scheme": "rss", "k": 4, "n": 5})


@pytest.mark.parametrize("cls", [MPVRParams, MSSSParams, RSSParams])
def test_k_at_least_two_for_every_scheme(cls):
    with pytest.raises(ParameterError, match="k = 1 hands every datacenter the colour"):
        cls(1, 5)
    with pytest.raises(ParameterError, match="must be integers"):
        cls(2.5, 5)


def test_each_params_class_has_only_its_fields_and_validates_once():
    assert set(MPVRParams(3, 5).own_fields()) == {"d", "f", "q"}
    assert set(MSSSParams(3, 5).own_fields()) == {"coef_min", "coef_max", "precision"}
    assert set(RSSParams(4, 5).own_fields()) == {"coef_min", "coef_max", "g"}
    p = MPVRParams(3, 5)
    assert p.q == 2560000000013 and get_scheme("mpvr").params(f=7).q > p.q  # q for (d, f)
    with pytest.raises(ParameterError, match="must exceed"):
        p.with_(f=7)  # a copy keeps q, which is too small for f = 7
    assert MSSSParams(3, 5).coef_min == 257 and MSSSParams(3, 5).coef_max == 1024
    assert RSSParams(4, 5).coef_max == 26010 and RSSParams(4, 5).volume_share_max == 65535
    # other (k, n): the scheme's defaults keep shares within 16 bits
    r = get_scheme("rss").params(4, 4)
    assert r.coef_max == 65535 - 255 * (4 + 16 + 64) and r.volume_share_max == 65535
    assert RSSParams(4, 4).volume_share_max < 65535
    with pytest.raises(ParameterError, match="coefficient range"):
        MSSSParams(3, 5, coef_min=10, coef_max=5)


def test_bits_per_pixel_and_overhead_formulas():
    """3bk + 8 (SR-MPVR, SR-MSSS), 4b + 8 (SR-RSS); overhead bits/32 − 1 (paper 7.2.2)."""
    mp, ms, rs = (s.params() for s in schemes()[:3])
    xr = get_scheme("xray").params()  # k·b: one value per pixel, no opacity byte
    assert (xr.image_value_bits, xr.bits_per_pixel) == (43, 3 * 43)
    assert (mp.image_value_bits, mp.bits_per_pixel) == (42, 3 * 42 * 3 + 8)
    assert round(mp.overhead, 2) == 11.06
    assert (ms.image_value_bits, ms.bits_per_pixel) == (64, 3 * 64 * 3 + 8)
    assert MSSSParams(3, 5, precision=32).overhead == (3 * 32 * 3 + 8) / 32 - 1
    assert (rs.image_value_bits, rs.bits_per_pixel, rs.overhead) == (23, 100, 2.125)


def test_wire_layouts_come_from_the_parameters():
    mp, ms, rs = (s.params() for s in schemes()[:3])
    lay = get_scheme("mpvr").layout(wire.Kind.IMAGE, mp)
    assert (lay.channels, lay.bit_width, lay.max_value) == (3, 42, mp.q - 1)
    lay = get_scheme("msss").layout(wire.Kind.IMAGE, ms)
    assert (lay.encoding, lay.bit_width, lay.max_value) == (wire.ValueEncoding.FLOAT, 64, None)
    lay = get_scheme("msss").layout(wire.Kind.VOLUME, ms)
    assert lay.width(None) == (255 + 1024 * 30).bit_length() == 15
    lay = get_scheme("rss").layout(wire.Kind.VOLUME, rs)
    assert (lay.channels, lay.width(None), lay.max_value) == (1, 16, 65535)
    assert get_scheme("rss").wire_layout(wire.Kind.IMAGE, 4, 5, rs.to_wire()).parsed == rs
    with pytest.raises(wire.BadParameter, match="rss parameters: .*k = t \\+ 3"):
        get_scheme("rss").wire_layout(wire.Kind.IMAGE, 3, 5, {})


@pytest.mark.parametrize("name", ["mpvr", "msss", "rss"])
def test_colour_offset_is_recovered_by_every_subset(name):
    """add_colour_offset shares an exact offset: every k-subset recovers colour + δ."""
    rgba = _rgba()
    cam = _cam(rgba)
    s = get_scheme(name)
    p = s.params()
    images = [render_share(sv, cam) for sv in share_volume(rgba, p)]
    base = recover(images[: p.k], verify=False)
    a = base.opacity.astype(np.float64) / 255.0
    delta = [np.floor(dc * a + 0.5).astype(np.int64) for dc in (9, 0, 4)]
    shifted = [
        type(im)(im.params, im.x, s.add_colour_offset(im, delta), im.opacity) for im in images
    ]
    for sub in combinations(shifted, p.k):
        got = recover(list(sub), verify=False).rgb.astype(np.int64)
        want = np.clip(base.rgb.astype(np.int64) + np.stack(delta, -1), 0, 255)
        assert np.abs(got - want).max() <= (0 if name == "mpvr" else 1)
    assert recover(shifted).verified  # consistent: not detected as tampering


@pytest.mark.parametrize("name", ["mpvr", "msss", "rss"])
def test_random_values_and_preview(name):
    rgba = _rgba()
    s = get_scheme(name)
    im = render_share(share_volume(rgba, s.params())[0], _cam(rgba))
    vals = s.random_values(im, (50, 3))
    top = im.params.image_value_max
    if top is None:
        assert vals.dtype == im.values.dtype and (vals >= 0).all()
    else:
        assert ((vals >= 0) & (vals <= top)).all() and len(np.unique(vals)) > 40
    pic = s.preview(im)
    assert pic.shape == (12, 13, 3) and pic.dtype == np.uint8
    assert not pic[(im.values == 0).all(-1)].any()  # nothing composited: black


def test_fixed_point_render_is_what_any_k_shares_recover():
    rgba = _rgba(5)
    cam = _cam(rgba)
    for d, f in ((4, 6), (5, 7)):
        p = get_scheme("mpvr").params(3, 5, d=d, f=f)
        prep = PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
        rgb, op, over = fixed_point_render(rgba.rgb, prep, cam, p)
        images = [render_share(sv, cam, prepared=prep) for sv in share_volume(rgba, p)]
        for sub in ((0, 1, 2), (1, 3, 4)):
            r = recover([images[i] for i in sub], verify=False)
            assert np.array_equal(r.rgb, rgb) and np.array_equal(r.opacity, op)
        assert over == 0
