"""Issue 22, finding 1: one datacenter forged a "verified" SR-MSSS image with finite float64
values near 1.7·10³⁰⁸ — the residual prediction overflowed to inf, inf/inf gave NaN, and
every ``NaN > tolerance`` was False, so every pixel "agreed".

The class is closed in two places, for every scheme: a share image value outside the
range its scheme and parameters allow is wrong wherever it appears (``outside_range``:
[0, q) for SR-MPVR and X-ray, [0, S_x] for SR-MSSS and SR-RSS), and every check reads
NaN or ±inf as "disagree".  These are the named regression tests; the property test over
schemes × (k, n) × coalitions × strategies is ``test_forgery_property.py``.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from sharecast.classify import RGBAVolume
from sharecast.cli import main
from sharecast.net import wireio
from sharecast.render import orbit
from sharecast.schemes import (
    Level,
    MuVolume,
    default_params,
    files,
    recover,
    render_share,
    share_volume,
)
from sharecast.schemes.msss import share_precision
from sharecast.sharing import integer_split, real_consistency_check

HUGE = 1.7e308  # finite float64: the wire admits it (issue 22)


def _rgba(shape=(10, 11, 12), seed=5) -> RGBAVolume:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 190, shape + (3,), dtype=np.uint8)
    alpha = (rng.random(shape) * 0.3).astype(np.float32)
    return RGBAVolume(rgb, alpha)


@pytest.fixture(scope="module")
def rgba():
    return _rgba()


def _cam(shape, size=18):
    return orbit(
        shape, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), azimuth=30, elevation=10, width=size, height=size
    )


def _images(rgba, scheme, k, n):
    p = default_params(scheme, k, n)
    cam = _cam(rgba.alpha.shape)
    return [render_share(sv, cam) for sv in share_volume(rgba, p)]


def _over_the_wire(im):
    """What the client decodes from a datacenter's answer (the bytes a datacenter sends,
    :mod:`sharecast.net.wireio`; the wire admits finite floats)."""
    return wireio.decode_image(wireio.encode_image(im, nonce=b"\x01" * 16))[0]


def _huge(im):
    return dataclasses.replace(im, values=np.full_like(im.values, HUGE))


@pytest.fixture(scope="module")
def msss35(rgba):
    ims = _images(rgba, "msss", 3, 5)
    return ims, recover(ims)


@pytest.fixture(scope="module")
def msss36(rgba):
    ims = _images(rgba, "msss", 3, 6)
    return ims, recover(ims)


# -- finding 1 itself -----------------------------------------------------------------


@pytest.mark.parametrize("x", [1, 3, 5])
def test_finding1_huge_finite_values_at_3_5_are_not_verified(msss35, x):
    """At (3, 5) the forged image read "verified: all 5 share images agree" with 1024 of
    1024 pixels wrong.  Now: detected, the forging datacenter named, no crash."""
    ims, honest = msss35
    assert honest.guarantee.level is Level.VERIFIED
    forged = list(ims)
    forged[x - 1] = _over_the_wire(_huge(ims[x - 1]))
    assert forged[x - 1].values.max() == HUGE  # the wire let it through
    r = recover(forged)
    assert r.guarantee.level is Level.DETECTED and not r.verified and not r.corrected
    assert r.named == (x,)
    assert f"share(s) [{x}] sent" in r.guarantee.text and "must not be trusted" in r.guarantee.text


@pytest.mark.parametrize("x", [1, 2, 3, 4, 5, 6])
def test_finding1_huge_finite_values_at_3_6_never_blame_an_honest_share(msss36, x):
    """At (3, 6) the forgery was "corrected" with an honest datacenter named.  Now the
    forging share is the one corrected around, and the image is the honest one."""
    ims, honest = msss36
    forged = list(ims)
    forged[x - 1] = _huge(ims[x - 1])
    r = recover(forged)
    assert r.guarantee.level is Level.CORRECTED and r.named == (x,)
    np.testing.assert_array_equal(r.rgb, honest.rgb)


def test_finding1_two_colluders_with_huge_values_are_detected(msss35, msss36):
    for ims, _ in (msss35, msss36):
        forged = list(ims)
        forged[0], forged[3] = _huge(ims[0]), _huge(ims[3])
        r = recover(forged)
        assert r.guarantee.level is Level.DETECTED and set(r.named) <= {1, 4}


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, -HUGE, -1e-3])
def test_values_the_wire_refuses_are_wrong_in_process_too(msss35, value):
    """NaN, ±inf (the wire refuses them) and negative values are wrong shares in recovery,
    not a crash: a plug-in transport or a file reader must not open the door again."""
    ims, _ = msss35
    forged = list(ims)
    forged[1] = dataclasses.replace(ims[1], values=np.full_like(ims[1].values, value))
    r = recover(forged)
    assert r.guarantee.level is Level.DETECTED and r.named == (2,)


def test_fast_mode_refuses_impossible_values_without_crashing(msss35):
    """With only k share images nothing is cross-checked, but a value outside the range
    is still impossible for an honest share: detected, named, not verified."""
    ims, _ = msss35
    for bad in (HUGE, np.nan):
        use = [ims[0], dataclasses.replace(ims[1], values=np.full_like(ims[1].values, bad)), ims[2]]
        r = recover(use)
        assert r.guarantee.level is Level.DETECTED and r.named == (2,)
        r = recover(use, verify=False)
        assert r.guarantee.level is Level.DETECTED


def test_one_value_just_above_the_honest_bound_is_wrong(msss35):
    """The bound is S_x + δ(S_x), S_x = 255 + a_max·Σ_{i<k} x^i: the largest honest value
    passes, the next representable one above the bound does not."""
    from sharecast.schemes.msss import share_image_bound as msss_bound

    ims, _ = msss35
    p = ims[0].params
    assert msss_bound(p, 5) == pytest.approx((255 + 1024 * (5 + 25)) * (1 + 1e-9) + 1e-9)
    forged = list(ims)
    v = ims[4].values.copy()
    v[3, 4, 1] = np.nextafter(msss_bound(p, 5), np.inf)
    forged[4] = dataclasses.replace(ims[4], values=v)
    r = recover(forged)
    assert r.guarantee.level is Level.DETECTED and r.unresolved == 1 and r.named == (5,)


def test_cli_recover_refuses_the_forged_image(tmp_path, capsys):
    """End to end through the files the CLI reads: ``sharecast recover`` exits 3 (detected)
    and writes no PNG, where 7015050 exited 0 with the forged image "verified"."""
    d = tmp_path / "s"
    assert main(["share", "--scheme", "msss", "--phantom-size", "16", "-o", str(d)]) == 0
    imgs = []
    for p in range(1, 6):
        out = tmp_path / f"img_{p}.bin"
        assert main(["render-share", str(d / f"share_{p}"), "--size", "12", "-o", str(out)]) == 0
        imgs.append(str(out))
    im = files.read_image(imgs[2])
    files.write_image(imgs[2], _huge(im))
    png = tmp_path / "rec.png"
    capsys.readouterr()
    assert main(["recover", *imgs, "-o", str(png)]) == 3
    out = capsys.readouterr().out
    assert "TAMPERING DETECTED" in out and "share(s) [3] sent" in out and not png.exists()


# -- every scheme: out-of-range values are wrong shares, never a crash ----------------


def test_mpvr_values_outside_the_field_are_wrong_shares(rgba):
    ims = _images(rgba, "mpvr", 3, 6)
    honest = recover(ims)
    q = ims[0].params.q
    for bad in (q, 2**62, -1):
        forged = list(ims)
        forged[1] = dataclasses.replace(ims[1], values=np.full_like(ims[1].values, bad))
        r = recover(forged)
        assert r.guarantee.level is Level.CORRECTED and r.named == (2,)
        np.testing.assert_array_equal(r.rgb, honest.rgb)
        r = recover(forged[:5])  # (3, 5) with the out-of-field share: detected
        assert r.guarantee.level is Level.DETECTED and r.named == (2,)
        r = recover(forged[:3])  # fast mode: impossible values still detected
        assert r.guarantee.level is Level.DETECTED and r.named == (2,)


def test_xray_values_outside_the_field_are_wrong_shares():
    rng = np.random.default_rng(2)
    mu = MuVolume(rng.integers(0, 10_000, (6, 7, 8)).astype(np.int64), 5)
    p = default_params("xray", 3, 6)
    cam = _cam(mu.mu_fixed.shape, size=8)
    ims = [render_share(sv, cam) for sv in share_volume(mu, p)]
    honest = recover(ims)
    forged = list(ims)
    forged[4] = dataclasses.replace(ims[4], values=np.full_like(ims[4].values, p.q + 5))
    r = recover(forged)
    assert r.guarantee.level is Level.CORRECTED and r.named == (5,)
    np.testing.assert_array_equal(r.ray_sum_fixed, honest.ray_sum_fixed)
    for use in (forged[2:5], forged[:5]):
        r = recover(use)
        assert r.guarantee.level is Level.DETECTED and r.named == (5,)


def test_rss_per_share_bound_is_tighter_than_the_wire_bound(rgba):
    """The wire bounds every SR-RSS image by share_max·10^g of x = n; share x < n cannot
    reach it.  A value above round(F_x·10^g) at x = 1 is wrong there."""
    from sharecast.schemes.rss import share_image_bound as rss_bound

    ims = _images(rgba, "rss", 4, 5)
    p = ims[0].params
    assert rss_bound(p, 1) < rss_bound(p, 5) <= p.image_value_max + 1
    forged = list(ims)
    v = ims[0].values.copy()
    v[2, 2, 0] = rss_bound(p, 1) + 1  # encodable: below the wire's bound
    forged[0] = _over_the_wire(dataclasses.replace(ims[0], values=v))
    r = recover(forged)
    assert r.guarantee.level is Level.DETECTED and r.named == (1,) and r.unresolved == 1
    r = recover(forged[:4])
    assert r.guarantee.level is Level.DETECTED and r.named == (1,)


# -- the residual check fails closed ----------------------------------------------------


def test_residual_check_reads_overflow_as_disagreement():
    """The mechanism of finding 1 at the level of the check: shares whose prediction
    overflows are inconsistent, never agreeing (the old ``ratio > 1`` was False on NaN)."""
    sh = integer_split(np.full((4, 4), 77), 3, 5).astype(np.float64)
    sh[0] = HUGE
    with np.errstate(all="ignore"):
        res = real_consistency_check(sh, (1, 2, 3, 4, 5), 3, precision=1e-6)
    assert res.inconsistent.all() and not res.clean
    assert (res.max_ratio == np.inf).all()
    # the same values marked invalid: never fitted through, corrected around with t = 1
    res = real_consistency_check(
        sh,
        (1, 2, 3, 4, 5),
        3,
        precision=1e-6,
        correct=1,
        invalid=np.isin(np.arange(5), [0])[:, None, None],
    )
    assert res.corrected.all() and (res.suspect == 0).all()
    np.testing.assert_allclose(res.coefficients[0], 77)


def test_shift_bound_covers_tolerance_sized_shifts():
    """Agreement within the tolerance is not equality: two colluders at x = 1, 2 of (3, 5)
    move by 54δ and 18δ, which leaves share 4's residual at 0 and share 5's at 18δ (its
    tolerance), and moves a_0 by 3·54δ − 3·18δ = 108δ.  The check accepts it, and its
    ``shift_bound`` covers the move."""
    delta = 1e-3
    sh = integer_split(np.arange(256).reshape(16, 16), 3, 5).astype(np.float64)
    sh[0] += 54 * delta
    sh[1] += 18 * delta
    res = real_consistency_check(sh, (1, 2, 3, 4, 5), 3, precision=delta, bound_rows=(0,))
    assert res.clean
    moved = np.abs(res.coefficients[0] - np.arange(256).reshape(16, 16))
    np.testing.assert_allclose(moved, 108 * delta, rtol=1e-6)
    assert res.shift_bound is not None and (res.shift_bound[0] >= moved).all()


def test_msss_tolerance_shift_is_stated_in_the_guarantee():
    """Issue 22.6 (SR-MSSS shifts within the tolerance moved pixels by one level while
    reading "verified"), at its worst: colluders at x = 1, 2 of (3, 5) move by
    D_1 = −(8T_4 + 3T_5) and D_2 = −(T_5 + 3T_4) (T_o: share o's residual tolerance, the
    vertex of |D_1 − 3D_2| ≤ T_4, |3D_1 − 8D_2| ≤ T_5 that moves a_0 = 3y_1 − 3y_2 + y_3
    most), so C drops by 15T_4 + 6T_5 ≈ 1.4·10^−3 > ε = 2^−10 and an opaque colour 100
    reads 99.  The image is still "verified", and its guarantee counts the values in doubt
    and says by how many levels they may be off."""

    shape = (6, 6, 6)
    rgba = RGBAVolume(np.full(shape + (3,), 100, np.uint8), np.ones(shape, np.float32))
    ims = _images(rgba, "msss", 3, 5)
    honest = recover(ims)
    assert honest.guarantee.level is Level.VERIFIED
    assert "level boundary" not in honest.guarantee.text  # 100 + 2^−10 is far from 100 ± B
    dl = [share_precision(im.values, 64) for im in ims]
    t4 = dl[3] + dl[0] + 3 * dl[1] + 3 * dl[2]
    t5 = dl[4] + 3 * dl[0] + 8 * dl[1] + 6 * dl[2]
    forged = list(ims)
    d1, d2 = 0.999 * (8 * t4 + 3 * t5), 0.999 * (t5 + 3 * t4)
    hit = (ims[0].values > d1) & (ims[1].values > d2)  # rays that miss stay 0: no share < 0
    forged[0] = dataclasses.replace(ims[0], values=np.where(hit, ims[0].values - d1, ims[0].values))
    forged[1] = dataclasses.replace(ims[1], values=np.where(hit, ims[1].values - d2, ims[1].values))
    r = recover(forged)
    diff = np.abs(r.rgb.astype(int) - honest.rgb.astype(int))
    assert r.guarantee.level is Level.VERIFIED and diff.any()  # the shift is real
    m = re.search(r"(\d+) colour value\(s\) lie within .* up to (\d+) level", r.guarantee.text)
    assert m is not None, r.guarantee.text
    assert int(m.group(1)) >= int((diff > 0).sum()) and int(m.group(2)) >= diff.max()


def test_bound_cap_covers_the_exact_bound():
    """SR-MSSS recovery computes the exact bound only where the one-pass cap leaves a
    floor open, so the cap must never be below the exact bound."""
    rng = np.random.default_rng(7)
    sh = integer_split(rng.integers(0, 256, (8, 8)), 3, 6).astype(np.float64)
    sh += rng.uniform(-1e-4, 1e-4, sh.shape)
    sh[2, 1, 1] += 5.0  # one corrected value
    res = real_consistency_check(sh, range(1, 7), 3, precision=1e-4, bound_rows=(0,))
    exact = res.coefficient_bound(0)
    assert res.corrected[1, 1] and np.isfinite(exact).all()
    assert (res.coefficient_bound_cap(0) >= exact).all()
    np.testing.assert_array_equal(exact, res.shift_bound[0])
    where = np.zeros((8, 8), dtype=bool)
    where[1, 1] = where[3, 4] = True
    np.testing.assert_array_equal(res.coefficient_bound(0, where), exact[where])


def test_rss_tolerance_shift_is_stated_in_the_guarantee(rgba):
    """SR-RSS agrees within 0.5 per share (the rounding to g decimals): one datacenter at
    (3, 4, 5) moving its share by 3·10^−g everywhere stays within the tolerance and moves R
    by up to ≈ 4.3·3·10^−g (the x-coefficient of the inverse Vandermonde matrix), which
    flips floors.  The image still reads "verified" (one datacenter is within what it
    covers), and its guarantee counts the values in doubt."""
    ims = _images(rgba, "rss", 4, 5)
    honest = recover(ims)
    forged = list(ims)
    y = [im.values[..., 0].astype(np.int64) for im in ims]
    # share 5 is predicted from 1..4 by λ = (−1, 4, −6, 4) with tolerance ≥ 0.5·16 = 8:
    # shift only where the forged residual y_5 − ŷ_5 + 3 stays below 7.5 (the attacker
    # cannot see the others, so a real one accepts being caught now and then)
    ok = np.abs(y[4] - (-y[0] + 4 * y[1] - 6 * y[2] + 4 * y[3]) + 3) <= 7.5
    forged[0] = dataclasses.replace(ims[0], values=ims[0].values + 3 * ok[..., None])
    r = recover(forged)
    diff = np.abs(r.rgb.astype(int) - honest.rgb.astype(int))
    assert r.guarantee.level is Level.VERIFIED and r.guarantee.detects >= 1 and diff.any()
    m = re.search(r"(\d+) colour value\(s\) lie within .* up to (\d+) level", r.guarantee.text)
    assert m is not None, r.guarantee.text
    assert int(m.group(1)) >= int((diff > 0).sum()) and int(m.group(2)) >= diff.max()


def test_client_view_refuses_the_forged_image():
    """The client path ``sharecast view`` takes (:meth:`AsyncClient.view`, verify mode):
    five mock datacenters answer with real SR-MSSS share images over the wire format, and
    datacenter 3 sends finite 1.7·10^308 everywhere.  7015050 answered "verified" with the
    forged image; now the view is detected and datacenter 3 is named as tampering."""
    import asyncio
    import json

    import httpx
    from test_net_client_interactive import NONCE, Datacenters, _cam, _manifest

    from sharecast.classify import classify
    from sharecast.net import AsyncClient, PrivateKey
    from sharecast.volume import shepp_logan_phantom

    rgba = classify(shepp_logan_phantom(24), "colour-coded")
    svs = share_volume(rgba, default_params("msss"), volume_id="forgery")
    svs = [dataclasses.replace(sv, sharing_nonce=NONCE) for sv in svs]

    class Forging(Datacenters):
        async def handler(self, request: httpx.Request) -> httpx.Response:
            r = await super().handler(request)
            entry, _ = self.by_port[request.url.port]
            if entry.x != 3:
                return r
            im, _ = wireio.decode_image(r.content)
            nonce = bytes.fromhex(json.loads(request.content)["nonce"])
            data = wireio.encode_image(_huge(im), with_opacity=im.opacity is not None, nonce=nonce)
            own = {k: v for k, v in r.headers.items() if k.startswith("x-sharecast-")}
            return httpx.Response(200, content=data, headers=own)

    async def go():
        owner, key = PrivateKey.generate("owner"), PrivateKey.generate("client")
        m = _manifest(svs, owner)
        dcs = Forging(svs, m)
        c = AsyncClient(
            m, key=key, owner_key=owner.public, transport=httpx.MockTransport(dcs.handler)
        )
        try:
            v = await c.view(_cam(rgba), mode="verify")
        finally:
            await c.aclose()
        return v

    v = asyncio.run(go())
    assert v.answered == (1, 2, 3, 4, 5)
    assert not v.verified and v.guarantee.level == "detected" and v.tampering == (3,)
