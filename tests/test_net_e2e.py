"""The whole chain against real ``sharecast datacenter`` processes on loopback ports.

One module-wide cluster: datacenters 1..5 honest, datacenter 6 a TEST/DEMO ADVERSARY
(``--tamper shift``) that stands in for share 2 in the tampering tests. Every wait is
bounded; the processes are stopped (SIGTERM, then SIGKILL) in the fixture's finally.
"""

from __future__ import annotations

import socket
import threading
import time

import httpx
import numpy as np
import pytest

from sharecast.classify import classify
from sharecast.cli import main
from sharecast.net import (
    Client,
    NotEnoughShares,
    Tokens,
    UploadError,
    manifest_for,
    publish,
    start_datacenters,
    upload_shares,
)
from sharecast.net.wireio import decode_image
from sharecast.render import orbit, render
from sharecast.schemes import default_params, recover, render_share, share_volume
from sharecast.volume import shepp_logan_phantom

SCHEMES = ["mpvr", "msss", "rss"]


@pytest.fixture(scope="module")
def tokens():
    return Tokens.generate()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, tokens):
    dcs = start_datacenters(
        6,
        tmp_path_factory.mktemp("dcs"),
        tokens,
        tamper={6: "shift"},
        extra_args=["--log-level", "warning"],
        timeout=180,
    )
    try:
        yield dcs
    finally:
        dcs.stop()


@pytest.fixture(scope="module")
def honest(cluster):
    return cluster.urls[:5]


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
def test_view_equals_in_process(cluster, honest, tokens, rgba, scheme):
    shares = _shares(rgba, scheme, f"eq-{scheme}")
    upload_shares(shares, honest, tokens.owner)
    cam = _cam(rgba)
    local = [render_share(sv, cam) for sv in shares]
    with Client(manifest_for(shares, honest), token=tokens.client) as c:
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


def test_owner_sends_no_plaintext(cluster, honest, tokens, rgba, tmp_path):
    from sharecast.schemes.files import decode_volume

    rec = Recording()
    res = publish(
        rgba,
        honest,
        owner_token=tokens.owner,
        scheme="mpvr",
        volume_id="secret",
        manifest_path=tmp_path / "m.json",
        progress=False,
        transport=rec,
    )
    assert len(rec.sent) == 5 and all(m == "PUT" for m, *_ in rec.sent)
    rgb_bytes = rgba.rgb.tobytes()
    assert _contains_plaintext(rgb_bytes + b"x", rgb_bytes)  # the detector does detect
    q = res.manifest.params.q
    flat_rgb = rgba.rgb.reshape(-1).astype(np.float64)
    for _m, url, headers, body in rec.sent:
        assert tokens.client not in str(headers)
        assert not _contains_plaintext(bytes(body), rgb_bytes), url
        sv = decode_volume(bytes(body))
        vals = sv.values.reshape(-1)
        assert vals.min() >= 0 and vals.max() < q
        # uniform over [0, q): chi-square with 63 degrees of freedom, p = 1e-6 at ~ 130
        assert _chi2_uniform(vals, q) < 130.0, url
        assert abs(np.corrcoef(vals.astype(np.float64), flat_rgb)[0, 1]) < 0.02
        assert (vals == rgba.rgb.reshape(-1)).mean() < 1e-3
    text = (tmp_path / "m.json").read_text()
    assert tokens.client not in text and tokens.owner not in text and "token" not in text
    # plaintext values (what k = 1 would send) fail the same uniformity test
    assert _chi2_uniform(rgba.rgb.reshape(-1), q) > 1e6


@pytest.mark.parametrize("scheme", SCHEMES)
def test_publish_then_view(cluster, honest, tokens, rgba, scheme, tmp_path):
    res = publish(
        rgba,
        honest,
        owner_token=tokens.owner,
        scheme=scheme,
        volume_id=f"pub-{scheme}",
        manifest_path=tmp_path / "m.json",
        progress=False,
    )
    cam = _cam(rgba)
    plain = render(rgba, cam, tau=res.manifest.params.tau)
    with Client(tmp_path / "m.json", token=tokens.client) as c:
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
def test_wire_bytes_per_frame_match_paper_formula(
    cluster, honest, tokens, rgba, scheme, b_bits, kk
):
    shares = _shares(rgba, scheme, f"size-{scheme}")
    p = shares[0].params
    assert p.image_value_bits == b_bits and p.k == kk
    upload_shares(shares, honest, tokens.owner)
    w = h = 64
    cam = _cam(rgba, w)
    with Client(manifest_for(shares, honest), token=tokens.client) as c:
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
def test_tampering_datacenter(cluster, tokens, rgba, scheme):
    urls = [cluster.urls[0], cluster.urls[5], *cluster.urls[2:5]]  # share 2 -> the adversary
    shares = _shares(rgba, scheme, f"tamper-{scheme}")
    upload_shares(shares, urls, tokens.owner)
    cam = _cam(rgba)
    honest_ref = recover([render_share(sv, cam) for sv in shares])
    with Client(manifest_for(shares, urls), token=tokens.client) as c:
        v = c.view(cam, mode="verify")
        assert v.tampered
        if scheme == "mpvr":  # (3, 5): corrected and named
            assert v.tampering == (2,) and v.verified and v.recovery.corrected
            assert [r.x for r in v.reports if r.tampering] == [2]
            np.testing.assert_array_equal(v.rgb, honest_ref.rgb)
        elif scheme == "msss":  # m = 5 >= k + 2: the wrong share is named and left out
            assert v.tampering == (2,)
        else:  # (3, 4, 5): detected, not attributable
            assert not v.verified and v.tampering == ()
        assert "tamper" in v.summary().lower() or "TAMPERING" in v.summary()


def _raw_render(url, tokens, rgba, vid):
    body = {"camera": _cam(rgba).to_dict(), "nonce": "00ff" * 4, "view_id": "same"}
    r = httpx.post(
        f"{url}/v1/volumes/{vid}/render",
        json=body,
        timeout=60,
        headers={"Authorization": f"Bearer {tokens.client}"},
    )
    assert r.status_code == 200, r.text
    return r.content


def _start_partial_upload(url: str, token: str, data: bytes) -> socket.socket:
    host, port = url.removeprefix("http://").split(":")
    s = socket.create_connection((host, int(port)), timeout=10)
    s.sendall(
        (
            f"PUT /v1/volumes/partial HTTP/1.1\r\nHost: {host}\r\n"
            f"Authorization: Bearer {token}\r\nContent-Length: {len(data)}\r\n\r\n"
        ).encode()
    )
    s.sendall(data[: len(data) // 2])
    return s


def test_kill_mid_run_then_restart_byte_identical(cluster, honest, tokens, rgba):
    from sharecast.schemes.files import encode_volume

    shares = _shares(rgba, "mpvr", "kr")
    upload_shares(shares, honest, tokens.owner)
    before = _raw_render(honest[2], tokens, rgba, "kr")
    ref = recover([render_share(sv, _cam(rgba)) for sv in shares]).rgb
    dc3 = cluster[2]
    partial = share_volume(
        classify(shepp_logan_phantom(48), "colour-coded"),
        default_params("mpvr"),
        volume_id="partial",
    )[2]
    sock = None
    try:
        with Client(manifest_for(shares, honest), token=tokens.client, timeout=20) as c:
            for frame in range(5):
                if frame == 2:  # crash datacenter 3 in the middle of an upload
                    sock = _start_partial_upload(dc3.url, tokens.owner, encode_volume(partial))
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
    after = _raw_render(dc3.url, tokens, rgba, "kr")
    assert after == before  # the same stored volume renders byte-identical share images
    vols = httpx.get(
        f"{dc3.url}/v1/volumes", timeout=30, headers={"Authorization": f"Bearer {tokens.owner}"}
    ).json()["volumes"]
    assert "partial" not in [v["volume_id"] for v in vols] and "kr" in [
        v["volume_id"] for v in vols
    ]
    assert not list((dc3.store / "tmp").iterdir())
    with Client(manifest_for(shares, honest), token=tokens.client) as c:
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


def test_unreachable_hung_and_too_few(cluster, honest, tokens, rgba):
    shares = _shares(rgba, "mpvr", "avail")
    upload_shares(shares, honest, tokens.owner)
    hung = _Silent()
    try:
        urls = [_dead_url(), hung.url, *honest[2:]]  # share 1 refused, share 2 hangs
        cam = _cam(rgba)
        ref = recover([render_share(sv, cam) for sv in shares]).rgb
        with Client(manifest_for(shares, urls), token=tokens.client, timeout=1.5) as c:
            f = c.view(cam, mode="fast")  # hedged to shares 3, 4, 5
            assert f.answered == (3, 4, 5)
            assert set(f.errored) == {1} and f.timed_out == (2,)
            np.testing.assert_array_equal(f.rgb, ref)
            v = c.view(cam, mode="verify")
            assert v.answered == (3, 4, 5) and v.timed_out == (2,) and not v.verified
        urls = [_dead_url(), hung.url, _dead_url(), *honest[3:]]
        with Client(manifest_for(shares, urls), token=tokens.client, timeout=1.0) as c:
            for mode in ("fast", "verify"):
                with pytest.raises(NotEnoughShares, match="k = 3") as ei:
                    c.view(cam, mode=mode)
                st = {r.x: r.status for r in ei.value.reports}
                assert st[1] == "error" and st[2] == "timeout" and st[4] == "ok"
    finally:
        hung.close()


def test_tokens_end_to_end(cluster, honest, tokens, rgba):
    shares = _shares(rgba, "rss", "tok")
    with pytest.raises(UploadError, match="403"):
        upload_shares(shares, honest, tokens.client)  # the client token cannot upload
    with pytest.raises(UploadError, match="401"):
        upload_shares(shares, honest, Tokens.generate().owner)
    upload_shares(shares, honest, tokens.owner)
    m = manifest_for(shares, honest)
    for tok, code in ((tokens.owner, "403"), (Tokens.generate().client, "401")):
        with Client(m, token=tok) as c, pytest.raises(NotEnoughShares, match=code):
            c.view(_cam(rgba), mode="verify")


def test_cli_publish_view_volumes(cluster, honest, tokens, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SHARECAST_OWNER_TOKEN", tokens.owner)
    monkeypatch.setenv("SHARECAST_CLIENT_TOKEN", tokens.client)
    man = tmp_path / "cli.manifest.json"
    args = [
        "publish",
        "--phantom-size",
        "24",
        "--scheme",
        "msss",
        "--quiet",
        "--volume-id",
        "cli",
        "--manifest",
        str(man),
    ]
    for u in honest:
        args += ["--datacenter", u]
    assert main(args) == 0
    assert "token" not in man.read_text()
    out = tmp_path / "view.png"
    assert (
        main(
            [
                "view",
                "--manifest",
                str(man),
                "--size",
                "40",
                "-o",
                str(out),
                "--mode",
                "fast",
                "--azimuth",
                "60",
            ]
        )
        == 0
    )
    assert out.stat().st_size > 100
    assert main(["volumes", "--datacenter", honest[0]]) == 0
    text = capsys.readouterr().out
    assert "cli" in text and "share 1 of msss" in text
    assert main(["view", "--manifest", str(tmp_path / "missing.json"), "-o", str(out)]) == 2


def test_share_image_from_datacenter_is_the_wire_format(cluster, honest, tokens, rgba):
    shares = _shares(rgba, "msss", "wire")
    upload_shares(shares, honest, tokens.owner)
    data = _raw_render(honest[0], tokens, rgba, "wire")
    assert data[:6] == b"SHCAST"
    im, h = decode_image(data)
    assert h.nonce == bytes.fromhex("00ff" * 4) and im.view_id == "same"
    np.testing.assert_array_equal(im.values, render_share(shares[0], _cam(rgba)).values)
