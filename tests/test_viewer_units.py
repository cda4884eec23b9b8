"""Viewer parts without a network: camera state, adaptive quality, status and guarantee,
access checks, and the interactive loop (latest request wins) against a scripted client."""

from __future__ import annotations

import asyncio
import math
from types import SimpleNamespace

import numpy as np
import pytest
from starlette.applications import Starlette
from starlette.responses import PlainTextResponse
from starlette.routing import Route, WebSocketRoute
from starlette.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from sharecast.net import DatacenterReport, ViewResult
from sharecast.render import INTERACTIVE_TAU, ClipPlane, ViewOptions, orbit
from sharecast.schemes import Recovery, XRayRecovery
from sharecast.schemes._xray_view import auto_window
from sharecast.viewer.access import Access, AccessMiddleware
from sharecast.viewer.camera import ViewState, named_view
from sharecast.viewer.quality import AdaptiveQuality
from sharecast.viewer.session import Session, Settings
from sharecast.viewer.status import StatusBoard, guarantee_of

SHAPE, SPACING, ORIGIN = (40, 50, 60), (1.0, 0.8, 2.0), (-5.0, 3.0, 1.0)


# -- camera -----------------------------------------------------------------------------------


def _close(a, b, tol=1e-9):
    return np.allclose(np.asarray(a, float), np.asarray(b, float), atol=tol)


def test_view_state_reproduces_the_orbit_camera():
    cam = orbit(SHAPE, SPACING, ORIGIN, azimuth=30, elevation=15, width=64, height=48)
    st = ViewState.from_camera(cam)
    back = st.camera(64, 48)
    assert _close(back.eye, cam.eye) and _close(back.target, cam.target)
    for a, b in zip(back.basis(), cam.basis(), strict=True):
        assert _close(a, b)
    small = st.camera(16, 12)  # the fast frame of the same view: same rays, fewer of them
    assert small.eye == back.eye and small.target == back.target and small.up == back.up


def test_orbit_zoom_pan_roll_are_rigid_and_invertible():
    st = ViewState.from_camera(orbit(SHAPE, SPACING, ORIGIN, azimuth=10, elevation=20))
    up = np.array([0.0, 0.0, 1.0])
    full = st
    for _ in range(8):
        full = full.orbit(45.0, 0.0, up)
    assert _close(full.forward, st.forward, 1e-9) and _close(full.up, st.up, 1e-9)
    moved = st.orbit(37.0, -12.0, up)
    f, u = np.array(moved.forward), np.array(moved.up)
    assert math.isclose(np.linalg.norm(f), 1) and abs(f @ u) < 1e-12
    assert not _close(moved.forward, st.forward, 1e-3)
    assert math.isclose(st.zoom(2.0).distance, st.distance / 2)
    assert math.isclose(st.zoom(2.0).half_height, st.half_height / 2)
    assert _close(st.pan(0.3, -0.2).pan(-0.3, 0.2).target, st.target)
    r = np.cross(st.forward, st.up)
    assert _close(st.roll(90.0).up, -r) or _close(st.roll(90.0).up, r)
    assert _close(st.roll(90.0).roll(-90.0).up, st.up)
    with pytest.raises(ValueError):
        st.zoom(0.0)


def test_named_views_follow_the_patient_frame():
    st = ViewState.from_camera(orbit(SHAPE, SPACING, ORIGIN))
    ant = named_view(st, "anterior", "LPS")  # LPS: anterior is -y
    eye = np.array(ant.camera(8, 8).eye)
    assert eye[1] < ant.target[1] and _close(ant.up, (0, 0, 1))
    assert _close(named_view(st, "anterior", "RAS").forward, (0, -1, 0))
    sup = named_view(st, "superior", "LPS")
    assert _close(sup.forward, (0, 0, -1)) and _close(sup.up, (0, -1, 0))
    left = named_view(st, "left", "LPS")  # eye on the patient's left (+x in LPS)
    assert np.array(left.camera(8, 8).eye)[0] > left.target[0]
    flipped = named_view(st, "superior", "LPS", up="-z")  # slices from the top down
    assert _close(flipped.forward, (0, 0, 1))
    assert _close(named_view(st, "anterior", "LPS", up="-z").up, (0, 0, -1))
    with pytest.raises(ValueError):
        named_view(st, "sideways")


def test_fit_centres_and_fills_the_opaque_region():
    st = ViewState.from_camera(orbit(SHAPE, SPACING, ORIGIN))
    op = np.zeros((100, 100), np.uint8)
    op[10:30, 60:80] = 200  # upper right, 20 x 20 pixels
    fit = st.fit(op)
    # bbox centre: u = (2·70/100 − 1) = 0.4, v = 1 − 2·20/100 = 0.6 → target moves there
    r = np.cross(st.forward, st.up)
    want = np.array(st.target) + (0.4 * r + 0.6 * np.array(st.up)) * st.half_height
    assert _close(fit.target, want, 1e-9)
    assert math.isclose(fit.half_height, st.half_height * 0.2 / 0.9)
    assert st.fit(np.zeros((4, 4))) == st


# -- adaptive quality -------------------------------------------------------------------------


def test_quality_converges_to_the_size_that_holds_the_rate():
    q = AdaptiveQuality(
        target_fps=10.0, target_latency_ms=None, min_size=64, max_size=512, size=128
    )
    for _ in range(40):  # frames cost 20 ms + 0.002 ms per pixel: 100 ms at s = 200
        q.observe(q.size, 20.0 + 0.002 * q.size**2)
    assert q.size == 192
    slow = AdaptiveQuality(target_fps=10.0, min_size=96, max_size=512)
    for _ in range(40):
        slow.observe(slow.size, 50.0 + 0.05 * slow.size**2)
    assert slow.size == 96
    fast = AdaptiveQuality(target_fps=10.0, min_size=96, max_size=256)
    for _ in range(40):
        fast.observe(fast.size, 1.0 + 1e-5 * fast.size**2)
    assert fast.size == 256
    # a latency target of 90 ms: frames of at most 60 ms (20 + 0.002·s² ≤ 60 → s ≤ 141)
    lat = AdaptiveQuality(target_fps=10.0, target_latency_ms=90.0, min_size=64, size=128)
    for _ in range(40):
        lat.observe(lat.size, 20.0 + 0.002 * lat.size**2)
    assert lat.budget_ms == 60.0 and lat.size == 128


# -- status and guarantee ---------------------------------------------------------------------


def _manifest(n=5):
    dcs = [
        SimpleNamespace(x=i, id=f"dc{i}", url=f"https://127.0.0.1:{9000 + i}")
        for i in range(1, n + 1)
    ]
    return SimpleNamespace(
        shape=SHAPE, spacing=SPACING, origin=ORIGIN, datacenters=dcs, params=SimpleNamespace(k=3)
    )


def _result(mode, rec, reports, cam=None):
    cam = cam or orbit(SHAPE, width=8, height=8)
    return ViewResult(rec, mode, tuple(reports), 10.0, cam, ())


def _rec(h=8, w=8, **kw):
    return Recovery(np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.uint8), **kw)


def _ok(x, ms=20.0, **kw):
    return DatacenterReport(x, f"u{x}", "ok", elapsed_ms=ms, **kw)


def test_guarantee_levels():
    """The panel shows the recovery's own guarantee (coalition-safe policy), 'unchecked'
    as 'not verified'."""
    from sharecast.schemes import Guarantee as Promise

    ok = [_ok(x) for x in range(1, 6)]
    five = (1, 2, 3, 4, 5)

    def checked(r, t, **kw):
        kw = {"assumed": False, "named": (), "corrected_values": 0, "unresolved": 0} | kw
        return Promise.checked(r, 3, t, **kw)

    g = guarantee_of(_result("verify", _rec(used=five, guarantee=checked(5, 0)), ok))
    assert g.level == "verified" and "any 2 colluding" in g.text
    g = guarantee_of(_result("fast", _rec(used=(1, 2, 3), guarantee=Promise.unchecked(3, 3)), ok))
    assert g.level == "not verified" and "fast mode" in g.text
    g = guarantee_of(
        _result("verify", _rec(used=(1, 2, 3), guarantee=Promise.unchecked(3, 3)), ok[:3])
    )
    assert g.level == "not verified" and "only k = 3" in g.text
    promise = checked(5, 1, assumed=True, named=(4,), corrected_values=7)
    rec = _rec(used=five, named=(4,), wrong={4: 7}, tampered=True, guarantee=promise)
    g = guarantee_of(_result("verify", rec, ok))
    assert g.level == "corrected" and "[4]" in g.text and "at most 1 datacenter" in g.text
    rec = _rec(
        used=(1, 2, 3, 4), tampered=True, unresolved=12, guarantee=checked(4, 0, unresolved=12)
    )
    g = guarantee_of(_result("verify", rec, ok[:4]))
    assert g.level == "detected" and "12 values" in g.text


def test_status_board_states():
    board = StatusBoard(_manifest())
    board.update(
        [
            _ok(1, 20.0),
            _ok(2, 22.0),
            _ok(3, 400.0),
            DatacenterReport(4, "u4", "error", "unreachable"),
            _ok(5, 21.0, tampering=True),
        ],
        1,
    )
    states = {r.id: r.state for r in board.rows()}
    assert states == {
        "dc1": "answered",
        "dc2": "answered",
        "dc3": "slow",
        "dc4": "down",
        "dc5": "tampering",
    }
    board.update(
        [
            _ok(1),
            _ok(2),
            DatacenterReport(3, "u3", "invalid", "bad nonce"),
            DatacenterReport(4, "u4", "not asked"),
        ],
        2,
    )
    rows = {r.id: r for r in board.rows()}
    assert rows["dc3"].state == "invalid" and rows["dc3"].frame == 2
    assert rows["dc4"].state == "down" and rows["dc4"].frame == 1  # not asked: last known kept
    assert rows["dc1"].latency_ms == 20.0


# -- access -----------------------------------------------------------------------------------


def _guarded(access):
    async def home(request):
        return PlainTextResponse("in")

    async def ws(socket):
        await socket.accept()
        await socket.send_text("hello")
        await socket.close()

    return AccessMiddleware(Starlette(routes=[Route("/", home), WebSocketRoute("/ws", ws)]), access)


def test_access_needs_token_host_and_origin():
    access = Access("s3cret-token", "127.0.0.1", 8123)
    client = TestClient(_guarded(access), base_url="http://127.0.0.1:8123")
    assert client.get("/?token=s3cret-token").text == "in"
    assert client.get("/?token=s3cret-token", headers={"host": "localhost:8123"}).status_code == 200
    assert client.get("/").status_code == 403
    assert client.get("/?token=s3cret-tokex").status_code == 403
    r = client.get("/?token=s3cret-token", headers={"host": "evil.example:8123"})
    assert r.status_code == 403 and "Host" in r.text and "s3cret" not in r.text
    r = client.get("/?token=s3cret-token", headers={"origin": "http://evil.example"})
    assert r.status_code == 403 and "Origin" in r.text
    good = {"origin": "http://127.0.0.1:8123", "host": "127.0.0.1:8123"}
    with client.websocket_connect("/ws?token=s3cret-token", headers=good) as s:
        assert s.receive_text() == "hello"
    for path, headers in [
        ("/ws?token=s3cret-token", {"host": "127.0.0.1:8123"}),  # no Origin
        ("/ws?token=s3cret-token", {**good, "origin": "http://evil.example"}),
        ("/ws?token=wrong", good),
    ]:
        with pytest.raises(WebSocketDisconnect):
            with client.websocket_connect(path, headers=headers) as s:
                s.receive_text()
    assert access.url().startswith("http://127.0.0.1:8123/?token=")


# -- the interactive loop ---------------------------------------------------------------------


class ScriptedClient:
    """Answers each view when the test releases it; records what was asked."""

    def __init__(self) -> None:
        self.manifest = _manifest()
        self.asked: list[tuple[str, int, tuple]] = []
        self.gate = asyncio.Event()
        self.cancelled = 0
        self.options: list = []

    async def view(
        self, camera, *, mode, hedge_after=None, correct=None, options=None, on_report=None
    ):
        self.asked.append((mode, camera.width, camera.eye))
        self.options.append(options)
        try:
            await self.gate.wait()
        except asyncio.CancelledError:
            self.cancelled += 1
            raise
        xs = (1, 2, 3, 4, 5) if mode == "verify" else (1, 2, 3)
        rec = _rec(camera.height, camera.width, used=xs, verified=mode == "verify")
        return _result(mode, rec, [_ok(x) for x in xs], camera)

    async def probe(self):
        return {}

    def avoid(self, xs):
        self.avoided = set(xs)

    async def aclose(self):
        pass


async def _until(pred, timeout=10.0):
    for _ in range(int(timeout / 0.005)):
        if pred():
            return
        await asyncio.sleep(0.005)
    raise AssertionError("condition not reached")


def test_session_latest_request_wins_and_stale_verify_is_dropped():
    async def scenario():
        client = ScriptedClient()
        frames = []

        async def on_frame(f):
            frames.append(f)

        async def on_status(msg):
            pass

        s = Session(
            client,
            Settings(width=256, height=256, settle_s=30.0, probe_s=30.0),
            on_frame,
            on_status,
        )
        s.start()
        await _until(lambda: client.asked)
        assert client.asked[-1][:2] == ("verify", 256)  # the first frame: verify, full size
        client.gate.set()
        await _until(lambda: frames)
        assert [f.kind for f in frames] == ["verify"]
        client.gate.clear()

        s.event({"t": "orbit", "dx": 0.01, "dy": 0.0, "eid": 1})
        await _until(lambda: len(client.asked) == 2)
        assert client.asked[-1][0] == "fast" and client.asked[-1][1] < 256
        for i in range(2, 12):  # ten more events while that frame is in flight
            s.event({"t": "orbit", "dx": 0.01, "dy": 0.0, "eid": i})
        client.gate.set()
        await _until(lambda: len(frames) == 3)
        client.gate.clear()
        # one frame for the old state, then ONE for the newest: nothing queued in between
        assert [m for m, _, _ in client.asked] == ["verify", "fast", "fast"]
        assert frames[-1].eid == 11 and frames[-1].kind == "fast"
        assert frames[-1].camera.eye == s.state.camera(8, 8).eye

        s.event({"t": "end", "eid": 12})  # settle: verify at full size
        await _until(lambda: len(client.asked) == 4)
        assert client.asked[-1][:2] == ("verify", 256)
        s.event({"t": "orbit", "dx": 0.02, "dy": 0.0, "eid": 13})  # moves on: verify is stale
        await _until(lambda: len(client.asked) == 5)
        assert client.cancelled == 1 and s.dropped == 1
        assert client.asked[-1][0] == "fast"
        client.gate.set()
        await _until(lambda: len(frames) == 4)
        assert frames[-1].kind == "fast" and frames[-1].eid == 13
        s.event({"t": "view", "name": "superior", "eid": 14})  # discrete: straight to verify
        await _until(lambda: len(frames) == 5)
        assert client.asked[-1][:2] == ("verify", 256) and len(client.asked) == 6
        assert frames[-1].kind == "verify" and frames[-1].eid == 14
        assert frames[-1].guarantee.level == "verified"
        with pytest.raises(ValueError):
            s.event({"t": "nonsense"})
        await s.stop()

    asyncio.run(scenario())


# -- view-time controls and the X-ray picture -------------------------------------------------


class AnsweringClient(ScriptedClient):
    """Answers every view at once (gate open); ``ray_sum`` set: an X-ray recovery."""

    def __init__(self, presets=(), ray_sum=None) -> None:
        super().__init__()
        self.manifest.preset_names = tuple(presets)
        self.manifest.params.scheme = "xray" if ray_sum is not None else "mpvr"
        self.ray_sum = ray_sum
        self.gate.set()

    async def view(
        self, camera, *, mode, hedge_after=None, correct=None, options=None, on_report=None
    ):
        res = await super().view(
            camera, mode=mode, hedge_after=hedge_after, correct=correct, options=options
        )
        if self.ray_sum is None:
            return res
        h, w = camera.height, camera.width
        s = self.ray_sum(h, w)
        rec = XRayRecovery(
            np.zeros((h, w, 3), np.uint8), np.full((h, w), 255, np.uint8), used=(1, 2, 3), ray_sum=s
        )
        return _result(mode, rec, list(res.reports), camera)


def _session(client, frames, **kw):
    async def on_frame(f):
        frames.append(f)

    async def on_status(msg):
        pass

    settings = Settings(width=64, height=48, settle_s=30.0, probe_s=30.0, **kw)
    return Session(client, settings, on_frame, on_status)


def test_view_options_reach_every_request_and_verify_on_settle():
    async def scenario():
        client, frames = AnsweringClient(presets=("soft", "bone")), []
        s = _session(client, frames)
        s.start()
        await _until(lambda: frames)
        # the defaults to begin with, VTK's termination threshold for every frame
        assert client.options[-1] == ViewOptions(tau=INTERACTIVE_TAU)
        x0, x1, y0, y1, z0, z1 = s.box  # the box of voxel centres, world units
        assert (x0, x1) == (ORIGIN[0], ORIGIN[0] + SPACING[0] * (SHAPE[2] - 1))
        assert (z0, z1) == (ORIGIN[2], ORIGIN[2] + SPACING[2] * (SHAPE[0] - 1))

        s.event({"t": "options", "opacity_scale": 2.5, "live": True, "eid": 1})
        await _until(lambda: len(frames) == 2)
        assert client.asked[-1][0] == "fast" and client.options[-1].opacity_scale == 2.5
        s.event({"t": "end", "eid": 2})  # the slider is let go: a verify frame, same options
        await _until(lambda: len(frames) == 3)
        assert client.asked[-1][0] == "verify" and client.options[-1].opacity_scale == 2.5
        assert (
            frames[-1].options.opacity_scale == 2.5
            and "opacity x2.5" in frames[-1].summary + (frames[-1].header()["active"])
        )

        crop = [x0, (x0 + x1) / 2, y0, y1, z0, z1]
        s.event({"t": "options", "crop": crop, "jitter": False, "eid": 3})  # discrete: verify
        await _until(lambda: len(frames) == 4)
        o = client.options[-1]
        assert client.asked[-1][0] == "verify"
        assert o.crop == tuple(crop) and o.jitter is False and o.opacity_scale == 2.5
        s.event({"t": "options", "clip": {"axis": "y", "pos": 7.5, "flip": True}, "eid": 4})
        await _until(lambda: len(frames) == 5)
        (plane,) = client.options[-1].clip
        assert plane == ClipPlane((0.0, 7.5, 0.0), (0.0, -1.0, 0.0))  # keep y <= 7.5
        s.event({"t": "options", "preset": "bone", "clip": None, "crop": None, "eid": 5})
        await _until(lambda: len(frames) == 6)
        o = client.options[-1]
        assert o.preset == "bone" and o.clip == () and o.crop is None
        head = frames[-1].header()
        assert head["options"] == o.to_dict()
        assert head["active"] == "preset bone; opacity x2.5; no jitter"
        n = len(client.asked)
        for bad in (
            {"preset": "lung"},  # not published
            {"opacity_scale": -1},
            {"crop": [1, 0, 0, 1, 0, 1]},
            {"clip": {"axis": "w", "pos": 0}},
        ):
            with pytest.raises(ValueError):
                s.event({"t": "options", **bad})
        assert client.options[-1] == o and len(client.asked) == n  # nothing changed or asked
        await s.stop()

    asyncio.run(scenario())


def _ray_sum(h, w):
    yy, xx = np.mgrid[0:h, 0:w]
    s = 0.05 * xx + 0.02 * yy
    s[:, :3] = 0.0  # rays that miss the volume
    return s


def test_xray_window_level_re_renders_locally_without_a_request():
    async def scenario():
        client, frames = AnsweringClient(ray_sum=_ray_sum), []
        s = _session(client, frames)
        s.start()
        await _until(lambda: frames)
        first = frames[-1]
        rec = first.result.recovery
        x = first.header()["xray"]
        assert x["auto"] and x["colormap"] == "grey" and not x["transmission"]
        assert np.array_equal(first.rgb, rec.picture())  # the auto window: the 1st–99th pct
        assert (x["window"], x["level"]) == pytest.approx(auto_window(rec.ray_sum, rec.ray_sum > 0))
        asked = len(client.asked)

        s.event({"t": "xray", "window": 0.8, "level": 1.1, "eid": 1})
        await _until(lambda: len(frames) == 2)
        assert len(client.asked) == asked  # no new request to any datacenter
        assert np.array_equal(frames[-1].rgb, rec.picture(0.8, 1.1))
        assert not np.array_equal(frames[-1].rgb, first.rgb)
        assert frames[-1].header()["xray"] == {
            "window": 0.8,
            "level": 1.1,
            "transmission": False,
            "colormap": "grey",
            "auto": False,
        }
        s.event({"t": "xray", "colormap": "hot", "eid": 2})
        await _until(lambda: len(frames) == 3)
        assert np.array_equal(frames[-1].rgb, rec.picture(0.8, 1.1, colormap="hot"))
        s.event({"t": "xray", "transmission": True, "colormap": "inverted", "eid": 3})
        await _until(lambda: len(frames) == 4)
        want = rec.picture(transmission=True, colormap="inverted")  # its own auto window
        assert np.array_equal(frames[-1].rgb, want)
        s.event({"t": "xray", "window": 0.3, "level": 0.6, "eid": 4})
        await _until(lambda: len(frames) == 5)
        want = rec.picture(0.3, 0.6, transmission=True, colormap="inverted")
        assert np.array_equal(frames[-1].rgb, want)
        assert len(client.asked) == asked and frames[-1].eid == 4
        with pytest.raises(ValueError):
            s.event({"t": "xray", "window": 0.0})
        with pytest.raises(ValueError):
            s.event({"t": "xray", "colormap": "rainbow"})
        for bad in ({"opacity_scale": 2.0}, {"crop": list(s.box)}):  # not for a ray sum
            with pytest.raises(ValueError, match="xray"):
                s.event({"t": "options", **bad})
        assert len(client.asked) == asked and s.options == ViewOptions()

        # a new frame (the camera moved) keeps the display settings
        s.event({"t": "view", "name": "anterior", "eid": 5})
        await _until(lambda: len(frames) == 6)
        assert len(client.asked) == asked + 1
        rec2 = frames[-1].result.recovery
        want = rec2.picture(0.3, 0.6, transmission=True, colormap="inverted")
        assert np.array_equal(frames[-1].rgb, want)
        await s.stop()

    asyncio.run(scenario())


def test_frame_client_forwards_the_options():
    from sharecast.viewer._netclient import FrameClient

    seen = []

    class Inner:
        async def view(self, camera, **kw):
            seen.append(kw)
            return "result"

    fc = object.__new__(FrameClient)
    fc._client = Inner()
    cam = orbit(SHAPE, width=8, height=8)
    opts = ViewOptions(opacity_scale=0.5, jitter=False)
    assert asyncio.run(fc.view(cam, mode="verify", correct=1, options=opts)) == "result"
    assert seen[-1] == {
        "mode": "verify",
        "hedge_after": None,
        "correct": 1,
        "options": opts,
        "avoid": frozenset(),
        "on_report": None,
    }
    asyncio.run(fc.view(cam, mode="fast", options=ViewOptions()))  # defaults: none sent
    assert seen[-1]["options"] is None
    fc.avoid({2})  # named as tampering by a verify frame: asked last (the client's avoid=)
    asyncio.run(fc.view(cam, mode="fast"))
    assert seen[-1]["avoid"] == frozenset({2})
