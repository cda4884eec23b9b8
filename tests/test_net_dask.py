"""A datacenter on a real Dask cluster (``distributed.LocalCluster``, 2 worker processes):
share images through HTTP equal a single-node datacenter's, bricks spread over both
workers, and a worker killed during a frame gives a correct image or a clear 503."""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import numpy as np
import pytest
from _netkit import LIMITS, Creds, ThreadServer

distributed = pytest.importorskip("distributed")

from sharecast.classify import classify  # noqa: E402
from sharecast.net.dask_backend import DaskBackend, DaskDatacenter, parse_local  # noqa: E402
from sharecast.net.wireio import decode_image  # noqa: E402
from sharecast.render import look_at, orbit, render  # noqa: E402
from sharecast.render._loop import segment_size  # noqa: E402
from sharecast.schemes import default_params, recover, render_share, share_volume  # noqa: E402
from sharecast.schemes.files import encode_volume  # noqa: E402
from sharecast.volume import shepp_logan_phantom  # noqa: E402

BRICK = 8  # small bricks: a 32³ phantom has 64 of them


@pytest.fixture(scope="module")
def creds(tmp_path_factory):
    return Creds.make(tmp_path_factory.mktemp("keys"))


@pytest.fixture(scope="module")
def rgba():
    return classify(shepp_logan_phantom(32), "colour-coded")


@pytest.fixture(scope="module")
def shares(rgba):
    return {
        "mp": share_volume(rgba, default_params("mpvr", k=2, n=3), volume_id="mp"),
        "ms": share_volume(rgba, default_params("msss", k=2, n=3), volume_id="ms"),
    }


@pytest.fixture(scope="module")
def client():
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as c,
    ):
        yield c


@pytest.fixture(scope="module")
def servers(tmp_path_factory, creds, shares, client):
    """dc-a on the cluster (share 1), dc-b single node (share 1), dc-c single node (share 2)."""
    root = tmp_path_factory.mktemp("dcs")
    dask_dc = DaskDatacenter(
        root / "a", backend=DaskBackend(client=client), brick=BRICK, limits=LIMITS, fsync=False
    )
    out = {}
    try:
        out["a"] = ThreadServer(root / "a", creds, "dc-a", datacenter=dask_dc)
        out["b"] = ThreadServer(root / "b", creds, "dc-b")
        out["c"] = ThreadServer(root / "c", creds, "dc-c")
        for vid, svs in shares.items():
            for name, sv in (("a", svs[0]), ("b", svs[0]), ("c", svs[1])):
                r = out[name].request("PUT", f"/v1/volumes/{vid}", creds.owner, encode_volume(sv))
                assert r.status_code == 201, r.text
        yield out
    finally:
        for s in out.values():
            s.stop()


def _cams(rgba, size=40):
    g = rgba.alpha.shape
    near = look_at((4.0, -150.0, 8.0), (0.0, 0.0, 0.0), width=size, height=size, fov_y=90.0)
    return [
        orbit(g, rgba.spacing, rgba.origin, azimuth=30, elevation=15, width=size, height=size),
        orbit(g, rgba.spacing, rgba.origin, azimuth=210, elevation=-40, width=size, height=size,
              projection="parallel"),
        near,
    ]  # fmt: skip


def _view(server, creds, vid, cam, timeout=60):
    body = json.dumps({"camera": cam.to_dict()}).encode()
    return server.request(
        "POST", f"/v1/volumes/{vid}/render", creds.client, body,
        headers={"content-type": "application/json"}, timeout=timeout,
    )  # fmt: skip


def test_parse_local():
    assert parse_local("local:3") == 3
    for bad in ("local:", "local:0", "local:x", "local:65"):
        with pytest.raises(ValueError, match="local:N"):
            parse_local(bad)


def test_dask_datacenter_equals_single_node(servers, creds, rgba, shares, client):
    a = servers["a"]
    health = a.request("GET", "/v1/health", None).json()
    assert health["dask"]["workers"] == 2 and health["status"] == "ok"
    for cam in _cams(rgba):
        ims = {}
        for name, s in servers.items():
            r = _view(s, creds, "mp", cam)
            assert r.status_code == 200, r.text
            ims[name] = decode_image(r.content)[0]
        assert np.array_equal(ims["a"].values, ims["b"].values)
        assert np.array_equal(ims["a"].opacity, ims["b"].opacity)
        assert ims["a"].binding == ims["b"].binding
        via_cluster, single = recover([ims["a"], ims["c"]]), recover([ims["b"], ims["c"]])
        assert np.array_equal(via_cluster.rgb, single.rgb)
        plain = render(rgba, cam, tau=shares["mp"][0].params.tau)
        assert np.abs(via_cluster.rgb.astype(int) - plain.rgb).max() <= 1
        assert (plain.alpha > 0).mean() > 0.2
        # SR-MSSS (float): equal to the single pass with the same brick segments
        r = _view(a, creds, "ms", cam)
        assert r.status_code == 200, r.text
        with segment_size(BRICK):
            ref = render_share(shares["ms"][0], cam)
        assert np.array_equal(decode_image(r.content)[0].values, ref.values)
    # the bricks are spread over both workers, each brick on one
    where = a.dc.volumes.remote("mp").where()
    assert len(where) == len(a.dc.volumes.remote("mp").present) > 8
    assert {w for ws in where.values() for w in ws} == set(a.dc.backend.workers())


def test_worker_killed_during_a_frame(servers, creds, rgba, shares, client):
    a = servers["a"]
    cam = _cams(rgba, size=160)[0]
    want = render_share(shares["mp"][0], cam).values
    pids = client.run(os.getpid)
    outcome: dict[str, object] = {}
    killed = None
    for _attempt in range(6):
        t = threading.Thread(target=lambda: outcome.update(r=_view(a, creds, "mp", cam, 120)))
        t.start()
        deadline = time.monotonic() + 60
        while killed is None and t.is_alive() and time.monotonic() < deadline:
            busy = {
                w: keys
                for w, keys in client.processing().items()
                if any("sharecast-render" in str(k) for k in keys)
            }
            if busy:
                killed = sorted(busy)[0]
                os.kill(pids[killed], signal.SIGKILL)
            time.sleep(0.002)
        t.join(150)
        r = outcome["r"]
        if killed is not None:
            break
        assert r.status_code == 200 and np.array_equal(decode_image(r.content)[0].values, want)
    assert killed is not None, "no frame was ever seen on a worker"
    assert r.status_code in (200, 503), r.text
    if r.status_code == 200:  # retried elsewhere: the very same bits
        assert np.array_equal(decode_image(r.content)[0].values, want)
    else:
        assert "cluster" in r.json()["detail"] or "cluster" in r.text
    # the next frame is correct (on the survivor, or the restarted worker)
    r2 = _view(a, creds, "mp", cam, 120)
    assert r2.status_code == 200, r2.text
    assert np.array_equal(decode_image(r2.content)[0].values, want)
    client.wait_for_workers(2, timeout=120)


def test_local_workers_share_the_render_threads():
    """``local:N`` bounds each worker's engine to ⌊threads / N⌋ ≥ 1 render threads, so the
    N worker processes do not oversubscribe the datacenter's cores."""
    from sharecast import engine

    def worker_threads() -> int:
        from sharecast import engine as e

        return e.threads()

    backend = DaskBackend("local:2")
    try:
        got = backend.client.run(worker_threads)
    finally:
        backend.close()
    assert len(got) == 2
    assert set(got.values()) == {max(1, engine.threads() // 2)}
