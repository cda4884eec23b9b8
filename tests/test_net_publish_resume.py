"""Streamed, resumable publish with real datacenter processes.

A datacenter killed mid-upload keeps the bytes it received (``tmp/resume/``); after its
restart ``publish --resume`` sends only the rest and the published volume views like the
in-process recovery. A datacenter that refuses for good (413) makes the publish roll back
on every datacenter — nothing stored, nothing kept — so a retry with the same id succeeds
(no 409).
"""

from __future__ import annotations

import hashlib

import httpx
import numpy as np
import pytest

from sharecast.classify import classify
from sharecast.net import Client, Signer, UploadError, publish, start_datacenters
from sharecast.net.owner import resume
from sharecast.net.transport import ssl_context
from sharecast.render import orbit, render
from sharecast.volume import shepp_logan_phantom


@pytest.fixture(scope="module")
def rgba():
    return classify(shepp_logan_phantom(112), "colour-coded")


def _stored(dcs) -> list[list[str]]:
    """Volume ids each datacenter lists."""
    signer = Signer(dcs.owner_key)
    out = []
    with httpx.Client(timeout=30, verify=ssl_context(dcs.ca)) as http:
        for dc, url in zip(dcs.ids, dcs.urls, strict=True):
            target = f"{url}/v1/volumes"
            h = signer.headers("GET", target, dc, hashlib.sha256(b"").digest())
            out.append(
                sorted(v["volume_id"] for v in http.get(target, headers=h).json()["volumes"])
            )
    return out


def _partials(p) -> list:
    d = p.store / "tmp" / "resume"
    return sorted(d.glob("*.part")) if d.is_dir() else []


def test_killed_datacenter_resumes_where_it_stopped(tmp_path, rgba):
    dcs = start_datacenters(3, tmp_path / "dcs", timeout=180)
    try:
        victim = dcs[1]
        killed = {}

        def progress(task, done, total):  # kill datacenter 2 once it has most of its share
            if victim.url in task and not killed and done >= 0.7 * total:
                parts = _partials(victim)
                if parts and parts[0].stat().st_size > 0:
                    killed["at"] = parts[0].stat().st_size
                    victim.kill()

        spool = tmp_path / "m.json.publish"
        with pytest.raises(UploadError) as e:
            publish(
                rgba, dcs.endpoints, key=dcs.owner_key, ca=dcs.ca, k=2,
                manifest_path=tmp_path / "m.json", progress=progress, volume_id="big",
            )  # fmt: skip
        assert killed, "the victim was never killed mid-upload"
        err = e.value
        assert err.resume == str(spool) and "--resume" in str(err) and not err.refused
        assert (spool / "publish.json").is_file()
        kept = _partials(victim)
        assert len(kept) == 1 and kept[0].stat().st_size >= killed["at"]
        offset = kept[0].stat().st_size
        victim.restart(timeout=180)
        assert _partials(victim) and _partials(victim)[0].stat().st_size == offset
        res = resume(spool, key=dcs.owner_key, ca=dcs.ca, progress=False)
        assert not spool.exists() and res.manifest_path == tmp_path / "m.json"
        up = {u.datacenter: u for u in res.uploads}
        assert up[victim.id].seconds > 0  # it was sent (the rest of it), the others not again
        assert not _partials(victim)
        assert _stored(dcs) == [["big"], ["big"], ["big"]]
        # the resumed volume views exactly like the in-process recovery of the same shares
        cam = orbit(rgba.alpha.shape, rgba.spacing, rgba.origin, azimuth=30, elevation=15,
                    width=48, height=48)  # fmt: skip
        with Client(
            tmp_path / "m.json", key=dcs.client_key, owner_key=dcs.owner_public, ca=dcs.ca
        ) as c:
            v = c.view(cam)
        plain = render(rgba, cam, tau=res.manifest.params.tau)
        assert v.verified
        assert np.abs(v.rgb.astype(int) - plain.rgb.astype(int)).max() <= 1
    finally:
        dcs.stop()


def test_refusal_rolls_back_everywhere_and_retry_succeeds(tmp_path, rgba):
    dcs = start_datacenters(3, tmp_path / "dcs", timeout=180, extra_args=["--max-upload-mb", "1"])
    try:
        with pytest.raises(UploadError) as e:
            publish(
                rgba, dcs.endpoints, key=dcs.owner_key, ca=dcs.ca, k=2,
                manifest_path=tmp_path / "m.json", progress=False, volume_id="vol",
            )  # fmt: skip
        err = e.value
        assert err.refused and err.rolled_back is not None and "413" in str(err)
        assert "rolled back" in str(err)
        assert _stored(dcs) == [[], [], []]
        assert all(not _partials(p) for p in dcs)
        assert not (tmp_path / "m.json.publish").exists()
        for p in dcs:  # the same datacenters without the cap
            p.extra_args = ()
        for p in dcs:
            p.restart(timeout=180)
        res = publish(
            rgba, dcs.endpoints, key=dcs.owner_key, ca=dcs.ca, k=2,
            manifest_path=tmp_path / "m.json", progress=False, volume_id="vol",
        )  # fmt: skip
        assert _stored(dcs) == [["vol"], ["vol"], ["vol"]] and res.manifest.volume_id == "vol"
    finally:
        dcs.stop()


class _RecordingProxy:
    """A loopback TCP proxy in front of one datacenter process that records every byte
    the datacenter receives (plain HTTP, so the bytes are the requests themselves)."""

    def __init__(self, upstream_port: int) -> None:
        import socket
        import threading

        self.received = bytearray()
        self._up = upstream_port
        self._srv = socket.create_server(("127.0.0.1", 0))
        self.port = self._srv.getsockname()[1]
        self._lock = threading.Lock()
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        import socket
        import threading

        while True:
            try:
                c, _ = self._srv.accept()
            except OSError:
                return
            u = socket.create_connection(("127.0.0.1", self._up))
            threading.Thread(target=self._pump, args=(c, u, True), daemon=True).start()
            threading.Thread(target=self._pump, args=(u, c, False), daemon=True).start()

    def _pump(self, a, b, record: bool) -> None:
        try:
            while data := a.recv(1 << 16):
                if record:
                    with self._lock:
                        self.received += data
                b.sendall(data)
        except OSError:
            pass
        finally:
            for s in (a, b):
                try:
                    s.shutdown(2)
                except OSError:
                    pass

    def close(self) -> None:
        self._srv.close()


def test_zero_opacity_bricks_never_reach_a_datacenter(tmp_path):
    """Sparse publish: the bytes a real datacenter process receives hold exactly the
    present bricks (those with opacity > 0 within one voxel), nothing of the others, and
    its store holds only those bricks."""
    from sharecast.classify import RGBAVolume
    from sharecast.volume.bricks import BrickGrid
    from sharecast.wire import ShareVolumeDecoder

    ph = classify(shepp_logan_phantom(60), "colour-coded")
    rgb = np.zeros((64, 130, 140, 3), np.uint8)  # empty margins: many absent bricks
    alpha = np.zeros((64, 130, 140), np.float32)
    rgb[2:62, 66:126, 70:130] = ph.rgb
    alpha[2:62, 66:126, 70:130] = ph.alpha
    rgba = RGBAVolume(rgb, alpha)
    dcs = start_datacenters(3, tmp_path / "dcs", tls=False, timeout=180)
    proxy = _RecordingProxy(dcs[0].port)
    try:
        eps = [f"{dcs.ids[0]}=http://127.0.0.1:{proxy.port}", *dcs.endpoints[1:]]
        res = publish(
            rgba, eps, key=dcs.owner_key, k=2, manifest_path=tmp_path / "m.json",
            progress=False, sparse=True, volume_id="sparse",
        )  # fmt: skip
        raw = bytes(proxy.received)
        start = raw.index(b"PUT /v1/volumes/sparse")
        body = raw[raw.index(b"\r\n\r\n", start) + 4 :]
        dec = ShareVolumeDecoder()
        got = [b.index for b in dec.feed(body[: res.uploads[0].nbytes])]
        h = dec.finish()
        grid = BrickGrid(rgba.shape, h.brick_size)
        occ = grid.occupancy(np.rint(alpha.astype(np.float64) * 255).astype(np.uint8))
        assert 0 < occ.sum() < occ.size // 2
        assert got == list(grid.present_indices(occ))
        assert h.total_size == res.uploads[0].nbytes == len(body)  # nothing else was sent
        for idx in grid.indices():  # every received brick has opacity within one voxel
            if idx not in got:
                (z0, z1), (y0, y1), (x0, x1) = grid.bounds(idx)
                box = alpha[max(0, z0 - 1) : z1 + 1, max(0, y0 - 1) : y1 + 1,
                            max(0, x0 - 1) : x1 + 1]  # fmt: skip
                assert not box.any()
        vol = dcs[0].store / "volumes" / "sparse" / "values" / "c"
        stored = {
            tuple(int(p) for p in f.relative_to(vol).parts[:3])
            for f in vol.rglob("*")
            if f.is_file() and len(f.relative_to(vol).parts) == 4
        }
        assert stored == set(got)
    finally:
        proxy.close()
        dcs.stop()
