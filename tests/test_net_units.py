"""sharecast.net pieces without a server: tokens, store, manifest, tamper, pool, wire sizes."""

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
    ShareStore,
    StoreLocked,
    Tokens,
    VolumeExists,
    VolumeNotFound,
    manifest_for,
)
from sharecast.net.auth import AuthFailure, authorize, bearer, parse_bearer
from sharecast.net.owner import default_volume_id
from sharecast.net.pool import Busy, WorkerPool
from sharecast.net.tamper import Tamperer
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


# -- tokens ----------------------------------------------------------------------------


def test_tokens_validate_and_hide():
    t = Tokens.generate()
    assert t.owner != t.client and len(t.owner) >= 40
    assert t.owner not in repr(t) and t.client not in repr(t)
    with pytest.raises(ConfigError, match="differ"):
        Tokens("a" * 20, "a" * 20)
    with pytest.raises(ConfigError, match="16..512"):
        Tokens("short", "b" * 20)
    with pytest.raises(ConfigError, match="non-empty string"):
        Tokens("has space in it !!!!", "b" * 20)


def test_tokens_resolve_options_win_over_env():
    env = {"SHARECAST_OWNER_TOKEN": "o" * 20, "SHARECAST_CLIENT_TOKEN": "c" * 20}
    t = Tokens.resolve(env=env)
    assert (t.owner, t.client) == ("o" * 20, "c" * 20)
    t = Tokens.resolve(owner="p" * 20, env=env)
    assert t.owner == "p" * 20
    with pytest.raises(ConfigError, match="SHARECAST_CLIENT_TOKEN"):
        Tokens.resolve(env={"SHARECAST_OWNER_TOKEN": "o" * 20})


@pytest.mark.parametrize(
    "header, role, status",
    [
        (None, "owner", 401),
        ("", "client", 401),
        ("Basic abc", "client", 401),
        ("Bearer", "client", 401),
        ("Bearer wrong-token-wrong-token", "client", 401),
        ("Bearer OWNER", "client", 403),
        ("Bearer CLIENT", "owner", 403),
    ],
)
def test_authorize_refusals(header, role, status):
    t = Tokens("O" * 24, "C" * 24)
    if header:
        header = header.replace("OWNER", t.owner).replace("CLIENT", t.client)
    with pytest.raises(AuthFailure) as ei:
        authorize(header, t, role)
    assert ei.value.status == status and ei.value.detail


def test_authorize_accepts_own_role():
    t = Tokens.generate()
    authorize(bearer(t.owner)["Authorization"], t, "owner")
    authorize(f"bearer   {t.client}  ", t, "client")
    assert parse_bearer("Bearer a b") is None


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
        with pytest.raises(CorruptVolume, match="checksum"):
            st.load("ph-mpvr")


def test_store_skips_unreadable_metadata(tmp_path, shares):
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(shares["msss"][0])
    (tmp_path / "volumes" / "ph-msss" / "zarr.json").write_text("{not json")
    with ShareStore(tmp_path) as st:
        assert st.ids() == [] and "ph-msss" in st.skipped


# -- manifest --------------------------------------------------------------------------


def test_manifest_roundtrip_no_token_by_default(tmp_path, shares):
    urls = [f"http://127.0.0.1:{9000 + i}" for i in range(5)]
    m = manifest_for(shares["mpvr"], urls)
    path = m.save(tmp_path / "m.json")
    text = path.read_text()
    assert "token" not in text
    back = Manifest.load(path)
    assert back == m and back.params.q == 2560000000013
    assert back.geometry.shape == shares["mpvr"][0].shape
    tok = Tokens.generate().client
    m2 = manifest_for(shares["mpvr"], urls, client_token=tok)
    p2 = m2.save(tmp_path / "m2.json")
    assert (p2.stat().st_mode & 0o777) == 0o600 and tok not in repr(m2)
    assert Manifest.load(p2).client_token == tok


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.update(format="x"), "not a sharecast manifest"),
        (lambda d: d.update(version=9), "version"),
        (lambda d: d["datacenters"].__setitem__(1, {"url": "http://a:1", "x": 1}), "repeat"),
        (lambda d: d["datacenters"].__setitem__(0, {"url": "ftp://a", "x": 1}), "http://host"),
        (lambda d: d.update(datacenters=d["datacenters"][:2]), "k = 3"),
        (lambda d: d["params"].update(q=2560000000015), "prime"),
        (lambda d: d.update(volume_id="../x"), "volume id"),
        (lambda d: d.pop("geometry"), "geometry"),
        (lambda d: d["geometry"].update(spacing=[1, 0, 1]), "spacing"),
    ],
)
def test_manifest_refuses(tmp_path, shares, edit, match):
    urls = [f"http://127.0.0.1:{9000 + i}" for i in range(5)]
    d = manifest_for(shares["mpvr"], urls).to_dict()
    edit(d)
    (tmp_path / "m.json").write_text(json.dumps(d))
    with pytest.raises(ManifestError, match=match):
        Manifest.load(tmp_path / "m.json")


def test_default_volume_id():
    assert default_volume_id("/data/CT head.nii.gz") == "CT-head"
    assert default_volume_id("bonsai_256x256x256_uint8.raw.gz") == "bonsai_256x256x256_uint8"
    assert default_volume_id("...") == "volume"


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
    assert res.tampered
    if scheme == "mpvr":
        assert res.named == (2,) and res.verified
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
        with pytest.raises(Busy, match="already admitted"):
            await pool.run(lambda: 8)
        with pytest.raises(Busy, match="without starting"):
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
    )
    back, h = decode_image(data)
    assert h.nonce == nonce and back.view_id == "f-1" and back.x == 3
    np.testing.assert_array_equal(back.values, im.values)
