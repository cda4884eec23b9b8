"""The client's interactive API (issue 10): datacenter order (``prefer``/``avoid``), a report
per datacenter as its answer arrives (``on_report``), latest-request-wins (``channel``), and
the datacenter withdrawing a queued render whose client went away. In process: an httpx
mock transport answers with real share images; the pool is driven directly."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import threading
import time

import httpx
import pytest

from sharecast.classify import classify
from sharecast.net import (
    AsyncClient,
    PrivateKey,
    Superseded,
    UploadResult,
    manifest_for,
)
from sharecast.net.pool import WorkerPool
from sharecast.net.wireio import encode_image
from sharecast.render import Camera, ViewOptions, orbit
from sharecast.schemes import default_params, render_share, share_volume
from sharecast.volume import shepp_logan_phantom

NONCE = "ab" * 16


@pytest.fixture(scope="module")
def rgba():
    return classify(shepp_logan_phantom(24), "colour-coded")


@pytest.fixture(scope="module")
def shares(rgba):
    svs = share_volume(rgba, default_params("mpvr"), volume_id="interactive")
    return [dataclasses.replace(sv, sharing_nonce=NONCE) for sv in svs]


def _cam(rgba, size=16, az=30.0):
    return orbit(
        rgba.alpha.shape,
        rgba.spacing,
        rgba.origin,
        azimuth=az,
        elevation=15,
        width=size,
        height=size,
    )


def _manifest(svs, key):
    ups = [
        UploadResult(
            f"http://127.0.0.1:{9000 + i}", f"dc{i + 1}", sv.x, 1, 0.1, f"{i:064x}", NONCE, {}
        )
        for i, sv in enumerate(svs)
    ]
    return manifest_for(svs[0], svs[0].params, svs[0].volume_id, ups, key)


class Datacenters:
    """Five mock datacenters answering with real share images; per-share delays, failures
    and gates; every request recorded as (share index, camera width, options)."""

    def __init__(self, svs, m) -> None:
        self.by_port = {9000 + i: (d, svs[i]) for i, d in enumerate(m.datacenters)}
        self.delay: dict[int, float] = {}
        self.fail: set[int] = set()
        self.gate: dict[int, asyncio.Event] = {}
        self.asked: list[tuple[int, int, dict | None]] = []

    async def handler(self, request: httpx.Request) -> httpx.Response:
        entry, sv = self.by_port[request.url.port]
        body = json.loads(request.content)
        cam = Camera.from_dict(body["camera"])
        self.asked.append((entry.x, cam.width, body.get("options")))
        if entry.x in self.gate:
            await self.gate[entry.x].wait()
        await asyncio.sleep(self.delay.get(entry.x, 0.0))
        if entry.x in self.fail:
            return httpx.Response(500, json={"detail": "broken on purpose"})
        kw = {"options": ViewOptions.from_dict(body["options"])} if body.get("options") else {}
        im = render_share(sv, cam, step=body["step"], with_opacity=body["opacity"], **kw)
        data = encode_image(im, with_opacity=body["opacity"], nonce=bytes.fromhex(body["nonce"]))
        headers = {
            "x-sharecast-volume-digest": entry.volume_sha256,
            "x-sharecast-sharing-nonce": NONCE,
            "x-sharecast-datacenter": entry.id,
        }
        return httpx.Response(200, content=data, headers=headers)


def _client(shares):
    owner, key = PrivateKey.generate("owner"), PrivateKey.generate("client")
    m = _manifest(shares, owner)
    dcs = Datacenters(shares, m)
    c = AsyncClient(m, key=key, owner_key=owner.public, transport=httpx.MockTransport(dcs.handler))
    return c, dcs


def test_order_prefer_avoid_and_recent_failures(shares, rgba):
    async def go():
        c, dcs = _client(shares)
        assert [d.x for d in c.order()] == [1, 2, 3, 4, 5]
        assert [d.x for d in c.order(prefer=[4, 2])] == [4, 2, 1, 3, 5]
        assert [d.x for d in c.order(prefer=[4], avoid={1, 4})] == [2, 3, 5, 4, 1]
        dcs.fail = {2}
        res = await c.view(_cam(rgba), mode="fast", avoid={1})
        # asked 2, 3, 4 (1 avoided); 2 failed, so 5 was asked in its place
        assert [x for x, _, _ in dcs.asked] == [2, 3, 4, 5]
        assert res.answered == (3, 4, 5)
        # the failed one now comes after the others, before the avoided one
        assert [d.x for d in c.order(avoid={1})] == [3, 4, 5, 2, 1]
        await c.aclose()

    asyncio.run(go())


def test_on_report_tells_each_answer_as_it_arrives(shares, rgba):
    async def go():
        c, dcs = _client(shares)
        dcs.delay = {1: 0.3, 2: 0.0, 3: 0.1, 4: 0.2, 5: 0.0}
        dcs.fail = {5}
        seen: list[tuple[int, str, float]] = []
        t0 = time.perf_counter()
        res = await c.view(
            _cam(rgba),
            mode="verify",
            on_report=lambda r: seen.append((r.x, r.status, time.perf_counter() - t0)),
        )
        order = [x for x, _, _ in seen]
        assert sorted(order) == [1, 2, 3, 4, 5]
        assert order.index(3) < order.index(4) < order.index(1)  # in the order they came
        status = {x: s for x, s, _ in seen}
        assert status[5] == "error" and all(status[x] == "ok" for x in (1, 2, 3, 4))
        when = {x: t for x, _, t in seen}
        assert when[3] < 0.3 <= when[1]  # told before the slowest one was in
        assert {r.x: r.status for r in res.reports} == status
        await c.aclose()

    asyncio.run(go())


def test_channel_latest_request_wins(shares, rgba):
    async def go():
        c, dcs = _client(shares)
        dcs.gate = {x: asyncio.Event() for x in (1, 2, 3, 4, 5)}
        first = asyncio.ensure_future(c.view(_cam(rgba, az=10), mode="fast", channel="drag"))
        other = asyncio.ensure_future(c.view(_cam(rgba, az=20), mode="fast", channel="other"))
        await asyncio.sleep(0.05)
        second = asyncio.ensure_future(c.view(_cam(rgba, az=30), mode="fast", channel="drag"))
        await asyncio.sleep(0.05)
        with pytest.raises(Superseded, match="drag"):
            await first  # stale: dropped, not queued
        for g in dcs.gate.values():
            g.set()
        res, res_other = await second, await other
        assert res.camera == _cam(rgba, az=30) and res_other.camera == _cam(rgba, az=20)
        assert not c._channels  # nothing left registered
        # a view cancelled from outside (not superseded) stays a plain cancellation
        dcs.gate = {1: asyncio.Event()}
        t = asyncio.ensure_future(c.view(_cam(rgba), mode="fast", channel="drag"))
        await asyncio.sleep(0.05)
        t.cancel()
        with pytest.raises(asyncio.CancelledError):
            await t
        await c.aclose()

    asyncio.run(go())


def test_pool_withdraws_a_queued_job_whose_caller_went_away():
    pool = WorkerPool("test", max_pending=4)
    gate = threading.Event()
    ran: list[int] = []

    async def go():
        first = asyncio.ensure_future(pool.run(gate.wait, 5.0))
        await asyncio.sleep(0.05)
        queued = asyncio.ensure_future(pool.run(ran.append, 2))
        await asyncio.sleep(0.05)
        queued.cancel()  # its client disconnected before the job started
        with pytest.raises(asyncio.CancelledError):
            await queued
        gate.set()
        assert await first is True
        assert await pool.run(ran.append, 3) is None

    asyncio.run(asyncio.wait_for(go(), 10))
    assert ran == [3] and pool.withdrawn == 1 and pool.pending == 0
    pool.shutdown()


def test_datacenter_withdraws_a_queued_render_whose_client_went_away(tmp_path, rgba, shares):
    """A render request waits behind a busy render thread; its client goes away (the
    connection closes, as when a stale fast frame is cancelled): the datacenter withdraws
    it from the queue instead of rendering it for nobody."""
    from _netkit import Creds, ThreadServer, sign

    from sharecast.schemes.files import encode_volume

    creds = Creds.make(tmp_path)
    s = ThreadServer(tmp_path / "dc", creds)
    try:
        r = s.request("PUT", "/v1/volumes/interactive", creds.owner, encode_volume(shares[0]))
        assert r.status_code == 201, r.text
        pool = s.dc.renders
        gate = threading.Event()
        blocker = pool._executor.submit(gate.wait, 30)  # occupy the one render thread
        body = json.dumps({"camera": _cam(rgba, 24).to_dict()}).encode()
        url = f"{s.url}/v1/volumes/interactive/render"

        async def go():
            async with httpx.AsyncClient(timeout=30) as c:
                headers = {
                    **sign(creds.client, "POST", url, s.id, body),
                    "content-type": "application/json",
                }
                t = asyncio.ensure_future(c.post(url, headers=headers, content=body))
                for _ in range(1000):
                    if pool.pending == 1:  # admitted, queued behind the blocker
                        break
                    await asyncio.sleep(0.01)
                assert pool.pending == 1 and pool.withdrawn == 0
                t.cancel()  # the client goes away
                for _ in range(1000):
                    if pool.withdrawn == 1:
                        break
                    await asyncio.sleep(0.01)

        asyncio.run(asyncio.wait_for(go(), 30))
        assert pool.withdrawn == 1 and pool.pending == 0  # withdrawn, never rendered
        completed = pool.completed
        gate.set()
        blocker.result(30)
        r = s.request(
            "POST",
            "/v1/volumes/interactive/render",
            creds.client,
            body,
            headers={"content-type": "application/json"},
        )
        assert r.status_code == 200
        assert pool.completed == completed + 1  # only the new one ran
    finally:
        s.stop()
