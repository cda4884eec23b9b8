"""The ``xray`` scheme: secret-shared ray sums, nothing but the box public.

Known answers (a single bright voxel, a constant slab), the int64 kernel against Python
integers, recovery within the proven bound against the float reference (every shared data
set), uniform shares, the robust recovery and the wire format of SR-MPVR.
"""

from __future__ import annotations

import dataclasses
import gzip
import math

import numpy as np
import pytest
from conftest import DATA_DIR

from sharecast.render import Geometry, ViewOptions, look_at, max_samples_per_ray, orbit
from sharecast.render.rays import generate_rays
from sharecast.render.reference import _interval
from sharecast.render.shares import ray_sum, render_raysum_mod_q
from sharecast.schemes import ParameterError, SchemeParams, XRayRecovery, get_scheme, recover
from sharecast.schemes import files as share_files
from sharecast.schemes.xray import (
    DEFAULT_Q,
    MU_WATER_60KEV,
    MuVolume,
    attenuation,
    error_bound,
    hu_to_mu,
    linear_to_mu,
    view_bound,
)
from sharecast.volume import Volume

XRAY = get_scheme("xray")
P = XRAY.params()


def _parallel_x(geom: Geometry, y: float, z: float, w: int = 1, h: int = 1):
    """A parallel ray along +x through voxel-index (y, z) (spacing 1 in y, z)."""
    return look_at((-5.0, y, z), (0.0, y, z), width=w, height=h, projection="parallel")


def reference_raysum_mod_q(shares, geometry, camera, *, q, f, step):
    """S'_p in Python integers, one ray and one sample at a time (no int64 arithmetic)."""
    o, dr = generate_rays(camera, geometry)
    nz, ny, nx = geometry.shape
    tn, tf = _interval(o, dr, geometry, ViewOptions(jitter=False))  # the box only
    lim = np.array([nx - 1, ny - 1, nz - 1], dtype=np.float64)
    scale = float(step * 10**f)
    out = np.zeros(o.shape[0], dtype=np.int64)
    for r in range(o.shape[0]):
        if not tf[r] >= tn[r]:
            continue
        acc = 0
        for i in range(math.ceil(tn[r] / step), math.floor(tf[r] / step) + 1):
            p = np.clip(o[r] + (i * step) * dr[r], 0.0, lim)
            c0 = np.minimum(np.floor(p).astype(np.int64), (lim - 1).astype(np.int64))
            fr = p - c0
            for dz in (0, 1):
                for dy in (0, 1):
                    for dx in (0, 1):
                        w = (
                            (fr[0] if dx else 1.0 - fr[0])
                            * (fr[1] if dy else 1.0 - fr[1])
                            * (fr[2] if dz else 1.0 - fr[2])
                        )
                        wf = int(math.floor(w * scale + 0.5))
                        acc += int(shares[c0[2] + dz, c0[1] + dy, c0[0] + dx, 0]) * wf
        out[r] = acc % q
    return out.reshape(camera.height, camera.width, 1)


def _share_recover(mv: MuVolume, cam, *, step=None, k=3, n=5) -> XRayRecovery:
    p = XRAY.params(k, n)
    images = [XRAY.render_share(sv, cam, step=step) for sv in XRAY.share_volume(mv, p)]
    res = XRAY.recover(images[:k])
    assert isinstance(res, XRayRecovery)
    return res


# -- known answers -------------------------------------------------------------------------


def test_single_bright_voxel_gives_its_mu_times_the_step_on_its_ray():
    """One voxel μ^(d) = 5000 (0.05 mm⁻¹) at (x, y, z) = (3, 2, 2) of a 7×5×5 zero grid; a
    parallel ray along +x through y = z = 2 samples x = 0, Δ, 2Δ, ...: the tent of trilinear
    interpolation integrates to μ·1 voxel = 0.05·1 mm whatever Δ divides 1; a ray through
    y = 1 (one voxel away) sees nothing."""
    mu = np.zeros((5, 5, 7), dtype=np.int64)
    mu[2, 2, 3] = 5000
    mv = MuVolume(mu, 5)
    geom = Geometry(mu.shape)
    for step in (1.0, 0.5, 0.25):
        res = _share_recover(mv, _parallel_x(geom, 2.0, 2.0), step=step)
        assert res.ray_sum_fixed[0, 0] == 5000 * 10**5  # exact: weights Δ·10^f are integers
        assert res.ray_sum[0, 0] == pytest.approx(0.05, abs=1e-12)
    assert _share_recover(mv, _parallel_x(geom, 1.0, 2.0)).ray_sum[0, 0] == 0.0


def test_constant_slab_gives_mu_times_the_path_length_in_mm():
    """μ = μ_water everywhere in a 11×4×4 grid with x spacing 2 mm: a ray along x crosses
    (11 − 1)·2 = 20 mm between the first and last voxel centres; at Δ = 0.5 mm it takes 41
    samples, the Riemann sum is 41·0.5·μ (the box-clipped samples, both ends included)."""
    d = P.d
    mu_w = round(MU_WATER_60KEV * 10**d)
    mv = MuVolume(np.full((4, 4, 11), mu_w, dtype=np.int64), d, spacing=(2.0, 1.0, 1.0))
    cam = look_at((-5.0, 1.5, 1.5), (0.0, 1.5, 1.5), width=1, height=1, projection="parallel")
    res = _share_recover(mv, cam, step=0.5)
    assert res.ray_sum_fixed[0, 0] == 41 * mu_w * 50_000
    assert res.ray_sum[0, 0] == pytest.approx(41 * 0.5 * mu_w / 10**d, abs=1e-12)
    # transmission exp(−∫μ) of 20.5 mm of water at 60 keV
    t = res.picture(1.0, 0.5, transmission=True)
    assert t[0, 0, 0] == round(255 * math.exp(-0.5 * 41 * mu_w / 10**d))


def test_hu_to_mu_at_60_kev():
    assert hu_to_mu(np.array([-1000.0, 0.0, 1000.0, -2000.0])).tolist() == pytest.approx(
        [0.0, 0.02059, 0.04118, 0.0]
    )
    vol = Volume(np.array([[[-1000, 0], [1000, 3000]]] * 2, dtype=np.int16), meta={"units": "HU"})
    mv = attenuation(vol, d=5, mu_max=10_000)
    assert mv.mu_fixed[0].tolist() == [[0, 2059], [4118, 8236]] and "60 keV" in mv.mapping
    lin = attenuation(vol, d=5, mu_max=10_000, mapping="linear")
    assert lin.mu_fixed[0, 0, 0] == 0 and lin.mu_fixed[0, 1, 1] == 2059


# -- exactness -----------------------------------------------------------------------------


def test_kernel_equals_python_integers_on_an_oblique_perspective_view():
    rng = np.random.default_rng(3)
    shape = (9, 8, 7)
    shares = rng.integers(0, DEFAULT_Q, shape + (1,), dtype=np.int64)
    geom = Geometry(shape, (1.0, 1.3, 0.7), (0.5, -1.0, 2.0))
    cam = orbit(geom.shape, geom.spacing, geom.origin, azimuth=37, elevation=21, width=9, height=7)
    for step in (0.7, 0.31):
        got = render_raysum_mod_q(shares, geom, cam, q=P.q, f=P.f, step=step)
        want = reference_raysum_mod_q(shares, geom, cam, q=P.q, f=P.f, step=step)
        assert got.dtype == np.int64 and np.array_equal(got, want)
        assert (got > 0).sum() > 20  # the view hits the box


def test_recovery_within_the_bound_against_the_float_reference():
    rng = np.random.default_rng(4)
    mu = rng.uniform(0, 0.1, (12, 11, 10))
    mv = attenuation(Volume(mu), d=5, mu_max=10_000, mapping="hu", hu_offset=0.0)
    mv = MuVolume(np.clip(np.floor(mu * 1e5 + 0.5), 0, 10_000).astype(np.int64), 5)
    geom = Geometry(mv.shape)
    cam = orbit(
        geom.shape, geom.spacing, geom.origin, azimuth=50, elevation=30, width=16, height=12
    )
    for step in (1.0, 0.37):
        res = _share_recover(mv, cam, step=step)
        c = max_samples_per_ray(geom, step)
        ref_f = ray_sum(mu[..., None], geom, cam, step=step)[..., 0]
        ref_d = ray_sum(mv.mu[..., None], geom, cam, step=step)[..., 0]
        assert np.abs(res.ray_sum - ref_f).max() <= error_bound(P, c, step)
        assert np.abs(res.ray_sum - ref_d).max() <= error_bound(P, c, step, of_shared=True)
        assert ref_f.max() > 0.3


def _datasets():
    rows = []
    for line in (DATA_DIR / "README.md").read_text().splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) > 6 and cells[2].endswith((".raw", ".raw.gz")) and "×" in cells[3]:
            dims = tuple(int(v) for v in cells[3].split("×"))
            dt = {"uint8": "u1", "int16": "<i2"}.get(cells[4].split()[0], ">u2")
            if "uint16" in cells[4]:
                dt = ">u2"
            elif "int16" in cells[4]:
                dt = "<i2"
            sp = tuple(float(v) for v in cells[5].split()[:3]) if cells[5][0].isdigit() else None
            rows.append((cells[1], cells[2].split()[0], dims, dt, sp))
    return rows


@pytest.mark.skipif(not (DATA_DIR / "README.md").exists(), reason="no ../shared/data")
def test_every_data_set_recovers_within_the_bound():
    """Every data set of ../shared/data, shared (linear μ map), one oblique 64×64 view, at
    the default step: |Ŝ − S_float| within ε for the longest ray of the volume on every
    pixel (k of n shares and all n verified)."""
    rows = _datasets()
    assert len(rows) >= 10
    for name, file, (nx, ny, nz), dt, sp in rows:
        raw = (DATA_DIR / name / file).read_bytes()
        if file.endswith(".gz"):
            raw = gzip.decompress(raw)
        data = np.frombuffer(raw, dtype=dt, count=nx * ny * nz).reshape(nz, ny, nx)
        vol = Volume(data, spacing=sp or (1.0, 1.0, 1.0))
        mv = attenuation(vol, d=P.d, mu_max=P.mu_max, mapping="linear")
        geom = Geometry(mv.shape, mv.spacing)
        cam = orbit(geom.shape, geom.spacing, geom.origin, azimuth=30, elevation=20,
                    width=64, height=64)  # fmt: skip
        images = [XRAY.render_share(sv, cam) for sv in XRAY.share_volume(mv, P)]
        res = XRAY.recover(images)
        assert res.verified and not res.tampered, name
        mu = linear_to_mu(data)  # the owner's float μ, before rounding to d decimals
        ref = ray_sum(mu[..., None], geom, cam)[..., 0]
        err = np.abs(res.ray_sum - ref).max()
        assert err <= view_bound(P, geom), (name, err, view_bound(P, geom))
        assert ref.max() > 0.1, name


# -- parameters, security, integrity, wire ------------------------------------------------


def test_parameters_overhead_and_refusals():
    assert P.q == DEFAULT_Q and P.image_value_bits == 43 and P.channels == 1
    assert P.bits_per_pixel == 3 * 43 and P.overhead == pytest.approx(129 / 32 - 1)
    assert SchemeParams.from_dict(P.to_dict()) == P
    with pytest.raises(ParameterError, match="prime"):
        XRAY.params(q=2**42)
    with pytest.raises(ParameterError, match="exceed mu_max"):
        XRAY.params(q=10_007, mu_max=10)
    mv = MuVolume(np.zeros((4, 4, 4), dtype=np.int64), 5)
    sv = XRAY.share_volume(mv, P)[0]
    geom = Geometry(mv.shape)
    with pytest.raises(ParameterError, match="could reach"):
        XRAY.render_share(sv, _parallel_x(geom, 1, 1), step=100.0)
    with pytest.raises(ParameterError, match="attenuation"):
        from sharecast.classify import RGBAVolume

        XRAY.share_volume(
            RGBAVolume(np.zeros((4, 4, 4, 3), np.uint8), np.zeros((4, 4, 4), np.float32)), P
        )


def test_one_share_is_uniform_whatever_the_volume():
    """Chi-square of one share volume's values (64 bins over [0, q)) for a constant and a
    structured μ: uniform (p > 10^−4), and no opacity (all zero) anywhere."""
    for mu in (np.full((40, 40, 40), 2059), np.indices((40, 40, 40)).sum(0) * 80):
        sv = XRAY.share_volume(MuVolume(mu.astype(np.int64), 5), P)[1]
        counts = np.bincount((sv.values.reshape(-1) * 64 // P.q).astype(np.int64), minlength=64)
        exp = sv.values.size / 64
        chi2 = float(((counts - exp) ** 2 / exp).sum())
        assert chi2 < 130  # 63 degrees of freedom: P(chi2 > 130) < 1e-5
        assert not sv.alpha.any()


def test_robust_recovery_names_and_corrects_a_tampered_share():
    rng = np.random.default_rng(5)
    mv = MuVolume(rng.integers(0, 10_001, (10, 9, 8)).astype(np.int64), 5)
    geom = Geometry(mv.shape)
    cam = orbit(
        geom.shape, geom.spacing, geom.origin, azimuth=20, elevation=10, width=12, height=10
    )
    images = [XRAY.render_share(sv, cam) for sv in XRAY.share_volume(mv, P)]
    clean = recover(images[:3])
    assert not clean.verified and "nothing could be checked" in clean.message
    bad = images[2].values.copy()
    bad[3:6, 4:8] = (bad[3:6, 4:8] + 12345) % P.q
    tampered = [*images[:2], dataclasses.replace(images[2], values=bad), *images[3:]]
    # (3, 5): the coalition-safe radius is 0, so the default detects (names nobody) ...
    res = recover(tampered)
    assert res.tampered and not res.verified and not res.corrected and res.named == ()
    assert str(res.guarantee.level) == "detected"
    # ... and correcting one is an explicit assumption, never "verified"
    res = recover(tampered, correct=1)
    assert res.named == (3,) and res.corrected and not res.verified
    assert res.guarantee.assumed and "assumption" in res.guarantee.text
    assert np.array_equal(res.ray_sum_fixed, clean.ray_sum_fixed)
    four = recover(tampered[:4])  # m − k = 1: detected, not corrected
    assert four.tampered and not four.verified
    assert np.array_equal(recover(images[1:4]).ray_sum_fixed, clean.ray_sum_fixed)


def test_wire_round_trip_without_opacity(tmp_path):
    mv = MuVolume(np.arange(4 * 5 * 6, dtype=np.int64).reshape(4, 5, 6) * 50, 5)
    shares = XRAY.share_volume(mv, P, volume_id="xr-1")
    buf = share_files.encode_volume(shares[0])
    back = share_files.decode_volume(buf)
    assert back.params == P and np.array_equal(back.values, shares[0].values)
    assert not back.alpha.any()
    cam = orbit(back.shape, back.spacing, back.origin, azimuth=10, elevation=5, width=8, height=6)
    ims = [XRAY.render_share(share_files.decode_volume(share_files.encode_volume(s)), cam)
           for s in shares[:3]]  # fmt: skip
    data = [share_files.encode_image(im) for im in ims]
    assert len(data[0]) == share_files.image_size(
        P,
        8,
        6,
        x=1,
        volume_id="xr-1",
        with_opacity=False,
        sharing_nonce=ims[0].sharing_nonce,
        view_hash=ims[0].view_hash,
    )
    dec = [share_files.decode_image(b) for b in data]
    assert all(im.opacity is None for im in dec)
    assert np.array_equal(recover(dec).ray_sum_fixed, recover(ims).ray_sum_fixed)


def test_two_colluding_datacenters_see_jointly_uniform_pairs():
    """k = 3: any two shares of a voxel are jointly uniform on [0, q)², whatever μ is —
    chi-square of the 16×16 histogram of (s_1, s_4) pairs for a constant and a ramp μ."""
    for mu in (np.full((40, 40, 40), 10_000), np.indices((40, 40, 40)).sum(0) * 80):
        sv = XRAY.share_volume(MuVolume(mu.astype(np.int64), 5), P)
        a = (sv[0].values.reshape(-1) * 16 // P.q).astype(np.int64)
        b = (sv[3].values.reshape(-1) * 16 // P.q).astype(np.int64)
        counts = np.bincount(a * 16 + b, minlength=256)
        exp = a.size / 256
        chi2 = float(((counts - exp) ** 2 / exp).sum())
        assert chi2 < 350  # 255 degrees of freedom: P(chi2 > 350) < 1e-4
        if mu.std() > 0:  # and neither share correlates with μ
            for s in (sv[0], sv[3]):
                assert abs(np.corrcoef(s.values.reshape(-1), mu.reshape(-1))[0, 1]) < 0.02
