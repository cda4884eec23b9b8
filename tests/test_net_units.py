"""sharecast.net pieces without a server: keys, signatures, store, manifest, tamper, pool,
wire sizes, transport rules."""

from __future__ import annotations

import asyncio
import json
import os
import threading
import time

import numpy as np
import pytest

from sharecast.classify import classify
from sharecast.net import (
    ConfigError,
    CorruptVolume,
    InvalidVolumeId,
    Manifest,
    ManifestError,
    PrivateKey,
    Refused,
    Signer,
    StoreLocked,
    UploadResult,
    Verifier,
    VolumeExists,
    VolumeNotFound,
    manifest_for,
    new_volume_id,
    write_key_pair,
)
from sharecast.net.auth import EMPTY_SHA256, KeyFile, canonical
from sharecast.net.keys import load_private_key, load_public_key, load_public_keys
from sharecast.net.pool import Admission, WorkerPool
from sharecast.net.store import ShareStore
from sharecast.net.tamper import Tamperer
from sharecast.net.transport import check_transport, is_loopback
from sharecast.net.wireio import decode_image, encode_image, image_size
from sharecast.render import orbit
from sharecast.schemes import default_params, recover, render_share, share_volume
from sharecast.volume import shepp_logan_phantom


@pytest.fixture(scope="module")
def rgba():
    return classify(shepp_logan_phantom(24), "colour-coded")


@pytest.fixture(scope="module")
def shares(rgba):
    return {
        s: share_volume(rgba, default_params(s), volume_id=f"ph-{s}")
        for s in ("mpvr", "msss", "rss")
    }


def _cam(rgba, size=32):
    return orbit(
        rgba.alpha.shape,
        rgba.spacing,
        rgba.origin,
        azimuth=30,
        elevation=15,
        width=size,
        height=size,
    )


# -- keys and signatures ---------------------------------------------------------------


def test_key_files_roundtrip_and_private_mode(tmp_path):
    key = PrivateKey.generate("alice")
    path = write_key_pair(key, tmp_path, "alice")
    assert (path.stat().st_mode & 0o777) == 0o600
    assert path.read_bytes().startswith(b"-----BEGIN PRIVATE KEY-----")
    pub = (tmp_path / "alice.pub").read_text()
    assert pub.startswith("sharecast-ed25519 ") and pub.strip().endswith(" alice")
    assert load_private_key(path).id == key.id == load_public_key(tmp_path / "alice.pub").id
    assert "PRIVATE" not in repr(key) and key.pem().decode() not in repr(key)
    with pytest.raises(ConfigError, match="exists"):
        write_key_pair(key, tmp_path, "alice")
    for mode in (0o640, 0o604, 0o660):
        os.chmod(path, mode)
        with pytest.raises(ConfigError, match="chmod 600"):
            load_private_key(path)
    os.chmod(path, 0o400)
    assert load_private_key(path).id == key.id


def test_public_keys_file_comments_and_errors(tmp_path):
    a, b = PrivateKey.generate("a"), PrivateKey.generate("b")
    f = tmp_path / "clients.pub"
    f.write_text(f"# clients\n\n{a.public.line()}\n  {b.public.line()}  \n")
    assert [k.id for k in load_public_keys(f)] == [a.id, b.id]
    f.write_text("ssh-ed25519 AAAA x\n")
    with pytest.raises(ConfigError, match="line 1"):
        load_public_keys(f)
    f.write_text("sharecast-ed25519 AAAA\n")
    with pytest.raises(ConfigError, match="32 bytes"):
        load_public_keys(f)


def _verifier(tmp_path, now, **kw):
    owner, client = PrivateKey.generate("o"), PrivateKey.generate("c")
    (tmp_path / "o.pub").write_text(owner.public.line() + "\n")
    (tmp_path / "c.pub").write_text(client.public.line() + "\n")
    v = Verifier.from_files(
        "dc1", tmp_path / "o.pub", tmp_path / "c.pub", clock=lambda: now[0], **kw
    )
    v.clock = lambda: now[0]
    return v, owner, client


def test_verifier_accepts_once_and_refuses_replays_other_dc_and_stale(tmp_path):
    now = [1_000_000.0]
    v, owner, client = _verifier(tmp_path, now, window=60)
    s = Signer(client, clock=lambda: now[0])
    h = s.headers("POST", "http://x/v1/volumes/a/render?z=1", "dc1", b"\x01" * 32)
    hh = {"authorization": h["Authorization"], "content-digest": h["Content-Digest"]}
    who = v.verify("POST", "/v1/volumes/a/render?z=1", hh, "client")
    assert who.role == "client" and who.key_id == client.id and who.body_sha256 == b"\x01" * 32
    with pytest.raises(Refused, match="replayed") as ei:
        v.verify("POST", "/v1/volumes/a/render?z=1", hh, "client")
    assert ei.value.status == 401 and ei.value.headers["WWW-Authenticate"] == "Sharecast-Ed25519"

    def hdr(key, dc="dc1", path="/v1/volumes", method="GET"):
        h = Signer(key, clock=lambda: now[0]).headers(method, f"http://x{path}", dc, EMPTY_SHA256)
        return {"authorization": h["Authorization"], "content-digest": h["Content-Digest"]}

    with pytest.raises(Refused, match="addressed to datacenter 'dc2'"):
        v.verify("GET", "/v1/volumes", hdr(owner, dc="dc2"), "owner")
    with pytest.raises(Refused, match="bad signature"):
        v.verify("GET", "/v1/volumes/other", hdr(owner), "owner")
    with pytest.raises(Refused, match="bad signature"):
        v.verify("DELETE", "/v1/volumes", hdr(owner), "owner")
    with pytest.raises(Refused) as ei:
        v.verify("GET", "/v1/volumes", hdr(client), "owner")
    assert ei.value.status == 403
    with pytest.raises(Refused, match="unknown key"):
        v.verify("GET", "/v1/volumes", hdr(PrivateKey.generate()), "owner")
    old = hdr(owner)
    now[0] += 61
    with pytest.raises(Refused, match="clock"):
        v.verify("GET", "/v1/volumes", old, "owner")
    # a nonce is forgotten only after its timestamp left the window: the cache stays bounded
    assert len(v.nonces) <= 2
    v.verify("GET", "/v1/volumes", hdr(owner), "owner")
    assert len(v.nonces) == 1


def test_canonical_string_is_documented():
    msg = canonical("get", "/v1/volumes?x=1", "dc1", 17, "ab" * 16, b"\x00" * 32, "k" * 32)
    assert msg.decode().split("\n") == [
        "SHARECAST-REQUEST-V1",
        "GET",
        "/v1/volumes?x=1",
        "dc1",
        "17",
        "ab" * 16,
        "00" * 32,
        "k" * 32,
    ]


def test_nonce_cache_full_is_503(tmp_path):
    now = [5000.0]
    v, owner, _ = _verifier(tmp_path, now, window=60, max_nonces=3)
    s = Signer(owner, clock=lambda: now[0])

    def hdr():
        h = s.headers("GET", "http://x/v1/volumes", "dc1", EMPTY_SHA256)
        return {k.lower(): x for k, x in h.items()}

    for _ in range(3):
        v.verify("GET", "/v1/volumes", hdr(), "owner")
    with pytest.raises(Refused) as ei:
        v.verify("GET", "/v1/volumes", hdr(), "owner")
    assert ei.value.status == 503


def test_key_file_reloads_on_change_and_fails_closed(tmp_path):
    a, b = PrivateKey.generate("a"), PrivateKey.generate("b")
    f = tmp_path / "clients.pub"
    f.write_text(a.public.line() + "\n")
    kf = KeyFile(f, "client")
    assert set(kf.keys()) == {a.id}
    f.write_text(a.public.line() + "\n" + b.public.line() + "\n")
    assert set(kf.keys()) == {a.id, b.id}
    f.write_text(b.public.line() + "\n")  # a revoked
    assert set(kf.keys()) == {b.id}
    f.write_text("garbage line\n")
    assert dict(kf.keys()) == {}  # unreadable: nobody, until fixed
    f.unlink()
    assert dict(kf.keys()) == {}


def test_same_key_for_both_roles_is_refused(tmp_path):
    k = PrivateKey.generate()
    (tmp_path / "k.pub").write_text(k.public.line() + "\n")
    with pytest.raises(ConfigError, match="both"):
        Verifier.from_files("dc1", tmp_path / "k.pub", tmp_path / "k.pub")


def test_transport_rules(capsys):
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert is_loopback("127.5.0.1") and not is_loopback("10.0.0.1")
    assert not is_loopback("example.org")
    check_transport("http://127.0.0.1:1")
    check_transport("https://example.org:1")
    with pytest.raises(ConfigError, match="insecure-http"):
        check_transport("http://10.0.0.1:8700")
    check_transport("http://10.0.0.1:8700", insecure_http=True)
    assert "warning" in capsys.readouterr().err


def test_admission_per_client_and_cost():
    adm = Admission(per_client=1, max_cost=100)
    with adm.admit("a", 60):
        with pytest.raises(Refused) as ei:
            with adm.admit("a", 1):
                pass
        assert ei.value.status == 429
        with pytest.raises(Refused) as ei:
            with adm.admit("b", 41):
                pass
        assert ei.value.status == 503
        with adm.admit("b", 40):
            assert adm.cost == 100
    assert adm.cost == 0


# -- store -----------------------------------------------------------------------------


def test_store_roundtrip_and_restart(tmp_path, shares):
    for s in ("mpvr", "msss", "rss"):
        with ShareStore(tmp_path, fsync=False) as st:
            sv = shares[s][1]
            info = st.commit(sv, upload_sha256="ab" * 32, upload_bytes=123)
            assert info.x == 2 and info.params == sv.params
        with ShareStore(tmp_path) as st:  # "restart": a new process would do the same
            back = st.load(sv.volume_id)
            assert back.values.dtype == sv.values.dtype
            np.testing.assert_array_equal(back.values, sv.values)
            assert back.alpha.tobytes() == sv.alpha.tobytes()
            assert (back.spacing, back.origin, back.x) == (sv.spacing, sv.origin, sv.x)
    with ShareStore(tmp_path) as st:
        assert st.ids() == ["ph-mpvr", "ph-msss", "ph-rss"]


def test_store_replace_delete_exists(tmp_path, shares):
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(shares["mpvr"][0])
        with pytest.raises(VolumeExists):
            st.commit(shares["mpvr"][1])
        st.commit(shares["mpvr"][1], replace=True)
        assert st.load("ph-mpvr").x == 2
        st.delete("ph-mpvr")
        assert st.ids() == []
        with pytest.raises(VolumeNotFound):
            st.load("ph-mpvr")
        assert list((tmp_path / "trash").iterdir()) == []


@pytest.mark.parametrize(
    "bad", ["../etc", "..", ".hidden", "a/b", "", "x" * 65, "a b", "-x", "é", None, 5]
)
def test_store_refuses_bad_ids(tmp_path, bad):
    with ShareStore(tmp_path, fsync=False) as st:
        with pytest.raises(InvalidVolumeId):
            st.info(bad)


def test_store_lock_one_process(tmp_path):
    with ShareStore(tmp_path):
        with pytest.raises(StoreLocked):
            ShareStore(tmp_path)
    ShareStore(tmp_path).close()  # free again


def test_store_cleans_partial_writes_and_recovers_interrupted_replace(tmp_path, shares):
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(shares["rss"][0])
    # an upload that was being received and a volume half written when the process died
    (tmp_path / "tmp" / "abc.upload").write_bytes(b"SHCAST partial")
    (tmp_path / "tmp" / "def.zarr").mkdir()
    # a replace that died between its two renames: old copy in trash, nothing in volumes
    os.replace(tmp_path / "volumes" / "ph-rss", tmp_path / "trash" / "ph-rss~replaced-0001")
    with ShareStore(tmp_path) as st:
        assert st.ids() == ["ph-rss"]
        np.testing.assert_array_equal(st.load("ph-rss").values, shares["rss"][0].values)
    assert list((tmp_path / "tmp").iterdir()) == []


def test_store_detects_corrupt_chunk(tmp_path, shares):
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(shares["mpvr"][0])
    chunk = next(
        p
        for p in (tmp_path / "volumes" / "ph-mpvr" / "values").rglob("*")
        if p.is_file() and p.name != "zarr.json"
    )
    raw = bytearray(chunk.read_bytes())
    raw[100] ^= 0x40
    chunk.write_bytes(bytes(raw))
    with ShareStore(tmp_path) as st:
        with pytest.raises(CorruptVolume, match="altered"):
            st.load("ph-mpvr")
        assert "ph-mpvr" in st.unavailable()  # and it stays unavailable


@pytest.mark.parametrize("damage", ["delete", "truncate", "index"])
def test_store_missing_chunk_is_never_zeros(tmp_path, shares, damage):
    """Zarr reads a missing chunk as its fill value; the store's index makes it an error."""
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(shares["mpvr"][0])
    vol = tmp_path / "volumes" / "ph-mpvr"
    index = json.loads((vol / "index.json").read_text())
    assert index["format"] == "sharecast-store-index" and "values/c/0/0/0/0" in index["files"]
    chunk = vol / "values" / "c" / "0" / "0" / "0" / "0"
    if damage == "delete":
        chunk.unlink()
    elif damage == "truncate":
        chunk.write_bytes(chunk.read_bytes()[:10])
    else:
        (vol / "index.json").unlink()
    with ShareStore(tmp_path) as st:
        with pytest.raises(CorruptVolume, match="ph-mpvr"):
            st.check("ph-mpvr")
        with pytest.raises(CorruptVolume, match="ph-mpvr"):
            st.load("ph-mpvr")
        assert list(st.unavailable()) == ["ph-mpvr"]


def test_store_disk_full_leaves_nothing(tmp_path, shares, monkeypatch):
    import errno

    import sharecast.net.store as store_mod
    from sharecast.net import StoreFull

    real = store_mod.write_brick

    def half_then_full(*a):
        real(*a)  # something was written ...
        raise OSError(errno.ENOSPC, "No space left on device")  # ... then the disk filled

    monkeypatch.setattr(store_mod, "write_brick", half_then_full)
    with ShareStore(tmp_path, fsync=False) as st:
        with pytest.raises(StoreFull, match="nothing was stored"):
            st.commit(shares["mpvr"][0])
        assert st.ids() == [] and list((tmp_path / "tmp").iterdir()) == []
        assert list((tmp_path / "volumes").iterdir()) == []


def test_store_skips_unreadable_metadata(tmp_path, shares):
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(shares["msss"][0])
    (tmp_path / "volumes" / "ph-msss" / "zarr.json").write_text("{not json")
    with ShareStore(tmp_path) as st:
        assert st.ids() == [] and "ph-msss" in st.skipped


# -- manifest --------------------------------------------------------------------------


def _manifest(shares, key, **kw):
    svs = shares["mpvr"]
    ups = [
        UploadResult(
            f"http://127.0.0.1:{9000 + i}", f"dc{i + 1}", sv.x, 1, 0.1, f"{i:064x}", "ab" * 16, {}
        )
        for i, sv in enumerate(svs)
    ]
    return manifest_for(svs[0], svs[0].params, svs[0].volume_id, ups, key, **kw)


def test_manifest_signed_roundtrip_label_and_mode(tmp_path, shares):
    key = PrivateKey.generate("owner")
    m = _manifest(shares, key, label="Jane Doe head CT")
    path = m.save(tmp_path / "m.json")
    assert (path.stat().st_mode & 0o777) == 0o600
    back = Manifest.load(path)
    assert back == m and back.params.q == 2560000000013 and back.label == "Jane Doe head CT"
    assert back.verify(key.public) is back
    assert back.geometry.shape == shares["mpvr"][0].shape
    assert [d.id for d in back.datacenters] == [f"dc{i}" for i in range(1, 6)]
    assert back.sharing_nonce == "ab" * 16 and back.owner_key == key.id
    d = json.loads(path.read_text())
    assert d["signature"]["alg"] == "ed25519" and d["version"] == 2
    with pytest.raises(ManifestError, match="not by the owner key"):
        back.verify(PrivateKey.generate().public)


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: d["manifest"]["datacenters"][0].update(url="http://127.0.0.1:1"),
        lambda d: d["manifest"]["datacenters"][1].update(volume_sha256="f" * 64),
        lambda d: d["manifest"]["params"].update(k=2),
        lambda d: d["manifest"].update(volume_id="0" * 32),
        lambda d: d["manifest"].update(label="other"),
        lambda d: d["manifest"].update(sharing_nonce="cd" * 16),
        lambda d: d["manifest"]["geometry"].update(spacing=[1, 1, 2]),
        lambda d: d["manifest"]["datacenters"].reverse(),
    ],
)
def test_manifest_altered_or_unsigned_is_refused(tmp_path, shares, edit):
    key = PrivateKey.generate("owner")
    d = _manifest(shares, key, label="x").to_dict()
    edit(d)
    (tmp_path / "m.json").write_text(json.dumps(d))
    with pytest.raises(ManifestError, match="altered"):
        Manifest.load(tmp_path / "m.json").verify(key.public)
    d.pop("signature")
    (tmp_path / "m.json").write_text(json.dumps(d))
    with pytest.raises(ManifestError, match="not signed"):
        Manifest.load(tmp_path / "m.json").verify(key.public)


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.update(format="x"), "not a sharecast manifest"),
        (lambda d: d.update(version=1), "version"),
        (
            lambda d: d["datacenters"].__setitem__(1, {"url": "http://a:1", "x": 1, "id": "dcx"}),
            "repeat",
        ),
        (
            lambda d: d["datacenters"].__setitem__(1, {"url": "http://a:1", "x": 9, "id": "dc1"}),
            "repeat",
        ),
        (
            lambda d: d["datacenters"].__setitem__(0, {"url": "ftp://a", "x": 1, "id": "dc1"}),
            "https://host",
        ),
        (lambda d: d.update(datacenters=d["datacenters"][:2]), "k = 3"),
        (lambda d: d["params"].update(q=2560000000015), "prime"),
        (lambda d: d.update(volume_id="../x"), "volume id"),
        (lambda d: d.pop("geometry"), "geometry"),
        (lambda d: d["geometry"].update(spacing=[1, 0, 1]), "spacing"),
        (lambda d: d.update(sharing_nonce="xyz"), "sharing_nonce"),
    ],
)
def test_manifest_refuses(tmp_path, shares, edit, match):
    d = _manifest(shares, PrivateKey.generate()).to_dict()
    top = match in ("not a sharecast manifest", "version")
    edit(d if top else d["manifest"])
    (tmp_path / "m.json").write_text(json.dumps(d))
    with pytest.raises(ManifestError, match=match):
        Manifest.load(tmp_path / "m.json")


def test_volume_ids_are_random_and_carry_no_name():
    ids = {new_volume_id() for _ in range(1000)}
    assert len(ids) == 1000
    assert all(len(i) == 32 and int(i, 16) >= 0 for i in ids)  # 128 bits, hex


# -- tamper ----------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
@pytest.mark.parametrize("mode", ["pixels", "image", "shift"])
def test_tamper_alters_encodably_and_is_caught(rgba, shares, scheme, mode):
    cam = _cam(rgba)
    ims = [render_share(sv, cam) for sv in shares[scheme]]
    t = Tamperer(mode)
    bad = t(ims[1])
    changed = (bad.values != ims[1].values).any(axis=-1)
    assert changed.any()
    if mode == "pixels":
        assert changed.mean() < 0.05
    if mode in ("image", "shift"):
        assert changed.mean() > 0.95
    np.testing.assert_array_equal(bad.opacity, ims[1].opacity)
    back, _ = decode_image(encode_image(bad))  # still a valid wire share image
    np.testing.assert_array_equal(back.values, bad.values)
    if mode == "shift":  # consistent: the same constant for every frame
        again = t(ims[1])
        np.testing.assert_array_equal(again.values, bad.values)
    res = recover([ims[0], bad, *ims[2:]])
    assert res.tampered and res.guarantee.level == "detected"  # (3, 5): t = 0 by default
    if scheme == "mpvr":  # with the explicit assumption of one faulty datacenter
        res = recover([ims[0], bad, *ims[2:]], correct=1)
        assert res.named == (2,) and res.corrected and not res.verified
        np.testing.assert_array_equal(res.rgb, recover(ims).rgb)


# -- pool ------------------------------------------------------------------------------


def test_pool_bounds_and_queue_wait():
    pool = WorkerPool("test", max_pending=2, wait_s=0.3)
    gate = threading.Event()

    async def go():
        first = asyncio.ensure_future(pool.run(gate.wait, 5.0))
        await asyncio.sleep(0.05)
        second = asyncio.ensure_future(pool.run(lambda: 7))  # queued behind the first
        await asyncio.sleep(0.05)
        with pytest.raises(Refused, match="already admitted") as ei:
            await pool.run(lambda: 8)
        assert ei.value.status == 503 and ei.value.headers["Retry-After"]
        with pytest.raises(Refused, match="without starting"):
            await second  # waited 0.3 s without starting: withdrawn
        gate.set()
        assert await first is True
        assert await pool.run(lambda: 9) == 9

    asyncio.run(asyncio.wait_for(go(), 10))
    assert pool.pending == 0 and pool.refused == 2
    pool.shutdown()


def test_pool_passes_exceptions_and_runs_one_job_at_a_time():
    pool = WorkerPool("test", max_pending=8)
    lock = threading.Lock()
    state = {"now": 0, "most": 0}

    def job(i):
        with lock:
            state["now"] += 1
            state["most"] = max(state["most"], state["now"])
        time.sleep(0.01)
        with lock:
            state["now"] -= 1
        return i

    async def go():
        with pytest.raises(ZeroDivisionError):
            await pool.run(lambda: 1 / 0)
        return await asyncio.gather(*(pool.run(job, i) for i in range(6)))

    assert asyncio.run(asyncio.wait_for(go(), 10)) == list(range(6))
    assert state["most"] == 1  # never two renders in the kernels at once
    pool.shutdown()


# -- wire ------------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
@pytest.mark.parametrize("opacity", [True, False])
def test_image_size_exact_and_nonce_echo(rgba, shares, scheme, opacity):
    cam = _cam(rgba, 20)
    im = render_share(shares[scheme][2], cam, with_opacity=opacity, view_id="f-1")
    nonce = os.urandom(16)
    data = encode_image(im, with_opacity=opacity, nonce=nonce)
    assert len(data) == image_size(
        im.params,
        20,
        20,
        x=3,
        volume_id=im.volume_id,
        with_opacity=opacity,
        view_id="f-1",
        nonce=nonce,
        sharing_nonce=im.sharing_nonce,
        view_hash=im.view_hash,
    )
    back, h = decode_image(data)
    assert h.nonce == nonce and back.view_id == "f-1" and back.x == 3
    assert back.binding == im.binding and len(im.view_hash) == len(im.sharing_nonce) == 32
    np.testing.assert_array_equal(back.values, im.values)


# -- command line ------------------------------------------------------------------------


def test_cli_keys_new_writes_private_0600_and_public(tmp_path, capsys):
    from sharecast.cli import main

    assert main(["keys", "new", "--owner", "-o", str(tmp_path)]) == 0
    assert main(["keys", "new", "--client", "--name", "ward-7", "-o", str(tmp_path)]) == 0
    for name in ("owner", "ward-7"):
        assert ((tmp_path / f"{name}.key").stat().st_mode & 0o777) == 0o600
        assert (
            load_private_key(tmp_path / f"{name}.key").id
            == load_public_key(tmp_path / f"{name}.pub").id
        )
    out = capsys.readouterr().out
    assert "PRIVATE" not in out and "key id" in out
    assert main(["keys", "new", "--owner", "-o", str(tmp_path)]) == 2  # never overwritten
    assert "exists" in capsys.readouterr().err


def test_cli_datacenter_refuses_plain_http_off_loopback(tmp_path, capsys):
    from sharecast.cli import main

    key = PrivateKey.generate()
    (tmp_path / "o.pub").write_text(key.public.line() + "\n")
    (tmp_path / "c.pub").write_text(PrivateKey.generate().public.line() + "\n")
    args = [
        "datacenter",
        "--store",
        str(tmp_path / "s"),
        "--id",
        "dc1",
        "--owner-key",
        str(tmp_path / "o.pub"),
        "--client-keys",
        str(tmp_path / "c.pub"),
    ]
    assert main([*args, "--host", "0.0.0.0", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "refusing to serve plain HTTP" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(SystemExit):
        main([*args, "--max-image", "0"])  # numeric options are validated by argparse
    assert "must be >= 1" in capsys.readouterr().err


def test_client_refuses_share_images_bound_to_another_view_or_sharing(rgba, shares):
    """Issue 9.5: the share image's own header must carry the manifest's sharing nonce and
    the view hash of the camera and step asked for (a datacenter rendering another view, or
    from another sharing, is left out, not blamed as tampering)."""
    import dataclasses

    import httpx

    from sharecast.net import Client
    from sharecast.render import Camera

    owner, client_key = PrivateKey.generate("owner"), PrivateKey.generate("client")
    m = _manifest(shares, owner)
    by_port = {9000 + i: (d, shares["mpvr"][i]) for i, d in enumerate(m.datacenters)}

    def handler(request: httpx.Request) -> httpx.Response:
        entry, sv = by_port[request.url.port]
        body = json.loads(request.content)
        cam = Camera.from_dict(body["camera"])
        nonce = "ab" * 16 if entry.x != 4 else "cd" * 16  # share 4: another sharing
        if entry.x == 3:  # another view, same size
            cam = dataclasses.replace(cam, eye=tuple(v + 0.5 for v in cam.eye))
        im = render_share(
            dataclasses.replace(sv, sharing_nonce=nonce),
            cam,
            step=body["step"],
            with_opacity=body["opacity"],
        )
        data = encode_image(im, with_opacity=body["opacity"], nonce=bytes.fromhex(body["nonce"]))
        headers = {
            "x-sharecast-volume-digest": entry.volume_sha256,
            "x-sharecast-sharing-nonce": "ab" * 16,
            "x-sharecast-datacenter": entry.id,
        }
        return httpx.Response(200, content=data, headers=headers)

    with Client(
        m, key=client_key, owner_key=owner.public, transport=httpx.MockTransport(handler)
    ) as c:
        v = c.view(_cam(rgba, 16), mode="verify")
    st = {r.x: (r.status, r.detail) for r in v.reports}
    assert st[3][0] == "invalid" and "another view" in st[3][1]
    assert st[4][0] == "wrong volume" and "another sharing" in st[4][1]
    assert v.answered == (1, 2, 5) and v.tampering == ()
    assert v.guarantee.level == "unchecked"  # three valid images of a (3, 5) sharing
