"""The whole chain against real ``sharecast datacenter`` processes on loopback ports.

One module-wide cluster over TLS (a throwaway CA) with per-run Ed25519 keys: datacenters
1..5 honest, datacenter 6 a TEST/DEMO ADVERSARY (``--tamper shift``) that stands in for
share 2 in the tampering tests, datacenters 7 and 8 TEST/DEMO ADVERSARIES of one coalition
(``--tamper collude``) that stand in for shares 2 and 4 in the coordinated-forgery tests.
Every wait is bounded; the processes are stopped (SIGTERM, then SIGKILL) in the fixture's
finally.
"""

from __future__ import annotations

import hashlib
import json
import socket
import threading
import time
from dataclasses import replace

import httpx
import numpy as np
import pytest

from sharecast.classify import classify
from sharecast.cli import main
from sharecast.net import (
    Client,
    ConfigError,
    DatacenterEntry,
    ManifestError,
    NotEnoughShares,
    PrivateKey,
    Signer,
    UploadError,
    manifest_for,
    publish,
    start_datacenters,
    upload_shares,
)
from sharecast.net.transport import ssl_context
from sharecast.net.wireio import decode_image
from sharecast.render import orbit, render
from sharecast.schemes import default_params, recover, render_share, share_volume
from sharecast.volume import shepp_logan_phantom

SCHEMES = ["mpvr", "msss", "rss"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    dcs = start_datacenters(
        8,
        tmp_path_factory.mktemp("dcs"),
        tamper={6: "shift", 7: "collude", 8: "collude"},
        extra_args=["--log-level", "warning"],
        timeout=180,
    )
    try:
        yield dcs
    finally:
        dcs.stop()


@pytest.fixture(scope="module")
def honest(cluster):
    return cluster.endpoints[:5]


@pytest.fixture(scope="module")
def tokens(cluster):
    """(kept name) the run's credentials: the cluster itself carries them."""
    return cluster


def _up(cluster, shares, eps, **kw):
    return upload_shares(shares, eps, cluster.owner_key, ca=cluster.ca, **kw)


def _manifest(cluster, shares, ups, **kw):
    sv = shares[0]
    return manifest_for(sv, sv.params, sv.volume_id, ups, cluster.owner_key, **kw)


def _publish(cluster, shares, eps):
    return _manifest(cluster, shares, _up(cluster, shares, eps))


def _client(cluster, m, **kw):
    kw.setdefault("key", cluster.client_key)
    kw.setdefault("owner_key", cluster.owner_public)
    return Client(m, ca=cluster.ca, **kw)


def _remap(cluster, m, urls: dict[int, str]):
    """The manifest with share x's datacenter at another URL (re-signed by the owner)."""
    dcs = tuple(
        DatacenterEntry(urls.get(d.x, d.url), d.x, d.id, d.volume_sha256) for d in m.datacenters
    )
    return replace(m, datacenters=dcs).sign(cluster.owner_key)


@pytest.fixture(scope="module")
def rgba():
    return classify(shepp_logan_phantom(32), "colour-coded")


def _cam(rgba, size=48, az=30.0):
    return orbit(
        rgba.alpha.shape,
        rgba.spacing,
        rgba.origin,
        azimuth=az,
        elevation=15,
        width=size,
        height=size,
    )


def _shares(rgba, scheme, vid):
    return share_volume(rgba, default_params(scheme), volume_id=vid)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_view_equals_in_process(cluster, honest, rgba, scheme):
    shares = _shares(rgba, scheme, f"eq-{scheme}")
    m = _publish(cluster, shares, honest)
    cam = _cam(rgba)
    local = [render_share(sv, cam) for sv in shares]
    with _client(cluster, m) as c:
        v = c.view(cam, mode="verify")
        assert v.answered == (1, 2, 3, 4, 5) and v.verified and not v.tampered
        for got, want in zip(v.images, local, strict=True):  # share images bit-identical
            np.testing.assert_array_equal(got.values, want.values)
            np.testing.assert_array_equal(got.opacity, want.opacity)
        ref = recover(local)
        np.testing.assert_array_equal(v.rgb, ref.rgb)
        np.testing.assert_array_equal(v.alpha, ref.alpha)
        f = c.view(cam, mode="fast")
        k = shares[0].params.k
        assert len(f.answered) == k and not f.verified
        assert sum(r.opacity for r in f.reports if r.status == "ok") == 1  # opacity once
        ref_k = recover([local[x - 1] for x in f.answered])
        np.testing.assert_array_equal(f.rgb, ref_k.rgb)


def _contains_plaintext(blob: bytes, rgb_bytes: bytes) -> bool:
    """Any 64-byte window of the plaintext colours (from a busy region) inside ``blob``."""
    step = max(1, len(rgb_bytes) // 64)
    for off in range(0, len(rgb_bytes) - 64, step):
        window = rgb_bytes[off : off + 64]
        if len(set(window)) > 8 and window in blob:
            return True
    return False


class Recording(httpx.AsyncBaseTransport):
    """An httpx transport that records every request body byte the owner sends."""

    def __init__(self) -> None:
        self.inner = httpx.AsyncHTTPTransport()
        self.sent: list[tuple[str, str, dict, bytearray]] = []

    async def handle_async_request(self, request):
        rec = bytearray()
        self.sent.append((request.method, str(request.url), dict(request.headers), rec))
        body = request.stream

        class Tee(httpx.AsyncByteStream):
            async def __aiter__(self):
                async for chunk in body:
                    rec.extend(chunk)
                    yield chunk

        request.stream = Tee()
        return await self.inner.handle_async_request(request)

    async def aclose(self):
        await self.inner.aclose()


def _chi2_uniform(values: np.ndarray, q: int, bins: int = 64) -> float:
    counts = np.bincount((values.astype(np.float64) / q * bins).astype(np.int64), minlength=bins)
    expected = values.size / bins
    return float(((counts - expected) ** 2 / expected).sum())


class RecordingTLS(Recording):
    def __init__(self, ca) -> None:
        super().__init__()
        self.inner = httpx.AsyncHTTPTransport(verify=ssl_context(ca))


def test_owner_sends_no_plaintext_and_no_label(cluster, honest, rgba, tmp_path):
    from sharecast.schemes.files import decode_volume

    rec = RecordingTLS(cluster.ca)
    label = "DOE^JANE MRN 0012345 head CT"
    res = publish(
        rgba,
        honest,
        key=cluster.owner_key,
        ca=cluster.ca,
        scheme="mpvr",
        label=label,
        manifest_path=tmp_path / "m.json",
        progress=False,
        transport=rec,
    )
    vid = res.manifest.volume_id
    assert len(vid) == 32 and int(vid, 16) >= 0  # random 128-bit id, not from a name
    puts = [r for r in rec.sent if r[0] == "PUT"]
    assert len(puts) == 5
    # the rest: each upload first asks how far an earlier one got (resumable), no body
    for m, url, headers, body in rec.sent:
        assert m in ("PUT", "GET") and (m == "PUT" or not bytes(body))
        assert "PRIVATE" not in str(headers) and "DOE" not in str(headers) + url
    rgb_bytes = rgba.rgb.tobytes()
    assert _contains_plaintext(rgb_bytes + b"x", rgb_bytes)  # the detector does detect
    q = res.manifest.params.q
    flat_rgb = rgba.rgb.reshape(-1).astype(np.float64)
    for _m, url, headers, body in puts:
        # the whole label (28 bytes) or its MRN: a 3-byte word like "DOE" turns up by
        # chance in megabytes of uniform share bytes (~15 % of runs at 2.6 MB)
        assert label.encode() not in bytes(body) and b"MRN 0012345" not in bytes(body)
        assert headers["authorization"].startswith("Sharecast-Ed25519 ")
        assert not _contains_plaintext(bytes(body), rgb_bytes), url
        sv = decode_volume(bytes(body))
        vals = sv.values.reshape(-1)
        assert vals.min() >= 0 and vals.max() < q
        # uniform over [0, q): chi-square with 63 degrees of freedom, p = 1e-6 at ~ 130
        assert _chi2_uniform(vals, q) < 130.0, url
        assert abs(np.corrcoef(vals.astype(np.float64), flat_rgb)[0, 1]) < 0.02
        assert (vals == rgba.rgb.reshape(-1)).mean() < 1e-3
    text = (tmp_path / "m.json").read_text()
    assert "PRIVATE" not in text and label in text  # the label stays in the owner's manifest
    # every datacenter lists the volume under the random id only
    vols = _owner_get(cluster, 0, "/v1/volumes").json()["volumes"]
    assert vid in [v["volume_id"] for v in vols] and "DOE" not in json.dumps(vols)
    # plaintext values (what k = 1 would send) fail the same uniformity test
    assert _chi2_uniform(rgba.rgb.reshape(-1), q) > 1e6


@pytest.mark.parametrize("scheme", SCHEMES)
def test_publish_then_view_over_tls(cluster, honest, rgba, scheme, tmp_path):
    res = publish(
        rgba,
        honest,
        key=cluster.owner_key,
        ca=cluster.ca,
        scheme=scheme,
        manifest_path=tmp_path / "m.json",
        progress=False,
    )
    assert all(u.startswith("https://") for u in res.manifest.urls)
    cam = _cam(rgba)
    plain = render(rgba, cam, tau=res.manifest.params.tau)
    with _client(cluster, tmp_path / "m.json") as c:
        v = c.view(cam)
    assert v.verified and v.answered == (1, 2, 3, 4, 5)
    diff = np.abs(v.rgb.astype(int) - plain.rgb.astype(int))
    np.testing.assert_allclose(v.alpha, np.floor(plain.alpha * 255 + 0.5) / 255)
    if scheme == "mpvr":  # an independent sharing recovers the very same image
        local = [render_share(sv, cam) for sv in _shares(rgba, "mpvr", "x")]
        np.testing.assert_array_equal(v.rgb, recover(local).rgb)
        assert diff.max() <= 1
    else:  # lossless up to the floor of values within a rounding of an integer
        assert diff.max() <= 1 and (diff == 0).mean() > 0.97


@pytest.mark.parametrize("scheme, b_bits, kk", [("mpvr", 42, 3), ("msss", 64, 3), ("rss", 23, 4)])
def test_wire_bytes_per_frame_match_paper_formula(cluster, honest, rgba, scheme, b_bits, kk):
    shares = _shares(rgba, scheme, f"size-{scheme}")
    p = shares[0].params
    assert p.image_value_bits == b_bits and p.k == kk
    m = _publish(cluster, shares, honest)
    w = h = 64
    cam = _cam(rgba, w)
    with _client(cluster, m) as c:
        fast = c.view(cam, mode="fast")
        ver = c.view(cam, mode="verify")
    ch = 1 if scheme == "rss" else 3
    bits = ch * b_bits * kk + 8  # 3bk + 8 (SR-MPVR, SR-MSSS), 4b + 8 (SR-RSS, k = 4)
    formula = bits * w * h / 8
    header_allowance = 256 * kk  # header + BLAKE2b trailer per image, < 256 bytes each
    assert formula <= fast.bytes_received <= formula * 1.02 + header_allowance
    assert abs(fast.bits_per_pixel - bits) <= 0.02 * bits + 8 * header_allowance / (w * h)
    vbits = (ch * b_bits + 8) * 5  # verify: all n, each with its opacity (compared)
    assert vbits * w * h / 8 <= ver.bytes_received <= vbits * w * h / 8 * 1.02 + 256 * 5


@pytest.mark.parametrize("scheme", SCHEMES)
def test_tampering_datacenter(cluster, rgba, scheme):
    eps = cluster.endpoints
    urls = [eps[0], eps[5], *eps[2:5]]  # share 2 -> the adversary
    shares = _shares(rgba, scheme, f"tamper-{scheme}")
    m = _publish(cluster, shares, urls)
    cam = _cam(rgba)
    honest_ref = recover([render_share(sv, cam) for sv in shares])
    with _client(cluster, m) as c:
        v = c.view(cam, mode="verify")  # the coalition-safe default: (3, 5) only detects
        assert v.tampered and v.guarantee.level == "detected"
        assert set(v.tampering) <= {2}  # only where its values left the range (issue 22)
        assert not v.verified and not v.corrected
        assert "tamper" in v.summary().lower() or "TAMPERING" in v.summary()
        v = c.view(cam, mode="verify", correct=1)  # the explicit assumption: one is faulty
        if scheme == "mpvr":  # (3, 5): corrected and named
            assert v.tampering == (2,) and v.recovery.corrected and not v.verified
            assert v.guarantee.assumed and "assumption" in v.summary()
            assert [r.x for r in v.reports if r.tampering] == [2]
            np.testing.assert_array_equal(v.rgb, honest_ref.rgb)
        elif scheme == "msss":  # m = 5 >= k + 2: the wrong share is named and left out
            assert v.tampering == (2,) and v.recovery.corrected
        else:  # (3, 4, 5): detected, not attributable (nothing to correct with)
            assert not v.verified and set(v.tampering) <= {2} and v.guarantee.level == "detected"


@pytest.mark.parametrize("scheme", ["mpvr", "msss"])
def test_coordinated_forgery_is_detected_through_the_network(cluster, rgba, scheme):
    """Issue 9.3: datacenters 2 and 4 of a (3, 5) sharing collude (``--tamper collude``:
    shares 1–4 lie on P + c(x − 1)(x − 3)).  The default never says verified or corrected;
    the old radius ⌊(r − k)/2⌋ = 1, now only as an explicit assumption, is fooled and
    blames the honest datacenter 5 — which is why it is not the default."""
    eps = cluster.endpoints
    urls = [eps[0], eps[6], eps[2], eps[7], eps[4]]
    shares = _shares(rgba, scheme, f"collude-{scheme}")
    m = _publish(cluster, shares, urls)
    cam = _cam(rgba)
    honest_ref = recover([render_share(sv, cam) for sv in shares])
    with _client(cluster, m) as c:
        v = c.view(cam, mode="verify")
        assert v.guarantee.level == "detected" and not v.verified and not v.corrected
        # SR-MSSS: where the shift makes a share negative, its colluder is proven and named
        assert set(v.tampering) <= {2, 4} and v.guarantee.detects == 2
        assert scheme == "msss" or v.tampering == ()
        fooled = c.view(cam, mode="verify", correct=1)
        assert fooled.guarantee.assumed and not fooled.verified
        if scheme == "mpvr":
            assert fooled.tampering == (5,)  # the honest one
            assert "could have made a wrong image look corrected" in fooled.summary()
        else:  # the shift leaves [0, S_x] where shares are small: detected even so
            assert fooled.guarantee.level == "detected" and set(fooled.tampering) <= {2, 4, 5}
        four = [im for im in v.images if im.x != 5]  # without share 5 the forgery is whole
    sub = recover(four)
    if scheme == "msss":  # the shift left [0, S_x] where shares are small: caught even so
        assert sub.guarantee.level == "detected" and set(sub.named) <= {2, 4}
        return
    assert sub.verified and int(np.abs(sub.rgb.astype(int) - honest_ref.rgb.astype(int)).max())
    assert sub.guarantee.detects == 1 and "could go undetected" in sub.summary()


@pytest.mark.parametrize("scheme", ["mpvr", "msss"])
def test_n6_corrects_one_and_detects_two_colluders(cluster, rgba, scheme):
    """(3, 6): the safe radius is 6 − 6 + 1 = 1: one tamperer is corrected and named, two
    colluders are detected (1 + 2 = 3 = r − k), never corrected."""
    eps = cluster.endpoints
    p = default_params(scheme, 3, 6)
    cam = _cam(rgba)
    one = share_volume(rgba, p, volume_id=f"n6-one-{scheme}")
    ref = recover([render_share(sv, cam) for sv in one])
    m1 = _publish(cluster, one, [eps[0], eps[1], eps[2], eps[5], eps[4], eps[3]])
    two = share_volume(rgba, p, volume_id=f"n6-two-{scheme}")
    m2 = _publish(cluster, two, [eps[0], eps[6], eps[2], eps[7], eps[4], eps[1]])
    with _client(cluster, m1) as c:
        v = c.view(cam, mode="verify")
    assert v.guarantee.level == "corrected" and v.tampering == (4,) and not v.guarantee.assumed
    assert v.guarantee.t == 1 and v.guarantee.coalition_safe
    np.testing.assert_array_equal(v.rgb, ref.rgb)
    with _client(cluster, m2) as c:
        v = c.view(cam, mode="verify")
    assert v.guarantee.level == "detected" and not v.corrected
    assert set(v.tampering) <= {2, 4}  # a colluder, where its shift left the range (SR-MSSS)


def _signed(cluster, i, method, path, body=b"", key=None, dc=None):
    """A signed request to datacenter i (0-based) over the cluster's TLS."""
    p = cluster[i]
    url = f"{p.url}{path}"
    h = Signer(key or cluster.client_key).headers(
        method, url, dc or p.id, hashlib.sha256(body).digest()
    )
    if body:
        h["Content-Type"] = "application/json"
    with httpx.Client(verify=ssl_context(cluster.ca), timeout=60) as c:
        return c.request(method, url, content=body, headers=h)


def _owner_get(cluster, i, path):
    return _signed(cluster, i, "GET", path, key=cluster.owner_key)


def _raw_render(cluster, i, rgba, vid):
    body = {"camera": _cam(rgba).to_dict(), "nonce": "00ff" * 4, "view_id": "same"}
    r = _signed(cluster, i, "POST", f"/v1/volumes/{vid}/render", json.dumps(body).encode())
    assert r.status_code == 200, r.text
    return r.content


def _start_partial_upload(cluster, i, data: bytes) -> socket.socket:
    p = cluster[i]
    url = f"{p.url}/v1/volumes/partial"
    h = Signer(cluster.owner_key).headers("PUT", url, p.id, hashlib.sha256(data).digest())
    raw = socket.create_connection(("127.0.0.1", p.port), timeout=10)
    s = ssl_context(cluster.ca).wrap_socket(raw, server_hostname="127.0.0.1")
    s.sendall(
        (
            f"PUT /v1/volumes/partial HTTP/1.1\r\nHost: 127.0.0.1\r\n"
            f"Authorization: {h['Authorization']}\r\nContent-Digest: {h['Content-Digest']}\r\n"
            f"Content-Length: {len(data)}\r\n\r\n"
        ).encode()
    )
    s.sendall(data[: len(data) // 2])
    return s


def test_kill_mid_run_then_restart_byte_identical(cluster, honest, rgba):
    from sharecast.schemes.files import encode_volume

    shares = _shares(rgba, "mpvr", "kr")
    m = _publish(cluster, shares, honest)
    before = _raw_render(cluster, 2, rgba, "kr")
    ref = recover([render_share(sv, _cam(rgba)) for sv in shares]).rgb
    dc3 = cluster[2]
    partial = share_volume(
        classify(shepp_logan_phantom(48), "colour-coded"),
        default_params("mpvr"),
        volume_id="partial",
    )[2]
    sock = None
    try:
        with _client(cluster, m, timeout=20) as c:
            for frame in range(5):
                if frame == 2:  # crash datacenter 3 in the middle of an upload
                    sock = _start_partial_upload(cluster, 2, encode_volume(partial))
                    deadline = time.monotonic() + 10
                    while not list((dc3.store / "tmp").iterdir()):  # the upload is underway
                        assert time.monotonic() < deadline, "upload never reached tmp/"
                        time.sleep(0.02)
                    time.sleep(0.2)
                    dc3.kill()
                for mode in ("verify", "fast"):
                    v = c.view(_cam(rgba), mode=mode)
                    np.testing.assert_array_equal(v.rgb, ref)
                    if frame >= 2:
                        assert 3 not in v.answered
                        if mode == "verify":
                            assert set(v.errored) == {3} and v.verified
                        else:
                            assert len(v.answered) == 3
    finally:
        if sock is not None:
            sock.close()
        dc3.restart(timeout=120)
    after = _raw_render(cluster, 2, rgba, "kr")
    assert after == before  # the same stored volume renders byte-identical share images
    vols = _owner_get(cluster, 2, "/v1/volumes").json()["volumes"]
    assert "partial" not in [v["volume_id"] for v in vols] and "kr" in [
        v["volume_id"] for v in vols
    ]
    assert not list((dc3.store / "tmp").iterdir())
    with _client(cluster, m) as c:
        assert c.view(_cam(rgba)).answered == (1, 2, 3, 4, 5)


class _Silent:
    """A TCP listener that accepts connections and never answers (a hung datacenter)."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}"
        self.conns: list[socket.socket] = []
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        self.sock.settimeout(0.2)
        while not self.stop:
            try:
                self.conns.append(self.sock.accept()[0])
            except OSError:
                continue

    def close(self) -> None:
        self.stop = True
        self.thread.join(5)
        for c in self.conns:
            c.close()
        self.sock.close()


def _dead_url() -> str:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    return f"http://127.0.0.1:{port}"


def test_unreachable_hung_and_too_few(cluster, honest, rgba):
    shares = _shares(rgba, "mpvr", "avail")
    m = _publish(cluster, shares, honest)
    hung = _Silent()
    try:
        m1 = _remap(cluster, m, {1: _dead_url(), 2: hung.url})  # 1 refused, 2 hangs
        cam = _cam(rgba)
        ref = recover([render_share(sv, cam) for sv in shares]).rgb
        with _client(cluster, m1, timeout=1.5) as c:
            f = c.view(cam, mode="fast")  # hedged to shares 3, 4, 5
            assert f.answered == (3, 4, 5)
            assert set(f.errored) == {1} and f.timed_out == (2,)
            np.testing.assert_array_equal(f.rgb, ref)
            v = c.view(cam, mode="verify")
            assert v.answered == (3, 4, 5) and v.timed_out == (2,) and not v.verified
        m2 = _remap(cluster, m, {1: _dead_url(), 2: hung.url, 3: _dead_url()})
        with _client(cluster, m2, timeout=1.0) as c:
            for mode in ("fast", "verify"):
                with pytest.raises(NotEnoughShares, match="k = 3") as ei:
                    c.view(cam, mode=mode)
                st = {r.x: r.status for r in ei.value.reports}
                assert st[1] == "error" and st[2] == "timeout" and st[4] == "ok"
    finally:
        hung.close()


def test_keys_end_to_end(cluster, honest, rgba):
    shares = _shares(rgba, "rss", "tok")
    with pytest.raises(UploadError, match="403"):  # a client key cannot upload
        upload_shares(shares, honest, cluster.client_key, ca=cluster.ca)
    with pytest.raises(UploadError, match="401"):
        upload_shares(shares, honest, PrivateKey.generate(), ca=cluster.ca)
    m = _publish(cluster, shares, honest)
    for key, code in ((cluster.owner_key, "403"), (PrivateKey.generate(), "401")):
        with _client(cluster, m, key=key) as c, pytest.raises(NotEnoughShares, match=code):
            c.view(_cam(rgba), mode="verify")


def test_every_endpoint_refuses_another_datacenters_request_and_replays(cluster, rgba):
    """A request captured at datacenter 1 (signed for dc1) is refused by datacenter 2, and a
    request datacenter 1 accepted is refused when replayed there."""
    shares = _shares(rgba, "mpvr", "cross")
    _publish(cluster, shares, cluster.endpoints[:5])
    body = json.dumps({"camera": _cam(rgba, 16).to_dict()}).encode()
    cases = [
        ("GET", "/v1/volumes", cluster.owner_key, b""),
        ("GET", "/v1/volumes/cross", cluster.owner_key, b""),
        ("DELETE", "/v1/volumes/nope", cluster.owner_key, b""),
        ("PUT", "/v1/volumes/cross2", cluster.owner_key, b"SHCAST" + bytes(64)),
        ("POST", "/v1/volumes/cross/render", cluster.client_key, body),
    ]
    ctx = ssl_context(cluster.ca)
    with httpx.Client(verify=ctx, timeout=60) as http:
        for method, path, key, content in cases:
            a, b = cluster[0], cluster[1]
            h = Signer(key).headers(
                method, f"{a.url}{path}", a.id, hashlib.sha256(content).digest()
            )
            if content == body:
                h["Content-Type"] = "application/json"
            r = http.request(method, f"{b.url}{path}", content=content, headers=h)
            assert r.status_code == 401 and "addressed to datacenter 'dc1'" in r.text, path
            first = http.request(method, f"{a.url}{path}", content=content, headers=h)
            assert first.status_code not in (401, 403), (path, first.text)
            again = http.request(method, f"{a.url}{path}", content=content, headers=h)
            assert again.status_code == 401 and "replayed" in again.text, path


def test_refused_request_is_one_log_line_without_traceback(cluster):
    p = cluster[3]
    before = p.log_path.read_bytes()
    with httpx.Client(verify=ssl_context(cluster.ca), timeout=30) as http:
        r = http.get(f"{p.url}/v1/volumes")  # unsigned
        assert r.status_code == 401
        r = http.get(f"{p.url}/v1/volumes", headers={"Authorization": "Bearer " + "a" * 16})
        assert r.status_code == 401
        assert http.get(f"{p.url}/v1/health").status_code == 200  # same connection, still fine
    deadline = time.monotonic() + 10
    while True:
        new = p.log_path.read_bytes()[len(before) :].decode(errors="replace")
        lines = [ln for ln in new.splitlines() if ln.strip()]
        if len(lines) >= 2 or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    time.sleep(0.3)
    new = p.log_path.read_bytes()[len(before) :].decode(errors="replace")
    lines = [ln for ln in new.splitlines() if ln.strip()]
    assert len(lines) == 2, lines  # one line per refused request
    assert all("WARNING" in ln and "401" in ln for ln in lines), lines
    assert "Traceback" not in new and "a" * 16 not in new


def test_datacenter_serving_another_volume_is_left_out(cluster, honest, rgba):
    """Datacenter 3 holds a share of a different sharing under the same id (as a forged or
    stale upload would): its answers name another volume digest, and the client reports it
    and leaves it out."""
    shares = _shares(rgba, "mpvr", "swap")
    m = _publish(cluster, shares, honest)
    other = _shares(rgba, "mpvr", "swap")  # another sharing of the same volume
    upload_shares([other[2]], [honest[2]], cluster.owner_key, ca=cluster.ca, replace=True)
    with _client(cluster, m) as c:
        v = c.view(_cam(rgba))
    st = {r.x: (r.status, r.detail) for r in v.reports}
    assert st[3][0] == "wrong volume" and "different volume" in st[3][1]
    assert 3 not in v.answered and v.answered == (1, 2, 4, 5)
    np.testing.assert_array_equal(
        v.rgb, recover([render_share(sv, _cam(rgba)) for sv in shares]).rgb
    )


def test_client_refuses_unsigned_or_altered_manifest_and_plain_http(
    cluster, honest, rgba, tmp_path
):
    shares = _shares(rgba, "mpvr", "sig")
    m = _publish(cluster, shares, honest)
    d = m.to_dict()
    d["manifest"]["params"]["k"] = 2
    (tmp_path / "alt.json").write_text(json.dumps(d))
    with pytest.raises(ManifestError, match="altered"):
        _client(cluster, tmp_path / "alt.json")
    d = m.to_dict()
    d.pop("signature")
    (tmp_path / "uns.json").write_text(json.dumps(d))
    with pytest.raises(ManifestError, match="not signed"):
        _client(cluster, tmp_path / "uns.json")
    with pytest.raises(ManifestError, match="not by the owner key"):
        _client(cluster, m, owner_key=PrivateKey.generate().public)
    far = _remap(cluster, m, {1: "http://192.0.2.1:8700"})
    with pytest.raises(ConfigError, match="insecure-http"):
        _client(cluster, far)
    with pytest.raises(ConfigError, match="insecure-http"):
        publish(rgba, ["x=http://192.0.2.1:1"], key=cluster.owner_key, progress=False)


def test_cli_keys_publish_view_volumes(cluster, honest, tmp_path, monkeypatch, capsys):
    k = cluster.keys
    monkeypatch.setenv("SHARECAST_OWNER_KEY", str(k.owner_key_file))
    monkeypatch.setenv("SHARECAST_CLIENT_KEY", str(k.client_key_file))
    man = tmp_path / "cli.manifest.json"
    args = [
        "publish",
        "--phantom-size",
        "24",
        "--scheme",
        "msss",
        "--quiet",
        "--label",
        "cli phantom",
        "--manifest",
        str(man),
        "--ca",
        str(cluster.ca),
    ]
    for e in honest:
        args += ["--datacenter", e]
    assert main(args) == 0
    vid = json.loads(man.read_text())["manifest"]["volume_id"]
    assert len(vid) == 32 and "PRIVATE" not in man.read_text()
    out = tmp_path / "view.png"
    view = [
        "view",
        "--manifest",
        str(man),
        "--owner-key",
        str(k.owner_pub),
        "--ca",
        str(cluster.ca),
    ]
    assert main([*view, "--size", "40", "-o", str(out), "--mode", "fast", "--azimuth", "60"]) == 0
    assert out.stat().st_size > 100
    assert main(["volumes", "--datacenter", honest[0], "--ca", str(cluster.ca)]) == 0
    text = capsys.readouterr().out
    assert vid in text and "share 1 of msss" in text
    capsys.readouterr()
    assert (
        main(
            [
                "view",
                "--manifest",
                str(tmp_path / "missing.json"),
                "--owner-key",
                str(k.owner_pub),
                "-o",
                str(out),
            ]
        )
        == 2
    )
    capsys.readouterr()
    for bad in (["--fov", "0"], ["--zoom", "0"], ["--step", "-1"], ["--fov", "nan"]):
        out.unlink(missing_ok=True)
        try:  # refused by argparse (SystemExit 2) or by the command (return 2)
            code = main([*view, "-o", str(out), *bad])
        except SystemExit as exc:
            code = exc.code
        assert code == 2, bad
        err = capsys.readouterr().err
        # one error line naming the option (argparse puts its usage line before it)
        assert "Traceback" not in err and bad[0] in err.strip().splitlines()[-1], err
        assert not out.exists()
    with pytest.raises(SystemExit):
        main([*view, "--timeout", "0"])  # argparse refuses it (usage, exit 2)
    # no CA given: the throwaway CA is not in the system trust store, so TLS is refused
    monkeypatch.delenv("SHARECAST_CLIENT_KEY")
    assert main(["view", "--manifest", str(man), "--owner-key", str(k.owner_pub)]) == 2
    assert "SHARECAST_CLIENT_KEY" in capsys.readouterr().err


def test_cli_fast_mode_hedges_past_a_hung_datacenter(cluster, honest, rgba, tmp_path, capsys):
    shares = _shares(rgba, "mpvr", "hedge")
    m = _publish(cluster, shares, honest)
    hung = _Silent()
    try:
        _remap(cluster, m, {1: hung.url}).save(tmp_path / "m.json")
        k = cluster.keys
        args = [
            "view",
            "--manifest",
            str(tmp_path / "m.json"),
            "--owner-key",
            str(k.owner_pub),
            "--key",
            str(k.client_key_file),
            "--ca",
            str(cluster.ca),
            "--mode",
            "fast",
            "--timeout",
            "60",
            "--hedge-after",
            "0.3",
            "--size",
            "24",
            "-o",
            str(tmp_path / "v.png"),
        ]
        assert main(args) == 0
        out = capsys.readouterr().out
        line = next(ln for ln in out.splitlines() if ln.strip().startswith("share 1"))
        assert "cancelled" in line  # not waited for: the hedge asked share 4 instead
    finally:
        hung.close()


def test_share_image_from_datacenter_is_the_wire_format(cluster, honest, rgba):
    shares = _shares(rgba, "msss", "wire")
    _publish(cluster, shares, honest)
    data = _raw_render(cluster, 0, rgba, "wire")
    assert data[:6] == b"SHCAST"
    im, h = decode_image(data)
    assert h.nonce == bytes.fromhex("00ff" * 4) and im.view_id == "same"
    np.testing.assert_array_equal(im.values, render_share(shares[0], _cam(rgba)).values)


def test_cli_publish_replace_with_the_random_id_of_its_manifest(
    cluster, honest, tmp_path, monkeypatch, capsys
):
    """Issue 22 point 5: ids are random only, and --replace still works with one (the id an
    earlier publish's manifest holds); the label stays in the manifest."""
    k = cluster.keys
    monkeypatch.setenv("SHARECAST_OWNER_KEY", str(k.owner_key_file))
    man = tmp_path / "r.manifest.json"
    args = [
        "publish",
        "--phantom-size",
        "16",
        "--scheme",
        "mpvr",
        "--quiet",
        "--ca",
        str(cluster.ca),
    ]
    args += ["--label", "DOE_JOHN_MRN0012345", "--manifest", str(man)]
    for e in honest:
        args += ["--datacenter", e]
    assert main(args) == 0
    first = json.loads(man.read_text())["manifest"]
    vid = first["volume_id"]
    assert main([*args, "--replace", "--volume-id", vid]) == 0
    again = json.loads(man.read_text())["manifest"]
    assert again["volume_id"] == vid and again["sharing_nonce"] != first["sharing_nonce"]
    assert "DOE_JOHN" in man.read_text()  # the label: in the owner's signed manifest only
    capsys.readouterr()
    assert main(["volumes", "--datacenter", honest[0], "--ca", str(cluster.ca)]) == 0
    listing = capsys.readouterr().out
    assert vid in listing and "DOE" not in listing
