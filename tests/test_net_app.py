"""The datacenter API on a real uvicorn server on loopback (in a thread of the test process).

Tokens on every endpoint, a table of malformed requests (each answers its 4xx with a JSON
``detail`` string, and the server still answers afterwards), uploads refused from their
header, interrupted uploads leaving nothing visible, and the bounded render queue.
"""

from __future__ import annotations

import asyncio
import base64
import hashlib
import socket
import struct
import threading
import time
import zlib
from dataclasses import replace

import httpx
import numpy as np
import pytest
import uvicorn

from sharecast import wire
from sharecast.classify import classify
from sharecast.net import Datacenter, Limits, Tokens
from sharecast.net.app import create_app
from sharecast.net.server import bind_socket
from sharecast.net.wireio import MEDIA_TYPE, decode_image
from sharecast.render import orbit
from sharecast.schemes import default_params, render_share, share_volume
from sharecast.schemes.files import encode_volume
from sharecast.volume import shepp_logan_phantom

LIMITS = Limits(
    max_upload_bytes=2 << 20,
    max_image=400,
    max_samples=4000,
    max_pending_renders=2,
    queue_wait_s=20.0,
)


class ThreadServer:
    """uvicorn serving a Datacenter in a daemon thread, on a free loopback port."""

    def __init__(self, store, tokens: Tokens, limits: Limits = LIMITS) -> None:
        self.dc = Datacenter(store, limits=limits, fsync=False)
        self.sock = bind_socket("127.0.0.1", 0)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}"
        cfg = uvicorn.Config(
            create_app(self.dc, tokens), log_level="warning", timeout_graceful_shutdown=2
        )
        self.server = uvicorn.Server(cfg)
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True
        )
        self.thread.start()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.url}/v1/health", timeout=2).json().get("ready"):
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        self.stop()
        raise RuntimeError("in-thread datacenter did not become ready")

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(15)
        self.sock.close()


@pytest.fixture(scope="module")
def tokens():
    return Tokens.generate()


@pytest.fixture(scope="module")
def rgba():
    return classify(shepp_logan_phantom(24), "colour-coded")


@pytest.fixture(scope="module")
def shares(rgba):
    return share_volume(rgba, default_params("mpvr"), volume_id="ph")


@pytest.fixture(scope="module")
def server(tmp_path_factory, tokens, shares):
    s = ThreadServer(tmp_path_factory.mktemp("dc"), tokens)
    try:
        r = httpx.put(
            f"{s.url}/v1/volumes/ph",
            content=encode_volume(shares[1]),
            headers={"Authorization": f"Bearer {tokens.owner}"},
            timeout=30,
        )
        assert r.status_code == 201, r.text
        yield s
    finally:
        s.stop()


def _cam(rgba, size=32, **kw):
    return orbit(
        rgba.alpha.shape,
        rgba.spacing,
        rgba.origin,
        azimuth=30,
        elevation=15,
        width=size,
        height=size,
        **kw,
    )


def _auth(tok):
    return {"Authorization": f"Bearer {tok}"}


def _render_body(rgba, size=32, **extra):
    return {"camera": _cam(rgba, size).to_dict(), **extra}


def test_health_needs_no_token(server):
    r = httpx.get(f"{server.url}/v1/health")
    assert r.status_code == 200 and r.json()["status"] == "ok" and r.json()["volumes"] == 1


def test_render_answers_the_wire_share_image(server, tokens, rgba, shares):
    nonce = "0123456789abcdef"
    r = httpx.post(
        f"{server.url}/v1/volumes/ph/render",
        headers=_auth(tokens.client),
        json=_render_body(rgba, view_id="v1", nonce=nonce),
        timeout=30,
    )
    assert r.status_code == 200 and r.headers["content-type"] == MEDIA_TYPE
    assert float(r.headers["x-render-ms"]) >= 0
    im, h = decode_image(r.content)
    assert h.nonce == bytes.fromhex(nonce) and im.view_id == "v1" and im.x == 2
    ref = render_share(shares[1], _cam(rgba), view_id="v1")
    np.testing.assert_array_equal(im.values, ref.values)
    np.testing.assert_array_equal(im.opacity, ref.opacity)
    r = httpx.post(
        f"{server.url}/v1/volumes/ph/render",
        headers=_auth(tokens.client),
        json=_render_body(rgba, opacity=False),
        timeout=30,
    )
    assert decode_image(r.content)[0].opacity is None


ENDPOINTS = [
    ("GET", "/v1/volumes", "owner"),
    ("GET", "/v1/volumes/ph", "owner"),
    ("DELETE", "/v1/volumes/ph", "owner"),
    ("PUT", "/v1/volumes/ph2", "owner"),
    ("POST", "/v1/volumes/ph/render", "client"),
]


@pytest.mark.parametrize("method, path, role", ENDPOINTS)
@pytest.mark.parametrize("who", ["none", "wrong", "other", "malformed"])
def test_tokens_refused(server, tokens, rgba, method, path, role, who):
    other = tokens.client if role == "owner" else tokens.owner
    headers = {
        "none": {},
        "wrong": _auth(Tokens.generate().owner),
        "other": _auth(other),
        "malformed": {"Authorization": f"Token {tokens.owner}"},
    }[who]
    kw = {"json": _render_body(rgba)} if method == "POST" else {}
    if method == "PUT":
        kw = {"content": b"SHCAST" + bytes(100)}
    r = httpx.request(method, f"{server.url}{path}", headers=headers, timeout=30, **kw)
    assert r.status_code == (403 if who == "other" else 401), r.text
    assert isinstance(r.json()["detail"], str) and r.json()["detail"]
    if r.status_code == 401:
        assert r.headers["www-authenticate"] == "Bearer"
    assert (
        httpx.get(f"{server.url}/v1/volumes", headers=_auth(tokens.owner)).json()["volumes"][0][
            "volume_id"
        ]
        == "ph"
    )  # nothing was deleted


def _bad_q_volume(sv):
    """A share volume whose header is well-formed (checksums right) but whose q is not
    prime; the encoder refuses to write one, so the q field is edited and resealed."""
    good, bad = struct.pack("<Q", sv.params.q), struct.pack("<Q", 2560000000015)
    buf = bytearray(encode_volume(sv))
    hsize = wire.peek_header(bytes(buf)).header_size
    at = bytes(buf[:hsize]).index(b"\x01q\x01\x08\x00" + good) + 5
    buf[at : at + 8] = bad
    struct.pack_into("<I", buf, 44, zlib.crc32(bytes(buf[:44]) + bytes(buf[48:hsize])))
    buf[-16:] = hashlib.blake2b(bytes(buf[:-16]), digest_size=16).digest()
    return bytes(buf)


def _flip_last_payload_byte(data: bytes) -> bytes:
    b = bytearray(data)
    b[-20] ^= 1
    return bytes(b)


def _malformed_cases(rgba, shares, tokens):
    """(name, method, path, headers, body, expected status)."""
    cam = _cam(rgba).to_dict()
    R, O = _auth(tokens.client), _auth(tokens.owner)
    J = {**R, "content-type": "application/json"}
    vol = encode_volume(shares[0])
    small = share_volume(
        classify(shepp_logan_phantom(16), "colour-coded"), default_params("mpvr"), volume_id="small"
    )[0]
    small_bytes = encode_volume(small)
    big = share_volume(
        classify(shepp_logan_phantom(48), "colour-coded"), default_params("mpvr"), volume_id="big"
    )[0]  # 2.1 MiB > the 2 MiB cap
    img = __import__("sharecast.schemes.files", fromlist=["x"]).encode_image(
        render_share(shares[0], _cam(rgba, 8))
    )
    digest = base64.b64encode(hashlib.sha256(b"other").digest()).decode()

    def body(**kw):
        import json

        d = {"camera": dict(cam)}
        for k, v in kw.items():
            if k.startswith("cam_"):
                d["camera"][k[4:]] = v
            else:
                d[k] = v
        return json.dumps(d)

    exp_bad = shares[0].params.to_dict() | {"k": 9}
    return [
        ("malformed JSON", "POST", "/v1/volumes/ph/render", J, '{"camera": ', 400),
        ("empty body", "POST", "/v1/volumes/ph/render", J, "", 400),
        ("JSON not an object", "POST", "/v1/volumes/ph/render", J, "[1, 2]", 422),
        (
            "NaN eye",
            "POST",
            "/v1/volumes/ph/render",
            J,
            body().replace(f"[{cam['eye'][0]}", "[NaN"),
            422,
        ),
        ("Infinity fov", "POST", "/v1/volumes/ph/render", J, body(cam_fov_y=1e999), 422),
        ("eye == target", "POST", "/v1/volumes/ph/render", J, body(cam_eye=cam["target"]), 422),
        (
            "up parallel to view",
            "POST",
            "/v1/volumes/ph/render",
            J,
            body(cam_up=[a - b for a, b in zip(cam["target"], cam["eye"], strict=True)]),
            422,
        ),
        ("fov 0", "POST", "/v1/volumes/ph/render", J, body(cam_fov_y=0.0), 422),
        ("width 0", "POST", "/v1/volumes/ph/render", J, body(cam_width=0), 422),
        ("width as string", "POST", "/v1/volumes/ph/render", J, body(cam_width="32"), 422),
        ("image over cap", "POST", "/v1/volumes/ph/render", J, body(cam_width=401), 422),
        (
            "huge image",
            "POST",
            "/v1/volumes/ph/render",
            J,
            body(cam_width=10**9, cam_height=10**9),
            422,
        ),
        ("eye of 2 numbers", "POST", "/v1/volumes/ph/render", J, body(cam_eye=[1, 2]), 422),
        (
            "unknown projection",
            "POST",
            "/v1/volumes/ph/render",
            J,
            body(cam_projection="fisheye"),
            422,
        ),
        ("unknown field", "POST", "/v1/volumes/ph/render", J, body(colour=True), 422),
        ("negative step", "POST", "/v1/volumes/ph/render", J, body(step=-1.0), 422),
        ("step over Theorem 1 / cap", "POST", "/v1/volumes/ph/render", J, body(step=1e-4), 422),
        ("bad nonce", "POST", "/v1/volumes/ph/render", J, body(nonce="xyz"), 422),
        ("bad view id", "POST", "/v1/volumes/ph/render", J, body(view_id="../x"), 422),
        ("expect other share", "POST", "/v1/volumes/ph/render", J, body(expect={"x": 4}), 409),
        (
            "expect other parameters",
            "POST",
            "/v1/volumes/ph/render",
            J,
            body(expect={"params": shares[0].params.to_dict() | {"k": 2}}),
            409,
        ),
        (
            "expect invalid parameters",
            "POST",
            "/v1/volumes/ph/render",
            J,
            body(expect={"params": exp_bad}),
            422,
        ),
        (
            "text/plain",
            "POST",
            "/v1/volumes/ph/render",
            {**R, "content-type": "text/plain"},
            body(),
            415,
        ),
        (
            "body over 64 KiB",
            "POST",
            "/v1/volumes/ph/render",
            J,
            body(view_id="a" * 10) + " " * (70 << 10),
            413,
        ),
        ("unknown volume", "POST", "/v1/volumes/nope/render", J, body(), 404),
        ("invalid volume id", "POST", "/v1/volumes/a..%20b/render", J, body(), 422),
        ("traversal", "GET", "/v1/volumes/..%2F..%2Fetc", O, None, 404),
        ("GET on render", "GET", "/v1/volumes/ph/render", R, None, 405),
        ("unknown path", "GET", "/v2/anything", R, None, 404),
        ("delete unknown", "DELETE", "/v1/volumes/nope", O, None, 404),
        ("replace=maybe", "PUT", "/v1/volumes/ph?replace=maybe", O, vol, 422),
        ("upload garbage", "PUT", "/v1/volumes/g", O, b"not a share volume at all" * 10, 400),
        ("upload empty", "PUT", "/v1/volumes/g", O, b"", 400),
        ("upload a share image", "PUT", "/v1/volumes/ph", O, img, 409),
        ("upload a share image (new id)", "PUT", "/v1/volumes/ph?replace=true", O, img, 422),
        ("upload id mismatch", "PUT", "/v1/volumes/other", O, vol, 422),
        ("upload existing", "PUT", "/v1/volumes/ph", O, vol, 409),
        ("upload q not prime", "PUT", "/v1/volumes/badq", O, _bad_q_volume(shares[0]), 422),
        ("upload over cap", "PUT", "/v1/volumes/big", O, encode_volume(big), 413),
        (
            "upload corrupted payload",
            "PUT",
            "/v1/volumes/small",
            O,
            _flip_last_payload_byte(small_bytes),
            400,
        ),
        (
            "upload Content-Digest mismatch",
            "PUT",
            "/v1/volumes/small",
            {**O, "content-digest": f"sha-256=:{digest}:"},
            small_bytes,
            400,
        ),
        (
            "upload malformed Content-Digest",
            "PUT",
            "/v1/volumes/small",
            {**O, "content-digest": "sha-256=abc"},
            small_bytes,
            400,
        ),
        ("upload trailing bytes", "PUT", "/v1/volumes/small", O, small_bytes + b"x", 400),
    ]


def test_malformed_requests_table(server, tokens, rgba, shares):
    cases = _malformed_cases(rgba, shares, tokens)
    seen = []
    with httpx.Client(timeout=30) as c:
        for name, method, path, headers, body, status in cases:
            try:
                r = c.request(method, f"{server.url}{path}", headers=headers, content=body)
            except httpx.HTTPError as exc:  # the server may close after refusing a body
                pytest.fail(f"{name}: {exc}")
            seen.append((name, r.status_code))
            assert r.status_code == status, f"{name}: {r.status_code} {r.text[:300]}"
            detail = r.json()["detail"]
            assert isinstance(detail, str) and len(detail) > 5, name
        # still serving: health, listing and a correct render
        assert c.get(f"{server.url}/v1/health").json()["status"] == "ok"
        vols = c.get(f"{server.url}/v1/volumes", headers=_auth(tokens.owner)).json()["volumes"]
        assert [v["volume_id"] for v in vols] == ["ph"]
        r = c.post(
            f"{server.url}/v1/volumes/ph/render",
            headers=_auth(tokens.client),
            json=_render_body(rgba),
        )
        assert r.status_code == 200
    assert not list((server.dc.store.root / "tmp").iterdir())
    assert len(seen) == len(cases)


def test_upload_replace_and_delete(server, tokens, rgba, shares):
    O = _auth(tokens.owner)
    sv = replace(shares[2], volume_id="ph3")
    data = encode_volume(sv)
    dig = base64.b64encode(hashlib.sha256(data).digest()).decode()
    r = httpx.put(
        f"{server.url}/v1/volumes/ph3",
        content=data,
        timeout=30,
        headers={**O, "content-digest": f"sha-256=:{dig}:"},
    )
    assert r.status_code == 201 and r.json()["x"] == 3
    assert r.json()["upload_sha256"] == hashlib.sha256(data).hexdigest()
    r = httpx.put(
        f"{server.url}/v1/volumes/ph3?replace=true",
        timeout=30,
        headers=O,
        content=encode_volume(replace(shares[3], volume_id="ph3")),
    )
    assert r.status_code == 201 and r.json()["x"] == 4
    r = httpx.post(
        f"{server.url}/v1/volumes/ph3/render",
        headers=_auth(tokens.client),
        json=_render_body(rgba),
        timeout=30,
    )
    assert decode_image(r.content)[0].x == 4  # the cache follows the replacement
    assert httpx.delete(f"{server.url}/v1/volumes/ph3", headers=O).status_code == 200
    r = httpx.post(
        f"{server.url}/v1/volumes/ph3/render",
        headers=_auth(tokens.client),
        json=_render_body(rgba),
        timeout=30,
    )
    assert r.status_code == 404


def _partial_upload(url: str, token: str, data: bytes, send: int) -> None:
    """Send the headers and ``send`` bytes of ``data``, then drop the connection."""
    host, port = url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=10) as s:
        s.sendall(
            (
                f"PUT /v1/volumes/partial HTTP/1.1\r\nHost: {host}\r\n"
                f"Authorization: Bearer {token}\r\nContent-Length: {len(data)}\r\n"
                "Content-Type: application/vnd.sharecast.share\r\n\r\n"
            ).encode()
        )
        s.sendall(data[:send])
        time.sleep(0.2)


@pytest.mark.parametrize("fraction", [0.0005, 0.5, 0.999])
def test_interrupted_upload_leaves_nothing(server, tokens, shares, fraction):
    data = encode_volume(replace(shares[4], volume_id="partial"))
    _partial_upload(server.url, tokens.owner, data, int(len(data) * fraction))
    deadline = time.monotonic() + 20
    tmp = server.dc.store.root / "tmp"
    while list(tmp.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not list(tmp.iterdir())
    vols = httpx.get(f"{server.url}/v1/volumes", headers=_auth(tokens.owner)).json()["volumes"]
    assert "partial" not in [v["volume_id"] for v in vols]
    assert not (server.dc.store.root / "volumes" / "partial").exists()
    assert httpx.get(f"{server.url}/v1/health").status_code == 200


def test_render_queue_bounded_and_never_mixed(server, tokens, rgba):
    """12 simultaneous renders while the render thread is busy and 2 may be admitted: the
    other 10 get 503 at once; the admitted ones run after it and are not corrupted."""
    body = _render_body(rgba, 96)
    pool = server.dc.renders
    gate = threading.Event()
    blocker = pool._executor.submit(gate.wait, 30)  # occupy the one render thread
    refused0 = pool.refused

    async def burst():
        async with httpx.AsyncClient(timeout=60) as c:
            tasks = [
                asyncio.ensure_future(
                    c.post(
                        f"{server.url}/v1/volumes/ph/render",
                        headers=_auth(tokens.client),
                        json=body,
                    )
                )
                for _ in range(12)
            ]
            deadline = time.monotonic() + 30
            while pool.refused < refused0 + 10 and time.monotonic() < deadline:
                await asyncio.sleep(0.01)
            gate.set()
            return await asyncio.gather(*tasks)

    try:
        rs = asyncio.run(asyncio.wait_for(burst(), 60))
    finally:
        gate.set()
        blocker.result(30)
    codes = [r.status_code for r in rs]
    assert codes.count(200) == 2 and codes.count(503) == 10, codes
    ok = [r.content for r in rs if r.status_code == 200]
    assert ok[0] == ok[1]
    busy = next(r for r in rs if r.status_code == 503)
    assert int(busy.headers["retry-after"]) >= 1 and "admitted" in busy.json()["detail"]
    r = httpx.post(
        f"{server.url}/v1/volumes/ph/render", headers=_auth(tokens.client), json=body, timeout=60
    )
    assert r.status_code == 200 and r.content == ok[0]
