"""The ``xray`` scheme against real ``sharecast datacenter`` processes (net/cluster.py).

Every byte the datacenters receive while the owner publishes and the client views is
recorded: share volumes whose values are uniform mod q (chi-square), an all-zero opacity,
the header's public fields, and render requests holding only the camera and request
fields. Then the SR-MPVR guarantees: n − k datacenters killed, one tampering datacenter
named and corrected.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_net_e2e import RecordingTLS, _chi2_uniform

from sharecast.net import Client, publish, start_datacenters
from sharecast.render import orbit
from sharecast.schemes import XRayRecovery, get_scheme, recover, render_share
from sharecast.schemes.files import decode_volume
from sharecast.schemes.xray import attenuation
from sharecast.volume import shepp_logan_phantom

XRAY = get_scheme("xray")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    dcs = start_datacenters(
        6,
        tmp_path_factory.mktemp("xdcs"),
        tamper={6: "shift"},
        extra_args=["--log-level", "warning"],
        timeout=180,
    )
    try:
        yield dcs
    finally:
        dcs.stop()


@pytest.fixture(scope="module")
def mu():
    vol = shepp_logan_phantom(32)
    return attenuation(vol, d=5, mu_max=10_000, mapping="linear")


def _cam(mv, size=40):
    return orbit(mv.shape, mv.spacing, mv.origin, azimuth=30, elevation=15, width=size, height=size)


def _publish(cluster, mv, eps, tmp_path, name, transport=None):
    return publish(
        mv,
        eps,
        key=cluster.owner_key,
        ca=cluster.ca,
        scheme="xray",
        manifest_path=tmp_path / f"{name}.json",
        progress=False,
        transport=transport,
    )


def _client(cluster, m, **kw):
    return Client(m, key=cluster.client_key, owner_key=cluster.owner_public, ca=cluster.ca, **kw)


def test_datacenters_receive_only_uniform_values_the_box_and_cameras(cluster, mu, tmp_path):
    up = RecordingTLS(cluster.ca)
    res = _publish(cluster, mu, cluster.endpoints[:5], tmp_path, "rec", transport=up)
    q = res.manifest.params.q
    puts = [r for r in up.sent if r[0] == "PUT"]
    assert len(puts) == 5
    # the rest: each upload first asks how far an earlier one got (resumable), no body
    assert all(m_ == "GET" and not bytes(b) for m_, _u, _h, b in up.sent if m_ != "PUT")
    plain = mu.mu_fixed.reshape(-1)
    for _m, _url, _headers, body in puts:
        sv = decode_volume(bytes(body))
        vals = sv.values.reshape(-1)
        assert vals.min() >= 0 and vals.max() < q
        assert _chi2_uniform(vals, q) < 130.0  # 63 dof: p ≈ 10^−6 at 130
        assert abs(np.corrcoef(vals.astype(np.float64), plain)[0, 1]) < 0.03
        assert not sv.alpha.any()  # no opacity: a constant zero
        assert sv.shape == mu.shape and sv.spacing == mu.spacing
        assert sv.params.to_wire() == {"d": 5, "f": 5, "mu_max": 10_000, "q": q}
    assert _chi2_uniform(plain, q) > 1e6  # μ^(d) itself fails the test
    view = RecordingTLS(cluster.ca)
    cam = _cam(mu)
    with _client(cluster, res.manifest, transport=view) as c:
        v = c.view(cam, mode="verify")
    assert isinstance(v.recovery, XRayRecovery) and v.verified and not v.tampered
    want = recover([render_share(sv, cam) for sv in XRAY.share_volume(mu, res.manifest.params)])
    np.testing.assert_array_equal(v.recovery.ray_sum_fixed, want.ray_sum_fixed)
    posts = [(u, b) for m_, u, _h, b in view.sent if m_ == "POST"]
    assert len(posts) >= 3
    for _url, body in posts:
        req = json.loads(bytes(body))
        assert set(req) <= {"camera", "nonce", "view_id", "step", "expect", "opacity"}
        assert set(req["expect"]) <= {"x", "params"}
        assert set(req["camera"]) >= {"eye", "width", "height"}


def test_kill_n_minus_k_and_a_tampering_datacenter(cluster, mu, tmp_path):
    eps = cluster.endpoints
    cam = _cam(mu, 32)
    # share 2 -> the adversary (datacenter 6, constant shift)
    res = _publish(cluster, mu, [eps[0], eps[5], *eps[2:5]], tmp_path, "tamper")
    with _client(cluster, res.manifest) as c:
        d = c.view(cam, mode="verify")  # coalition-safe default at (3, 5): detected only
        v = c.view(cam, mode="verify", correct=1)  # the explicit assumption: at most 1 faulty
    assert d.tampered and not d.verified and str(d.guarantee.level) == "detected"
    assert v.tampered and v.tampering == (2,) and v.recovery.corrected and not v.verified
    honest = _publish(cluster, mu, eps[:5], tmp_path, "honest")
    with _client(cluster, honest.manifest) as c:
        ref = c.view(cam, mode="verify")
        np.testing.assert_array_equal(v.recovery.ray_sum_fixed, ref.recovery.ray_sum_fixed)
        cluster[3].kill()
        cluster[4].kill()  # n − k = 2 datacenters gone
        left = c.view(cam, mode="verify")
    assert not left.tampered
    np.testing.assert_array_equal(left.recovery.ray_sum_fixed, ref.recovery.ray_sum_fixed)
