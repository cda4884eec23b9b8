"""The datacenter API on a real uvicorn server on loopback (in a thread of the test process).

Signed requests on every endpoint (another datacenter's, replayed, stale, unknown, other role),
a table of malformed requests (each answers its 4xx with a JSON ``detail`` string, and the
server still answers afterwards), uploads refused from their header, interrupted uploads
leaving nothing visible, the bounded render queue, security headers, store integrity (503,
health degraded) and a full disk (507).
"""

from __future__ import annotations

import asyncio
import errno
import hashlib
import json
import socket
import struct
import threading
import time
import zlib
from dataclasses import replace

import httpx
import numpy as np
import pytest
from _netkit import Creds, ThreadServer, sign

from sharecast import wire
from sharecast.classify import classify
from sharecast.net import Limits
from sharecast.net.wireio import MEDIA_TYPE, decode_image
from sharecast.render import orbit
from sharecast.schemes import default_params, render_share, share_volume
from sharecast.schemes.files import encode_volume
from sharecast.volume import shepp_logan_phantom


@pytest.fixture(scope="module")
def creds(tmp_path_factory):
    return Creds.make(tmp_path_factory.mktemp("keys"))


@pytest.fixture(scope="module")
def rgba():
    return classify(shepp_logan_phantom(24), "colour-coded")


@pytest.fixture(scope="module")
def shares(rgba):
    return share_volume(rgba, default_params("mpvr"), volume_id="ph")


@pytest.fixture(scope="module")
def server(tmp_path_factory, creds, shares):
    s = ThreadServer(tmp_path_factory.mktemp("dc"), creds)
    try:
        r = s.request("PUT", "/v1/volumes/ph", creds.owner, encode_volume(shares[1]))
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


def _render_body(rgba, size=32, **extra) -> bytes:
    return json.dumps({"camera": _cam(rgba, size).to_dict(), **extra}).encode()


JSON = {"content-type": "application/json"}


def _render(server, key, body, **kw):
    return server.request(
        "POST", "/v1/volumes/ph/render", key, body, headers={**JSON, **kw.pop("headers", {})}
    )


def test_health_needs_no_signature_and_has_security_headers(server):
    r = httpx.get(f"{server.url}/v1/health")
    assert r.status_code == 200 and r.json()["status"] == "ok" and r.json()["volumes"] == 1
    assert r.json()["datacenter"] == "dc-a" and r.json()["unavailable"] == []
    assert r.headers["cache-control"] == "no-store"
    assert r.headers["x-content-type-options"] == "nosniff"
    assert "server" not in r.headers
    assert "strict-transport-security" not in r.headers  # plain HTTP on loopback


def test_render_answers_the_wire_share_image(server, creds, rgba, shares):
    nonce = "0123456789abcdef"
    r = _render(server, creds.client, _render_body(rgba, view_id="v1", nonce=nonce))
    assert r.status_code == 200 and r.headers["content-type"] == MEDIA_TYPE
    assert float(r.headers["x-render-ms"]) >= 0
    assert r.headers["cache-control"] == "no-store" and "server" not in r.headers
    assert r.headers["x-sharecast-datacenter"] == "dc-a"
    assert (
        r.headers["x-sharecast-volume-digest"]
        == hashlib.sha256(encode_volume(shares[1])).hexdigest()
    )
    im, h = decode_image(r.content)
    assert h.nonce == bytes.fromhex(nonce) and im.view_id == "v1" and im.x == 2
    ref = render_share(shares[1], _cam(rgba), view_id="v1")
    np.testing.assert_array_equal(im.values, ref.values)
    np.testing.assert_array_equal(im.opacity, ref.opacity)
    r = _render(server, creds.client, _render_body(rgba, opacity=False))
    assert decode_image(r.content)[0].opacity is None


ENDPOINTS = [
    ("GET", "/v1/volumes", "owner"),
    ("GET", "/v1/volumes/ph", "owner"),
    ("DELETE", "/v1/volumes/nope", "owner"),
    ("PUT", "/v1/volumes/ph2", "owner"),
    ("POST", "/v1/volumes/ph/render", "client"),
]
WHO = [
    "none",
    "unknown key",
    "other role",
    "malformed",
    "other datacenter",
    "replayed",
    "stale",
    "future",
    "bad signature",
    "other path",
    "other method",
    "body altered",
]


@pytest.mark.parametrize("method, path, role", ENDPOINTS)
@pytest.mark.parametrize("who", WHO)
def test_signatures_refused(server, creds, rgba, method, path, role, who):
    """Every endpoint refuses: no signature, a key it does not know, the other role's key
    (403), a malformed header, a request signed for another datacenter, a replay of a request
    it accepted, one signed 2 minutes ago or ahead, a forged signature, and a signature made
    for another path, method or body."""
    key = creds.owner if role == "owner" else creds.client
    other = creds.client if role == "owner" else creds.owner
    url = f"{server.url}{path}"
    body = b""
    if method == "POST":
        body = _render_body(rgba)
    if method == "PUT":
        body = b"SHCAST" + bytes(100)
    extra = JSON if method == "POST" else {}

    def signed(k=key, m=method, u=url, dc=server.id, b=body, **kw):
        return sign(k, m, u, dc, b, **kw)

    if who == "replayed":
        first = httpx.request(method, url, content=body, headers={**signed(), **extra})
        assert first.status_code not in (401, 403), first.text  # accepted (maybe 4xx after)
        headers = dict(first.request.headers)
    elif who == "none":
        headers = {}
    elif who == "unknown key":
        headers = signed(k=creds.stranger)
    elif who == "other role":
        headers = signed(k=other)
    elif who == "malformed":
        headers = {**signed(), "Authorization": "Bearer " + "a" * 43}
    elif who == "other datacenter":
        headers = signed(dc="dc-b")
    elif who in ("stale", "future"):
        from sharecast.net import Signer

        shift = -120 if who == "stale" else 120
        s = Signer(key, clock=lambda: time.time() + shift)
        headers = s.headers(method, url, server.id, hashlib.sha256(body).digest())
    elif who == "bad signature":
        h = signed()
        a = h["Authorization"]
        sig = a.rsplit("sig=", 1)[1]
        flipped = ("B" if sig[0] == "A" else "A") + sig[1:]
        headers = {**h, "Authorization": a.rsplit("sig=", 1)[0] + "sig=" + flipped}
    elif who == "other path":
        headers = signed(u=f"{server.url}/v1/volumes/zzz")
    elif who == "other method":
        headers = signed(m="PATCH")
    else:  # body altered: signed for another body (its digest in the header too)
        headers = signed(b=body + b"x")
    r = httpx.request(method, url, content=body, headers={**headers, **extra}, timeout=30)
    if who == "body altered":  # the signature is valid; the body does not match its digest
        assert r.status_code == 400, r.text  # (PUT: the garbage header is refused first)
        assert method == "PUT" or "digest" in r.json()["detail"].lower(), r.text
    else:
        assert r.status_code == (403 if who == "other role" else 401), r.text
    assert isinstance(r.json()["detail"], str) and r.json()["detail"]
    if r.status_code == 401:
        assert r.headers["www-authenticate"] == "Sharecast-Ed25519"
    if who == "other datacenter":
        assert "dc-b" in r.json()["detail"]
    if who == "replayed":
        assert "replay" in r.json()["detail"]
    vols = server.request("GET", "/v1/volumes", creds.owner).json()["volumes"]
    assert [v["volume_id"] for v in vols] == ["ph"]  # nothing was stored or deleted


def test_revoked_client_key_is_refused_at_once(server, creds, rgba):
    """Removing a client's line from --client-keys revokes it (the file is re-read on change)."""
    assert _render(server, creds.client, _render_body(rgba)).status_code == 200
    text = creds.clients.read_text()
    try:
        creds.clients.write_text("# nobody\n")
        r = _render(server, creds.client, _render_body(rgba))
        assert r.status_code == 401 and "revoked" in r.json()["detail"]
    finally:
        creds.clients.write_text(text + "\n")
    assert _render(server, creds.client, _render_body(rgba)).status_code == 200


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


def _malformed_cases(rgba, shares):
    """(name, method, path, headers, body, expected status); headers: the signer's role
    ("client" / "owner"), or (role, extra headers, signed digest override)."""
    cam = _cam(rgba).to_dict()
    R, O = "client", "owner"
    J = (R, JSON, None)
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
            (R, {"content-type": "text/plain"}, None),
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
            (O, {}, hashlib.sha256(b"other").digest()),
            small_bytes,
            400,
        ),
        (
            "upload malformed Content-Digest",
            "PUT",
            "/v1/volumes/small",
            (O, {"content-digest": "sha-256=abc"}, None),
            small_bytes,
            400,
        ),
        ("upload trailing bytes", "PUT", "/v1/volumes/small", O, small_bytes + b"x", 400),
    ]


def _headers(creds, server, method, url, body, spec):
    role, extra, digest = spec if isinstance(spec, tuple) else (spec, {}, None)
    key = creds.owner if role == "owner" else creds.client
    raw = body.encode() if isinstance(body, str) else (body or b"")
    h = httpx.Headers(sign(key, method, url, server.id, raw, digest=digest))
    h.update(extra)  # case-insensitive: an extra Content-Digest replaces the signed one
    return h


def test_malformed_requests_table(server, creds, rgba, shares):
    cases = _malformed_cases(rgba, shares)
    assert len(cases) == 43
    seen = []
    with httpx.Client(timeout=30) as c:
        for name, method, path, spec, body, status in cases:
            url = f"{server.url}{path}"
            headers = _headers(creds, server, method, url, body, spec)
            try:
                r = c.request(method, url, headers=headers, content=body)
            except httpx.HTTPError as exc:  # the server may close after refusing a body
                pytest.fail(f"{name}: {exc}")
            seen.append((name, r.status_code))
            assert r.status_code == status, f"{name}: {r.status_code} {r.text[:300]}"
            detail = r.json()["detail"]
            assert isinstance(detail, str) and len(detail) > 5, name
        # still serving: health, listing and a correct render
        assert c.get(f"{server.url}/v1/health").json()["status"] == "ok"
        url = f"{server.url}/v1/volumes"
        vols = c.get(url, headers=sign(creds.owner, "GET", url, server.id)).json()["volumes"]
        assert [v["volume_id"] for v in vols] == ["ph"]
        url = f"{server.url}/v1/volumes/ph/render"
        body = _render_body(rgba)
        r = c.post(
            url, content=body, headers={**sign(creds.client, "POST", url, server.id, body), **JSON}
        )
        assert r.status_code == 200
    assert not list((server.dc.store.root / "tmp").iterdir())
    assert len(seen) == len(cases)


def test_upload_replace_and_delete(server, creds, rgba, shares):
    sv = replace(shares[2], volume_id="ph3", sharing_nonce="ab" * 16)
    data = encode_volume(sv)
    r = server.request("PUT", "/v1/volumes/ph3?sharing_nonce=" + "ab" * 16, creds.owner, data)
    assert r.status_code == 201 and r.json()["x"] == 3
    assert r.json()["upload_sha256"] == hashlib.sha256(data).hexdigest()
    assert r.json()["sharing_nonce"] == "ab" * 16
    data4 = encode_volume(replace(shares[3], volume_id="ph3"))
    r = server.request("PUT", "/v1/volumes/ph3?replace=true", creds.owner, data4)
    assert r.status_code == 201 and r.json()["x"] == 4
    path = "/v1/volumes/ph3/render"
    r = server.request("POST", path, creds.client, _render_body(rgba), headers=JSON)
    assert decode_image(r.content)[0].x == 4  # the cache follows the replacement
    assert r.headers["x-sharecast-volume-digest"] == hashlib.sha256(data4).hexdigest()
    assert server.request("DELETE", "/v1/volumes/ph3", creds.owner).status_code == 200
    r = server.request("POST", path, creds.client, _render_body(rgba), headers=JSON)
    assert r.status_code == 404


def _partial_upload(server, creds, data: bytes, send: int) -> None:
    """Send the signed headers and ``send`` bytes of ``data``, then drop the connection."""
    host, port = server.url.removeprefix("http://").split(":")
    url = f"{server.url}/v1/volumes/partial"
    h = sign(creds.owner, "PUT", url, server.id, data)
    with socket.create_connection((host, int(port)), timeout=10) as s:
        s.sendall(
            (
                f"PUT /v1/volumes/partial HTTP/1.1\r\nHost: {host}\r\n"
                f"Authorization: {h['Authorization']}\r\n"
                f"Content-Digest: {h['Content-Digest']}\r\n"
                f"Content-Length: {len(data)}\r\n"
                "Content-Type: application/vnd.sharecast.share\r\n\r\n"
            ).encode()
        )
        s.sendall(data[:send])
        time.sleep(0.2)


@pytest.mark.parametrize("fraction", [0.0005, 0.5, 0.999])
def test_interrupted_upload_leaves_nothing(server, creds, shares, fraction, caplog):
    data = encode_volume(replace(shares[4], volume_id="partial"))
    with caplog.at_level("INFO", logger="sharecast.datacenter"):
        _partial_upload(server, creds, data, int(len(data) * fraction))
        deadline = time.monotonic() + 20
        tmp = server.dc.store.root / "tmp"
        while list(tmp.iterdir()) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)
    assert not list(tmp.iterdir())
    vols = server.request("GET", "/v1/volumes", creds.owner).json()["volumes"]
    assert "partial" not in [v["volume_id"] for v in vols]
    assert not (server.dc.store.root / "volumes" / "partial").exists()
    assert httpx.get(f"{server.url}/v1/health").status_code == 200
    mine = [r for r in caplog.records if "partial" in r.getMessage()]
    assert len(mine) == 1 and "disconnected" in mine[0].getMessage(), [r.getMessage() for r in mine]
    assert not any(r.exc_info for r in caplog.records)


def test_render_queue_bounded_and_never_mixed(server, creds, rgba):
    """12 simultaneous renders while the render thread is busy and 2 may be admitted: the
    other 10 get 503 at once; the admitted ones run after it and are not corrupted."""
    body = _render_body(rgba, 96)
    pool = server.dc.renders
    gate = threading.Event()
    blocker = pool._executor.submit(gate.wait, 30)  # occupy the one render thread
    refused0 = pool.refused
    url = f"{server.url}/v1/volumes/ph/render"

    async def burst():
        async with httpx.AsyncClient(timeout=60) as c:
            tasks = [
                asyncio.ensure_future(
                    c.post(
                        url,
                        headers={**sign(creds.client, "POST", url, server.id, body), **JSON},
                        content=body,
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
    r = _render(server, creds.client, body)
    assert r.status_code == 200 and r.content == ok[0]


def test_per_client_limit_and_cost_cap(tmp_path, creds, rgba, shares):
    """One client key may have ``per_client_renders`` admitted (then 429) while another client
    still gets in; a render over the cost cap (pixels x samples) is 422."""
    other = __import__("sharecast.net", fromlist=["x"]).PrivateKey.generate("other")
    clients = creds.root / "clients2.pub"
    clients.write_text(f"{creds.client.public.line()}\n{other.public.line()}\n")
    limits = Limits(
        max_image=400,
        max_samples=4000,
        max_pending_renders=8,
        per_client_renders=1,
        max_render_cost=200 * 200 * 40,
        max_queued_cost=10**12,
    )
    c2 = Creds(creds.root, creds.owner, creds.client, creds.stranger, creds.owner_pub, clients)
    s = ThreadServer(tmp_path / "dc", c2, "dc-l", limits)
    try:
        assert (
            s.request("PUT", "/v1/volumes/ph", creds.owner, encode_volume(shares[0])).status_code
            == 201
        )
        pool = s.dc.renders
        gate = threading.Event()
        blocker = pool._executor.submit(gate.wait, 30)
        body = _render_body(rgba, 32)
        url = f"{s.url}/v1/volumes/ph/render"

        async def go():
            async with httpx.AsyncClient(timeout=60) as c:

                def post(key):
                    h = {**sign(key, "POST", url, s.id, body), **JSON}
                    return asyncio.ensure_future(c.post(url, headers=h, content=body))

                first = post(creds.client)
                while s.dc.admission.cost == 0:
                    await asyncio.sleep(0.01)
                second = await post(creds.client)  # same client: refused at once
                third = post(other)  # another client: admitted
                while s.dc.admission.cost < 2 * 32 * 32:
                    await asyncio.sleep(0.01)
                gate.set()
                return await first, second, await third

        try:
            a, b, c = asyncio.run(asyncio.wait_for(go(), 60))
        finally:
            gate.set()
            blocker.result(30)
        assert (a.status_code, b.status_code, c.status_code) == (200, 429, 200), b.text
        assert "per client" in b.json()["detail"] and b.headers["retry-after"]
        r = s.request(
            "POST", "/v1/volumes/ph/render", creds.client, _render_body(rgba, 400), headers=JSON
        )
        assert r.status_code == 422 and "cost" in r.json()["detail"], r.status_code
    finally:
        s.stop()


@pytest.mark.parametrize("up", [[0.0, 0.0, 0.0], [0.0, 0.0, 1e-300]])
def test_zero_up_is_422(server, creds, rgba, up):
    d = json.loads(_render_body(rgba))
    d["camera"]["up"] = up
    r = _render(server, creds.client, json.dumps(d).encode())
    assert r.status_code == 422 and "up" in r.json()["detail"], r.text


@pytest.mark.parametrize("damage", ["delete", "truncate", "flip"])
def test_damaged_store_chunk_is_503_and_health_degraded(tmp_path, creds, rgba, shares, damage):
    """A missing, truncated or altered chunk is never read as zeros: 503 naming the volume,
    /v1/health degraded with the volume listed; the other volume still renders."""
    s = ThreadServer(tmp_path / "dc", creds, "dc-s")
    try:
        for vid, sv in (("good", shares[0]), ("bad", shares[1])):
            data = encode_volume(replace(sv, volume_id=vid))
            assert s.request("PUT", f"/v1/volumes/{vid}", creds.owner, data).status_code == 201
        chunks = sorted((s.dc.store.root / "volumes" / "bad" / "values" / "c").rglob("*"))
        chunk = next(p for p in chunks if p.is_file())
        if damage == "delete":
            chunk.unlink()
        elif damage == "truncate":
            chunk.write_bytes(chunk.read_bytes()[:-7])
        else:
            b = bytearray(chunk.read_bytes())
            b[len(b) // 2] ^= 0x10
            chunk.write_bytes(bytes(b))
            s.dc.cache.drop("bad")  # an altered chunk is caught when the volume is read
        r = s.request(
            "POST", "/v1/volumes/bad/render", creds.client, _render_body(rgba), headers=JSON
        )
        assert r.status_code == 503 and "'bad'" in r.json()["detail"], r.text
        h = httpx.get(f"{s.url}/v1/health").json()
        assert h["status"] == "degraded" and h["unavailable"] == ["bad"] and h["volumes"] == 1
        r = s.request(
            "POST", "/v1/volumes/good/render", creds.client, _render_body(rgba), headers=JSON
        )
        assert r.status_code == 200
    finally:
        s.stop()


@pytest.mark.parametrize("where", ["upload", "commit"])
def test_disk_full_is_507_and_leaves_nothing(tmp_path, creds, shares, monkeypatch, where):
    import sharecast.net.app as app_mod
    import sharecast.net.store as store_mod

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    s = ThreadServer(tmp_path / "dc", creds, "dc-f")
    try:
        monkeypatch.setattr(
            app_mod if where == "upload" else store_mod,
            "_write_batch" if where == "upload" else "write_brick",
            full,
        )
        data = encode_volume(replace(shares[0], volume_id="full"))
        r = s.request("PUT", "/v1/volumes/full", creds.owner, data)
        assert r.status_code == 507 and "space" in r.json()["detail"], r.text
        assert not list((s.dc.store.root / "tmp").iterdir())
        assert not (s.dc.store.root / "volumes" / "full").exists()
        monkeypatch.undo()
        assert s.request("PUT", "/v1/volumes/full", creds.owner, data).status_code == 201
    finally:
        s.stop()


def test_refused_request_is_one_log_line_and_keeps_the_connection(server, creds, caplog):
    url = f"{server.url}/v1/volumes"
    with caplog.at_level("INFO"), httpx.Client(timeout=30) as c:
        caplog.clear()
        r = c.get(url)  # unsigned
        assert r.status_code == 401
        time.sleep(0.1)
        lines = [rec for rec in caplog.records if rec.name.startswith(("sharecast", "uvicorn"))]
        assert len(lines) == 1, [rec.getMessage() for rec in lines]
        assert lines[0].levelname in ("WARNING", "INFO") and not lines[0].exc_info
        assert "Traceback" not in caplog.text
        r = c.get(url, headers=sign(creds.owner, "GET", url, server.id))  # same client
        assert r.status_code == 200
        assert r.extensions.get("http_version") == b"HTTP/1.1"
