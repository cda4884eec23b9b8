"""Coalition-safe verification (issue 9.4) and share images bound to volume and view (9.5).

The policy (``sharecast.schemes._guarantee``): with r share images and threshold k the
default correction radius is t = min(max(0, r − 2k + 1), ⌊(r − k)/2⌋), so k − 1 colluders
plus t corrections never reach another codeword; more is an explicit assumption.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sharecast.classify import RGBAVolume
from sharecast.cli import main
from sharecast.net.tamper import Tamperer
from sharecast.render import orbit
from sharecast.schemes import (
    Guarantee,
    IncompatibleShares,
    Level,
    Recovery,
    default_params,
    files,
    get_scheme,
    recover,
    render_share,
    safe_correction,
    share_volume,
    view_digest,
)
from sharecast.schemes._guarantee import max_correction, resolve_correction
from sharecast.schemes.msss import share_image_bound
from sharecast.sharing import (
    integer_split,
    real_consistency_check,
    shamir_robust_decode,
    shamir_split,
)
from sharecast.wire import BadParameter, decode_share_image, encode_share_image


def _rgba(shape=(10, 11, 12), seed=5) -> RGBAVolume:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 190, shape + (3,), dtype=np.uint8)
    alpha = (rng.random(shape) * 0.3).astype(np.float32)
    return RGBAVolume(rgb, alpha)


def _cam(rgba, az=30.0, size=18, **kw):
    return orbit(
        rgba.alpha.shape,
        rgba.spacing,
        rgba.origin,
        azimuth=az,
        elevation=10,
        width=size,
        height=size,
        **kw,
    )


@pytest.fixture(scope="module")
def rgba():
    return _rgba()


def _images(rgba, scheme, k=None, n=None, cam=None):
    p = default_params(scheme, k, n)
    cam = cam or _cam(rgba)
    return [render_share(sv, cam) for sv in share_volume(rgba, p)]


def _forge(ims, scheme):
    """Issue 9.3 in-process: shares 2 and 4 shifted by −c and +3c, so that shares 1..4 lie
    on P(x) + c(x − 1)(x − 3) (c = 20 colour levels: every colour off by 3c = 60)."""
    p = ims[0].params
    out = list(ims)
    if scheme == "mpvr":
        c = 20 * 10 ** (p.d + p.f)
        out[1] = dataclasses.replace(ims[1], values=(ims[1].values - c) % p.q)
        out[3] = dataclasses.replace(ims[3], values=(ims[3].values + 3 * c) % p.q)
    else:  # where both shifted values stay in [0, S_x]: a negative value is no share (issue 22)
        ok = (ims[1].values >= 20.0) & (ims[3].values + 60.0 <= share_image_bound(p, 4))
        out[1] = dataclasses.replace(
            ims[1], values=np.where(ok, ims[1].values - 20.0, ims[1].values)
        )
        out[3] = dataclasses.replace(
            ims[3], values=np.where(ok, ims[3].values + 60.0, ims[3].values)
        )
    return out


# -- the policy ------------------------------------------------------------------------


def test_safe_radius_table():
    # (r, k) -> t: c + t <= r − k for every coalition c <= k − 1
    table = {(5, 3): 0, (6, 3): 1, (7, 3): 2, (9, 3): 3, (4, 3): 0, (5, 4): 0, (8, 4): 1}
    for (r, k), t in table.items():
        assert safe_correction(r, k) == t, (r, k)
    for r in range(2, 20):
        for k in range(2, r + 1):
            t = safe_correction(r, k)
            assert 0 <= t <= max_correction(r, k)
            if r >= 2 * k - 1:  # coalition-safe: k − 1 colluders never reach another codeword
                assert (k - 1) + t <= r - k
    assert resolve_correction(5, 3, None) == (0, False)
    assert resolve_correction(5, 3, 1) == (1, True)  # beyond the safe radius: an assumption
    assert resolve_correction(5, 3, 7) == (1, True)  # capped at ⌊(r − k)/2⌋
    assert resolve_correction(6, 3, 1) == (1, False)
    with pytest.raises(ValueError):
        resolve_correction(5, 3, -1)


@pytest.mark.parametrize("scheme", ["mpvr", "msss"])
def test_coordinated_forgery_never_verified_or_corrected(rgba, scheme):
    ims = _images(rgba, scheme)
    honest = recover(ims)
    assert honest.verified and honest.guarantee.level is Level.VERIFIED
    assert honest.guarantee.text == (
        "verified: all 5 share images agree; any 2 colluding datacenters would have been detected"
    )
    forged = _forge(ims, scheme)
    # the forgery is real: shares 1..4 agree on an image 60 levels off
    four = recover(forged[:4])
    assert four.verified and np.abs(four.rgb.astype(int) - honest.rgb.astype(int)).max() > 0
    assert "a coalition of 2 (k − 1) datacenters could go undetected" in four.guarantee.text
    r = recover(forged)
    assert r.guarantee.level is Level.DETECTED and r.tampered
    assert not r.verified and not r.corrected and r.named == ()
    assert r.summary().startswith("shares used: 1, 2, 3, 4, 5; TAMPERING DETECTED")
    # the old radius, now an explicit assumption: fooled, blames the honest share 5
    fooled = recover(forged, correct=1)
    assert fooled.corrected and not fooled.verified and fooled.named == (5,)
    assert fooled.guarantee.assumed and not fooled.guarantee.coalition_safe
    assert "could have made a wrong image look corrected" in fooled.guarantee.text


@pytest.mark.parametrize("scheme", ["mpvr", "msss"])
def test_n6_corrects_one_random_tamperer_and_detects_two_colluders(rgba, scheme):
    ims = _images(rgba, scheme, 3, 6)
    honest = recover(ims)
    assert honest.guarantee.t == 1 and honest.guarantee.detects == 2
    one = list(ims)
    s = get_scheme(scheme)
    one[3] = dataclasses.replace(ims[3], values=s.random_values(ims[3], ims[3].values.shape))
    r = recover(one)
    assert r.guarantee.level is Level.CORRECTED and r.corrected and not r.verified
    assert r.named == (4,) and not r.guarantee.assumed and r.guarantee.coalition_safe
    np.testing.assert_array_equal(r.rgb, honest.rgb)
    assert "corrected 1 share [4]" in r.guarantee.text
    assert "under the assumption that at most 1 datacenter is faulty" in r.guarantee.text
    two = _forge(ims, scheme)
    r = recover(two)
    assert r.guarantee.level is Level.DETECTED and not r.corrected and not r.verified
    assert r.named == ()
    # random colluders as well (not fitting any polynomial)
    rnd = list(ims)
    for i in (1, 4):
        rnd[i] = dataclasses.replace(ims[i], values=s.random_values(ims[i], ims[i].values.shape))
    assert recover(rnd).guarantee.level is Level.DETECTED


def test_tamper_collude_mode_is_the_coordinated_forgery(rgba):
    """The datacenters' ``--tamper collude`` (TEST/DEMO ADVERSARY) gives the same shares as
    the in-process forgery, independently in each colluder."""
    ims = _images(rgba, "mpvr")
    t = Tamperer("collude")
    net = [t(im) if im.x in (2, 4) else im for im in ims]
    for a, b in zip(net, _forge(ims, "mpvr"), strict=True):
        np.testing.assert_array_equal(a.values, b.values)
    assert t(ims[0]).values.tolist() == ims[0].values.tolist()  # x = 1 is spared: unchanged
    assert recover(net).guarantee.level is Level.DETECTED


def test_rss_states_what_it_cannot_cover(rgba):
    r = recover(_images(rgba, "rss"))
    g = r.guarantee
    assert g.level is Level.VERIFIED and g.r == 5 and g.k == 4 and g.detects == 1
    assert "any 1 colluding datacenter would have been detected" in g.text
    assert "a coalition of 3 (k − 1) datacenters could go undetected" in g.text


def test_unchecked_and_legacy_guarantees(rgba):
    ims = _images(rgba, "mpvr")
    r = recover(ims[:3])
    assert r.guarantee.level is Level.UNCHECKED and not r.verified
    assert r.guarantee.text.startswith("NOT verified (only k = 3")
    off = recover(ims, verify=False)
    assert off.guarantee.level is Level.UNCHECKED and "verification off" in off.guarantee.text
    legacy = Recovery(r.rgb, r.opacity, (1, 2, 3, 4), verified=True)
    assert legacy.guarantee.level is Level.VERIFIED and legacy.guarantee.detects == 0
    assert Guarantee.failed("no share images", 3).level is Level.FAILED
    assert r.guarantee.to_dict()["level"] == "unchecked"


def test_opacity_majority_follows_the_radius(rgba):
    ims = _images(rgba, "mpvr", 3, 6)
    op = ims[2].opacity.copy()
    op[2:6, 2:6] = 255 - op[2:6, 2:6]
    bad = list(ims)
    bad[2] = dataclasses.replace(ims[2], opacity=op)
    r = recover(bad)  # t = 1: one opacity outvoted by five
    assert r.corrected and r.named == (3,)
    r0 = recover(bad, correct=0)
    assert r0.guarantee.level is Level.DETECTED and r0.named == ()


# -- decoders --------------------------------------------------------------------------


def test_robust_decode_radius_argument():
    q = 2560000000013
    secret = np.arange(40, dtype=np.int64).reshape(5, 8)
    sh = shamir_split(secret, 3, 7, q)
    sh[1, 0, 0] = (sh[1, 0, 0] + 1) % q
    sh[5, 0, 0] = (sh[5, 0, 0] + 7) % q
    full = shamir_robust_decode(sh, tuple(range(1, 8)), 3, q)
    assert full.radius == 2 and not full.uncorrectable.any() and full.values[0, 0] == 0
    one = shamir_robust_decode(sh, tuple(range(1, 8)), 3, q, correct=1)
    assert one.radius == 1 and one.uncorrectable[0, 0] and one.uncorrectable.sum() == 1
    zero = shamir_robust_decode(sh, tuple(range(1, 8)), 3, q, correct=0)
    assert not zero.wrong_mask.any() and zero.uncorrectable[0, 0]


def test_residual_check_corrects_t_wrong_shares():
    sh = integer_split(np.full((4, 4), 77), 3, 7).astype(np.float64)
    sh[1, 0, 0] += 5.0
    sh[4, 0, 0] -= 3.0
    xs = tuple(range(1, 8))
    res = real_consistency_check(sh, xs, 3, precision=1e-6, correct=2)
    assert res.corrected[0, 0] and not res.ambiguous.any()
    assert res.suspect_counts.tolist() == [0, 1, 0, 0, 1, 0, 0]
    np.testing.assert_allclose(res.coefficients[0], 77.0, atol=1e-6)
    res1 = real_consistency_check(sh, xs, 3, precision=1e-6, correct=1)
    assert res1.ambiguous[0, 0] and res1.suspect_counts.sum() == 0


# -- binding (issue 9.5) ---------------------------------------------------------------


def test_images_carry_binding_and_recover_refuses_mixtures(rgba):
    cam = _cam(rgba)
    p = default_params("mpvr")
    a = share_volume(rgba, p, volume_id="vol-a")
    b = share_volume(rgba, p, volume_id="vol-a")  # the same volume shared again
    assert a[0].sharing_nonce == a[4].sharing_nonce != b[0].sharing_nonce
    ims = [render_share(sv, cam) for sv in a]
    assert {im.binding for im in ims} == {("vol-a", a[0].sharing_nonce, view_digest(cam))}
    other_sharing = render_share(b[2], cam)
    with pytest.raises(IncompatibleShares, match="sharing"):
        recover([ims[0], ims[1], other_sharing])
    other_view = render_share(a[2], _cam(rgba, az=31.0))
    with pytest.raises(IncompatibleShares, match="view"):
        recover([ims[0], ims[1], other_view, ims[3], ims[4]])
    other_step = render_share(a[2], cam, step=0.7)
    with pytest.raises(IncompatibleShares, match="view"):
        recover([ims[0], ims[1], other_step])
    other_volume = dataclasses.replace(ims[2], volume_id="vol-b")
    with pytest.raises(IncompatibleShares, match="volume"):
        recover([ims[0], ims[1], other_volume])


def test_view_digest_covers_camera_and_step(rgba):
    cam = _cam(rgba)
    assert view_digest(cam) == view_digest(_cam(rgba)) and len(view_digest(cam)) == 32
    digests = {
        view_digest(cam),
        view_digest(cam, 0.5),
        view_digest(_cam(rgba, az=30.0001)),
        view_digest(_cam(rgba, size=19)),
        view_digest(_cam(rgba, projection="parallel")),
    }
    assert len(digests) == 5


def test_binding_fields_on_the_wire(rgba, tmp_path):
    ims = _images(rgba, "msss")
    back = files.decode_image(files.encode_image(ims[1]))
    assert back.binding == ims[1].binding and back.sharing_nonce and back.view_hash
    sv = share_volume(rgba, default_params("rss"))[0]
    assert files.decode_volume(files.encode_volume(sv)).sharing_nonce == sv.sharing_nonce
    f = decode_share_image(
        encode_share_image(
            np.zeros((2, 2, 3), dtype=np.int64),
            scheme="mpvr",
            x=1,
            k=3,
            n=5,
            volume_id="v",
            params=default_params("mpvr").to_wire(),
            sharing_nonce=b"\x01" * 16,
            view_hash=b"\x02" * 16,
        )
    )
    assert f.header.sharing_nonce == b"\x01" * 16 and f.header.view_hash == b"\x02" * 16
    with pytest.raises(BadParameter, match="view_hash"):
        encode_share_image(
            np.zeros((2, 2, 3), dtype=np.int64),
            scheme="mpvr",
            x=1,
            k=3,
            n=5,
            volume_id="v",
            params=default_params("mpvr").to_wire(),
            view_hash=b"\x02" * 5,
        )


def test_cli_recover_refuses_mixed_views_exit_2_without_png(tmp_path, capsys):
    d = tmp_path / "s"
    assert main(["share", "--phantom-size", "16", "-o", str(d)]) == 0
    imgs = []
    for p in range(1, 6):
        out = tmp_path / f"img_{p}.bin"
        az = "40" if p == 3 else "30"
        cmd = ["render-share", str(d / f"share_{p}"), "--size", "12", "--azimuth", az]
        assert main([*cmd, "-o", str(out)]) == 0
        imgs.append(str(out))
    capsys.readouterr()
    png = tmp_path / "rec.png"
    assert main(["recover", *imgs, "-o", str(png)]) == 2
    err = capsys.readouterr().err
    assert "different views cannot be combined" in err and "Traceback" not in err
    assert not png.exists()


def test_cli_recover_exit_codes_by_guarantee(tmp_path, capsys):
    d = tmp_path / "s"
    assert main(["share", "--phantom-size", "16", "-n", "6", "-o", str(d)]) == 0
    imgs = []
    for p in range(1, 7):
        out = tmp_path / f"img_{p}.bin"
        assert main(["render-share", str(d / f"share_{p}"), "--size", "12", "-o", str(out)]) == 0
        imgs.append(str(out))
    png = tmp_path / "rec.png"
    capsys.readouterr()
    assert main(["recover", *imgs, "-o", str(png)]) == 0
    assert "verified: all 6 share images agree" in capsys.readouterr().out
    assert main(["recover", *imgs[:3], "-o", str(png)]) == 0  # unchecked: exit 0, said so
    assert "NOT verified" in capsys.readouterr().out
    im = files.read_image(imgs[1])
    files.write_image(imgs[1], dataclasses.replace(im, values=(im.values + 12345) % im.params.q))
    png.unlink()
    # corrected (safe radius 1): below the default --require verified (issue 22 point 7)
    assert main(["recover", *imgs, "-o", str(png)]) == 5
    cap = capsys.readouterr()
    assert "corrected 1 share [2]" in cap.out and "NOT verified" in cap.err and not png.exists()
    assert main(["recover", *imgs, "--require", "corrected", "-o", str(png)]) == 0
    assert png.exists()
    png.unlink()
    assert main(["recover", *imgs, "--correct", "0", "-o", str(png)]) == 3  # detected
    assert "TAMPERING DETECTED" in capsys.readouterr().out and not png.exists()
    with pytest.raises(SystemExit) as exc:  # argparse's usage error
        main(["recover", *imgs, "--correct", "-1", "-o", str(png)])
    assert exc.value.code == 2 and "must be >= 0" in capsys.readouterr().err
