"""The three schemes end to end in one process: R(V) ≈ H⁻¹(R(H(V)))."""

from __future__ import annotations

import dataclasses
from itertools import combinations

import numpy as np
import pytest
from conftest import data_file
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sharecast.classify import RGBAVolume, classify
from sharecast.render import Geometry, PreparedOpacity, orbit, render
from sharecast.render.reference import reference_mod_q
from sharecast.render.shares import render_mod_q
from sharecast.schemes import (
    InsufficientShares,
    ParameterError,
    ShareImage,
    default_params,
    recover,
    render_share,
    share_volume,
)
from sharecast.schemes import files as share_files
from sharecast.sharing import lagrange_coefficients_at_zero
from sharecast.volume import load_volume, shepp_logan_phantom


def _random_rgba(shape, seed, density=0.5):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, shape + (3,), dtype=np.uint8)
    alpha = (rng.random(shape) ** 2 * 0.5).astype(np.float32)
    alpha[rng.random(shape) > density] = 0
    return RGBAVolume(rgb, alpha, spacing=(1.0, 1.1, 0.9))


def _cam(rgba, az=30.0, el=20.0, size=(24, 20), projection="perspective"):
    g = Geometry.of(rgba)
    return orbit(
        g.shape,
        g.spacing,
        g.origin,
        azimuth=az,
        elevation=el,
        width=size[0],
        height=size[1],
        projection=projection,
    )


def _plain(rgba, cam, params):
    return render(rgba, cam, tau=params.tau)


# -- the fast SR-MPVR kernel against the Python-integer reference -----------------------


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
def test_mod_q_kernel_matches_python_int_reference(projection):
    rgba = _random_rgba((9, 10, 11), seed=2)
    p = default_params("mpvr")
    sv = share_volume(rgba, p)[1]
    g = Geometry.of(rgba)
    cam = _cam(rgba, size=(10, 8), projection=projection)
    prep = PreparedOpacity.build(rgba.alpha, g)
    c, a = render_mod_q(sv.values, prep, cam, q=p.q, d=p.d, f=p.f)
    cr, ar = reference_mod_q(sv.values, rgba.alpha, g, cam, q=p.q, d=p.d, f=p.f, tau=p.tau)
    assert np.array_equal(c, cr)
    assert np.abs(a - ar).max() < 1e-12


def test_mod_q_wide_path_matches_reference():
    """d = 6, f = 9 needs q ≈ 2.56·10^17: the int64 fast path is unsafe, the checked
    mulmod path must give exactly the Python-integer result."""
    rgba = _random_rgba((8, 8, 8), seed=4)
    p = default_params("mpvr", d=6, f=9)
    assert p.q > 2**57
    sv = share_volume(rgba, p)[0]
    g = Geometry.of(rgba)
    cam = _cam(rgba, size=(8, 8))
    c, _ = render_mod_q(sv.values, PreparedOpacity.build(rgba.alpha, g), cam, q=p.q, d=p.d, f=p.f)
    cr, _ = reference_mod_q(sv.values, rgba.alpha, g, cam, q=p.q, d=p.d, f=p.f, tau=p.tau)
    assert np.array_equal(c, cr)


def test_mpvr_termination_is_exact():
    """τ = 0.5·10^−f: every O_i^(f) after termination rounds to 0, so the share image is
    identical to rendering without termination."""
    rgba = _random_rgba((12, 12, 12), seed=6, density=1.0)
    rgba = RGBAVolume(rgba.rgb, np.clip(rgba.alpha * 3, 0, 1).astype(np.float32))
    p = default_params("mpvr")
    sv = share_volume(rgba, p)[0]
    prep = PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
    cam = _cam(rgba)
    c1, _ = render_mod_q(sv.values, prep, cam, q=p.q, d=p.d, f=p.f)
    c0, _ = render_mod_q(sv.values, prep, cam, q=p.q, d=p.d, f=p.f, tau=0.0)
    assert np.array_equal(c1, c0)


# -- properties over random volumes and cameras ------------------------------------------

_volumes = st.builds(
    lambda shape, seed, density: _random_rgba(shape, seed, density),
    st.tuples(st.integers(3, 10), st.integers(3, 10), st.integers(3, 10)),
    st.integers(0, 10_000),
    st.floats(0.1, 1.0),
)
_views = st.tuples(
    st.floats(0, 360), st.floats(-80, 80), st.sampled_from(["perspective", "parallel"])
)
_SETTINGS = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_SETTINGS
@given(_volumes, _views)
def test_mpvr_within_one_of_plain(rgba, view):
    p = default_params("mpvr")
    cam = _cam(rgba, view[0], view[1], projection=view[2])
    plain = _plain(rgba, cam, p)
    imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
    ref = None
    for sub in combinations(imgs, p.k):
        r = recover(list(sub))
        assert np.abs(r.rgb.astype(int) - plain.rgb).max() <= 1  # Theorem 1
        assert np.array_equal(r.alpha, np.floor(plain.alpha * 255 + 0.5) / 255)
        if ref is None:
            ref = r.rgb
        assert np.array_equal(r.rgb, ref)  # every k-subset gives the same image
    full = recover(imgs)
    assert full.verified and not full.tampered and np.array_equal(full.rgb, ref)


@_SETTINGS
@given(_volumes, _views)
def test_msss_lossless(rgba, view):
    p = default_params("msss")
    cam = _cam(rgba, view[0], view[1], projection=view[2])
    plain = _plain(rgba, cam, p)
    imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
    for sub in combinations(imgs, p.k):
        diff = np.abs(recover(list(sub)).rgb.astype(int) - plain.rgb)
        assert diff.max() <= 1
        assert (diff == 0).mean() >= 0.999
    assert recover(imgs).verified


@_SETTINGS
@given(_volumes, _views)
def test_rss_within_one_from_every_4_subset(rgba, view):
    p = default_params("rss")
    cam = _cam(rgba, view[0], view[1], projection=view[2])
    plain = _plain(rgba, cam, p)
    imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
    for sub in combinations(imgs, 4):
        assert np.abs(recover(list(sub)).rgb.astype(int) - plain.rgb).max() <= 1
    assert recover(imgs).verified


def test_rss_g1_error_measured():
    """Errata: rounding shares to g = 1 decimal can exceed an error of 1 after the
    Vandermonde solve; g = 2 keeps it below. Measured on a real-ish volume."""
    rgba = classify(shepp_logan_phantom(48), "colour-coded")
    cam = _cam(rgba, size=(64, 64))
    errs = {}
    for g in (1, 2):
        p = default_params("rss", g=g)
        plain = _plain(rgba, cam, p)
        imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
        errs[g] = max(
            np.abs(recover(list(sub)).rgb.astype(int) - plain.rgb).max()
            for sub in combinations(imgs, 4)
        )
    assert errs[2] <= 1
    assert errs[1] >= errs[2]


def test_missing_shares_still_recover_and_too_few_fail():
    rgba = _random_rgba((8, 9, 10), seed=11)
    cam = _cam(rgba)
    for scheme in ("mpvr", "msss", "rss"):
        p = default_params(scheme)
        imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
        r = recover(imgs[p.n - p.k :])  # n − k datacenters down
        assert not r.verified and r.used == tuple(range(p.n - p.k + 1, p.n + 1))
        assert "nothing could be checked" in r.message
        with pytest.raises(InsufficientShares, match="are needed"):
            recover(imgs[: p.k - 1])


# -- integrity ---------------------------------------------------------------------------


def _tamper(im: ShareImage, mode: str, rng) -> ShareImage:
    v = im.values.copy()
    mask = rng.random(v.shape[:2]) < 0.1 if mode == "pixels" else np.ones(v.shape[:2], bool)
    if im.params.scheme == "mpvr":
        v[mask] = rng.integers(0, im.params.q, size=v[mask].shape)
    elif im.params.scheme == "rss":
        v[mask] += 1000
    else:
        v[mask] += 50.0
    return dataclasses.replace(im, values=v)


@pytest.mark.parametrize("mode", ["pixels", "whole"])
def test_mpvr_corrects_and_names_one_cheater(mode):
    """(3, 5): the coalition-safe default only detects (t = max(0, 5 − 6 + 1) = 0); with
    the explicit assumption correct=1 the cheater is corrected and named, never verified."""
    rgba = classify(shepp_logan_phantom(40), "colour-coded")
    cam = _cam(rgba, size=(48, 48))
    p = default_params("mpvr")
    imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
    honest = recover(imgs)
    imgs[3] = _tamper(imgs[3], mode, np.random.default_rng(1))
    d = recover(imgs)
    assert d.tampered and not d.corrected and not d.verified and d.named == ()
    assert d.guarantee.level == "detected" and d.guarantee.t == 0
    r = recover(imgs, correct=1)
    assert r.tampered and r.corrected and not r.verified
    assert r.named == (4,) and r.guarantee.assumed and r.guarantee.t == 1
    assert "under the assumption that at most 1 datacenter is faulty" in r.summary()
    assert np.array_equal(r.rgb, honest.rgb)


@pytest.mark.parametrize("scheme", ["rss", "msss"])
@pytest.mark.parametrize("mode", ["pixels", "whole"])
def test_real_valued_schemes_report_tampering(scheme, mode):
    rgba = classify(shepp_logan_phantom(40), "colour-coded")
    cam = _cam(rgba, size=(48, 48))
    p = default_params(scheme)
    imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
    imgs[1] = _tamper(imgs[1], mode, np.random.default_rng(2))
    r = recover(imgs)
    assert r.tampered and r.guarantee.level == "detected" and not r.named
    if scheme == "msss":  # (3, 5): two extra shares name the single wrong one (if asked)
        r = recover(imgs, correct=1)
        assert r.named == (2,) and r.corrected and not r.verified
    else:  # (3, 4, 5): one extra share detects but cannot attribute
        r = recover(imgs, correct=1)  # nothing to correct with: capped at ⌊(5 − 4)/2⌋ = 0
        assert not r.verified and r.unresolved > 0 and "TAMPERING DETECTED" in r.summary()


def test_tampered_opacity_is_reported():
    rgba = classify(shepp_logan_phantom(32), "colour-coded")
    cam = _cam(rgba, size=(32, 32))
    for scheme in ("mpvr", "msss", "rss"):
        p = default_params(scheme)
        imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
        op = imgs[2].opacity.copy()
        op[5:10, 5:10] = 255 - op[5:10, 5:10]
        imgs[2] = dataclasses.replace(imgs[2], opacity=op)
        r = recover(imgs)
        assert r.tampered and r.guarantee.level == "detected" and not r.named, scheme
        if scheme != "rss":  # a majority of 4 against 1, with the assumption t = 1
            r = recover(imgs, correct=1)
            assert r.tampered and 3 in r.named and r.corrected, scheme


def test_mpvr_out_of_range_value_is_tampering_not_clamped():
    rgba = _random_rgba((8, 8, 8), seed=3)
    cam = _cam(rgba)
    p = default_params("mpvr")
    imgs = [render_share(s, cam) for s in share_volume(rgba, p)][:3]
    # move pixel (0, 0) red to C' = q − 1 > (255 + 1)·10^10: C' = Σ λ_p C'_p, so shift
    # share 1 by δ = (q − 1 − C')·λ_1⁻¹ mod q (q is barely above the bound: only the 13
    # values in ((255 + 1)·10^10, q) are detectable this way)
    lam = lagrange_coefficients_at_zero((1, 2, 3), p.q)
    c_prime = sum(int(lam[j]) * int(imgs[j].values[0, 0, 0]) for j in range(3)) % p.q
    delta = (p.q - 1 - c_prime) * pow(int(lam[0]), -1, p.q) % p.q
    v = imgs[0].values.copy()
    v[0, 0, 0] = (int(v[0, 0, 0]) + delta) % p.q  # only k shares: cannot be corrected
    imgs[0] = dataclasses.replace(imgs[0], values=v)
    r = recover(imgs)
    assert r.tampered and r.unresolved >= 1 and "not a real colour" in r.message


# -- parameters --------------------------------------------------------------------------


def test_parameter_validation_messages():
    with pytest.raises(ParameterError, match="k <= n"):
        default_params("mpvr", k=4, n=3)
    with pytest.raises(ParameterError, match="must exceed"):
        default_params("mpvr", q=1000003)
    with pytest.raises(ParameterError, match="prime"):
        default_params("mpvr", q=2560000000015)
    with pytest.raises(ParameterError, match="k = t \\+ 3"):
        default_params("rss", k=3)
    with pytest.raises(ParameterError, match="precision"):
        default_params("msss", precision=16)
    with pytest.raises(ParameterError, match="unknown scheme"):
        default_params("aes")


def test_theorem_1_sample_limit_refused_with_numbers():
    rgba = _random_rgba((16, 16, 16), seed=1)
    p = default_params("mpvr", d=4, f=3)  # eq. 15 admits only a few samples per ray
    sv = share_volume(rgba, p)[0]
    with pytest.raises(ParameterError, match=r"up to \d+ samples.*c <= \d+"):
        render_share(sv, _cam(rgba), step=0.1)


# -- share files ---------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
def test_share_files_round_trip(scheme, tmp_path):
    rgba = _random_rgba((6, 7, 8), seed=5)
    p = default_params(scheme)
    sv = share_volume(rgba, p, volume_id="vol-1")[2]
    path = share_files.write_volume(tmp_path / "v.bin", sv)
    back = share_files.read_volume(path)
    assert back.params == p and back.x == 3 and back.volume_id == "vol-1"
    assert np.array_equal(back.values, sv.values) and np.array_equal(back.alpha, sv.alpha)
    im = render_share(sv, _cam(rgba))
    im2 = share_files.read_image(share_files.write_image(tmp_path / "i.bin", im))
    assert np.array_equal(im2.values, im.values) and np.array_equal(im2.opacity, im.opacity)


# -- real data -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name,path,preset",
    [
        ("ironprot", ("ironprot", "ironprot_68x68x68_uint8.raw"), "ct-bone"),
        ("bucky", ("bucky", "bucky_32x32x32_uint8.raw"), "ct-bone"),
        ("cthead", ("cthead", "cthead_256x256x113_uint16_be.raw.gz"), "ct-bone"),
    ],
)
def test_real_data_all_schemes(name, path, preset):
    vol = load_volume(data_file(*path))
    if name == "cthead":  # keep the test small: every other voxel
        from sharecast.volume import Volume

        vol = Volume(
            np.ascontiguousarray(vol.data[::2, ::2, ::2]),
            tuple(s * 2 for s in vol.spacing),
            vol.origin,
            vol.source,
            dict(vol.meta),
        )
    rgba = classify(vol, preset)
    cam = _cam(rgba, size=(64, 64))
    for scheme in ("mpvr", "msss", "rss"):
        p = default_params(scheme)
        plain = _plain(rgba, cam, p)
        r = recover([render_share(s, cam) for s in share_volume(rgba, p)])
        diff = np.abs(r.rgb.astype(int) - plain.rgb)
        assert r.verified and diff.max() <= 1, (name, scheme)
        assert (diff == 0).mean() > (0.999 if scheme == "msss" else 0.95), (name, scheme)


def test_mpvr_recovery_with_a_large_modulus():
    """q ≈ 2.56·10^17 > 2^50: the client's recovery takes the Shoup path, the renderer the
    checked mulmod path; both agree with the plain image within 1 and with each other."""
    rgba = _random_rgba((8, 8, 8), seed=8)
    p = default_params("mpvr", d=6, f=9)
    cam = _cam(rgba)
    imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
    plain = _plain(rgba, cam, p)
    fast = recover(imgs[:3])
    full = recover(imgs)
    assert np.abs(fast.rgb.astype(int) - plain.rgb).max() <= 1
    assert np.array_equal(fast.rgb, full.rgb) and full.verified


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
def test_recovery_with_more_than_five_needed_shares(scheme):
    """k = 6: the client's kernels take their general (unfused) path."""
    rgba = _random_rgba((7, 8, 9), seed=12)
    p = default_params(
        scheme, k=6, n=7, **({"coef_min": 0, "coef_max": 40} if scheme == "rss" else {})
    )
    cam = _cam(rgba)
    imgs = [render_share(s, cam) for s in share_volume(rgba, p)]
    plain = _plain(rgba, cam, p)
    fast = recover(imgs[1:7])
    assert fast.used == (2, 3, 4, 5, 6, 7)
    assert np.abs(fast.rgb.astype(int) - plain.rgb).max() <= (0 if scheme == "msss" else 1)
    assert recover(imgs).verified
