"""The viewer's interactive frames (issue 10): fast frames use VTK's termination threshold and
still recover the plain render at that τ; verify frames use it too by default (VTK's CPU ray
caster applies it to every frame), the scheme's exact τ with ``termination="exact"`` or the
page's box, and are asked at once on release; a stale fast frame is cancelled, a fast frame
never replaces a verify frame of its camera. Through the real client and share renderer (an
httpx mock transport plays the datacenters) and against a gated scripted client."""

from __future__ import annotations

import asyncio
import dataclasses
import json

import httpx
import numpy as np
import pytest
from test_viewer_units import ScriptedClient, _ok, _rec, _result, _until

from sharecast.classify import classify
from sharecast.net import PrivateKey, UploadResult, manifest_for
from sharecast.net.wireio import encode_image
from sharecast.render import INTERACTIVE_TAU, Camera, ViewOptions, render
from sharecast.schemes import default_params, render_share, share_volume
from sharecast.viewer._netclient import Credentials, FrameClient
from sharecast.viewer.quality import AdaptiveQuality
from sharecast.viewer.session import Session, Settings, describe_termination, fast_options
from sharecast.volume import shepp_logan_phantom

NONCE = "cd" * 16
OPAQUE = 8.0


def _published():
    rgba = classify(shepp_logan_phantom(32), "colour-coded")
    p = default_params("mpvr")
    svs = [
        dataclasses.replace(sv, sharing_nonce=NONCE)
        for sv in share_volume(rgba, p, volume_id="fast-tau")
    ]
    owner, key = PrivateKey.generate("owner"), PrivateKey.generate("client")
    ups = [
        UploadResult(
            f"http://127.0.0.1:{9100 + i}", f"dc{i + 1}", sv.x, 1, 0.1, "0" * 64, NONCE, {}
        )
        for i, sv in enumerate(svs)
    ]
    m = manifest_for(svs[0], p, svs[0].volume_id, ups, owner)
    by_port = {9100 + i: (d, svs[i]) for i, d in enumerate(m.datacenters)}
    taus: list[tuple[int, float | None]] = []  # (width, τ) asked

    def handler(request: httpx.Request) -> httpx.Response:
        entry, sv = by_port[request.url.port]
        body = json.loads(request.content)
        cam = Camera.from_dict(body["camera"])
        opts = ViewOptions.from_dict(body["options"]) if body.get("options") else None
        taus.append((cam.width, opts.tau if opts else None))
        kw = {"options": opts} if opts else {}
        im = render_share(sv, cam, step=body["step"], with_opacity=body["opacity"], **kw)
        data = encode_image(im, with_opacity=body["opacity"], nonce=bytes.fromhex(body["nonce"]))
        return httpx.Response(
            200,
            content=data,
            headers={
                "x-sharecast-volume-digest": entry.volume_sha256,
                "x-sharecast-sharing-nonce": NONCE,
                "x-sharecast-datacenter": entry.id,
            },
        )

    fc = FrameClient(
        m,
        Credentials(key=key, owner_key=owner.public, insecure_http=True),
        transport=httpx.MockTransport(handler),
    )
    return rgba, p, fc, taus


def _drag(fc, termination: str, *then: dict) -> list:
    """First verify frame, an opacity change, one orbit (fast), release (verify), then the
    events ``then`` (one frame each)."""

    async def scenario():
        frames = []

        async def on_frame(f):
            frames.append(f)

        async def on_status(msg):
            pass

        s = Session(
            fc,
            Settings(
                width=64,
                height=64,
                min_size=32,
                settle_s=30.0,
                probe_s=30.0,
                termination=termination,
            ),
            on_frame,
            on_status,
        )
        s.start()
        await _until(lambda: frames)
        # opaque enough that rays reach T < 255/32768 (the phantom alone never does)
        s.event({"t": "options", "opacity_scale": OPAQUE, "eid": 1})
        await _until(lambda: len(frames) == 2)
        s.event({"t": "orbit", "dx": 0.05, "dy": 0.02, "eid": 2})
        await _until(lambda: len(frames) == 3)
        s.event({"t": "end", "eid": 3})
        await _until(lambda: len(frames) == 4)
        for i, msg in enumerate(then):
            s.event({**msg, "eid": 4 + i})
            await _until(lambda n=5 + i: len(frames) == n)
        await s.stop()
        return frames

    return asyncio.run(scenario())


def test_fast_frames_use_the_interactive_tau_and_recover_the_plain_render_at_it():
    rgba, p, fc, taus = _published()
    frames = _drag(fc, "exact")
    _, _, fast, verify = frames
    assert [f.kind for f in frames] == ["verify", "verify", "fast", "verify"]
    assert fast.options.tau == INTERACTIVE_TAU and verify.options.tau is None
    # requests in order: 5 per verify frame, k = 3 for the fast one
    assert [t for _, t in taus] == [None] * 10 + [INTERACTIVE_TAU] * 3 + [None] * 5
    assert fast.header()["termination"].startswith("VTK's termination threshold")
    assert verify.header()["termination"].startswith("exact termination")
    for f, tau in ((fast, INTERACTIVE_TAU), (verify, p.tau)):
        plain = render(rgba, f.camera, options=ViewOptions(opacity_scale=OPAQUE, tau=tau))
        diff = np.abs(f.result.rgb.astype(int) - plain.rgb.astype(int))
        assert diff.max() <= 1, (f.kind, diff.max())  # SR-MPVR: Theorem 1's error
        assert np.array_equal(f.result.alpha, np.floor(plain.alpha * 255 + 0.5) / 255)
    # the threshold changes the image: the fast frame is not the default-τ render
    at_default = render(rgba, fast.camera, options=ViewOptions(opacity_scale=OPAQUE))
    assert not np.array_equal(at_default.rgb, fast.result.rgb)


def test_settled_frames_use_vtks_threshold_by_default_and_the_exact_one_on_request():
    rgba, p, fc, taus = _published()
    # the page's "exact termination" box sends tau null (and back: VTK's threshold)
    frames = _drag(
        fc,
        "vtk",
        {"t": "options", "tau": None},
        {"t": "options", "tau": INTERACTIVE_TAU},
    )
    assert [f.kind for f in frames] == ["verify"] * 2 + ["fast"] + ["verify"] * 3
    assert [f.options.tau for f in frames] == [INTERACTIVE_TAU] * 4 + [None, INTERACTIVE_TAU]
    assert [t for _, t in taus] == [INTERACTIVE_TAU] * 18 + [None] * 5 + [INTERACTIVE_TAU] * 5
    verify, exact = frames[3], frames[4]
    assert verify.header()["termination"].startswith("VTK's termination threshold")
    assert exact.header()["termination"].startswith("exact termination")
    assert verify.header()["active"] == "opacity x8"  # VTK's τ is no departure to list
    for f, tau in ((verify, INTERACTIVE_TAU), (exact, p.tau)):
        plain = render(rgba, f.camera, options=ViewOptions(opacity_scale=OPAQUE, tau=tau))
        diff = np.abs(f.result.rgb.astype(int) - plain.rgb.astype(int))
        assert diff.max() <= 1, (f.kind, diff.max())  # SR-MPVR: Theorem 1's error
        assert np.array_equal(f.result.alpha, np.floor(plain.alpha * 255 + 0.5) / 255)
    # the same camera: the thresholds give different images (rays stopped earlier)
    assert np.array_equal(verify.camera.to_dict()["eye"], exact.camera.to_dict()["eye"])
    assert not np.array_equal(verify.result.rgb, exact.result.rgb)


def test_termination_setting_is_checked():
    with pytest.raises(ValueError, match="termination"):
        Settings(termination="fast")


def test_fast_options_keep_a_chosen_tau_and_xray_terminates_nothing():
    assert fast_options(ViewOptions()).tau == INTERACTIVE_TAU
    assert fast_options(ViewOptions(tau=0.01)).tau == 0.01
    assert fast_options(ViewOptions(), interactive=False).tau is None
    assert describe_termination(ViewOptions(tau=0.01)) == "termination threshold τ = 0.01"


class GatedClient(ScriptedClient):
    """Each view waits for its own gate (``release(i)``: answer the i-th request)."""

    def __init__(self) -> None:
        super().__init__()
        self.gates: list[asyncio.Event] = []

    async def view(self, camera, *, mode, hedge_after=None, correct=None, options=None, **kw):
        self.asked.append((mode, camera.width, camera.eye))
        self.options.append(options)
        gate = asyncio.Event()
        self.gates.append(gate)
        try:
            await gate.wait()
        except asyncio.CancelledError:
            self.cancelled += 1
            raise
        xs = (1, 2, 3, 4, 5) if mode == "verify" else (1, 2, 3)
        rec = _rec(camera.height, camera.width, used=xs, verified=mode == "verify")
        return _result(mode, rec, [_ok(x) for x in xs], camera)


def test_release_asks_verify_at_once_beside_a_fast_frame_of_the_same_camera():
    async def scenario():
        client, frames = GatedClient(), []

        async def on_frame(f):
            frames.append(f)

        async def on_status(msg):
            pass

        s = Session(
            client,
            Settings(width=128, height=128, settle_s=30.0, probe_s=30.0),
            on_frame,
            on_status,
        )
        s.start()
        await _until(lambda: len(client.gates) == 1)
        client.gates[0].set()
        await _until(lambda: len(frames) == 1)

        # 1. release while the fast frame of the final camera is in flight: verify at once
        s.event({"t": "orbit", "dx": 0.01, "dy": 0.0, "eid": 1})
        await _until(lambda: len(client.gates) == 2)
        s.event({"t": "end", "eid": 2})
        await _until(lambda: len(client.gates) == 3)
        assert [m for m, _, _ in client.asked] == ["verify", "fast", "verify"]
        assert client.cancelled == 0  # the fast frame shows the final camera: kept
        client.gates[1].set()  # the fast frame comes first: shown
        await _until(lambda: len(frames) == 2)
        client.gates[2].set()
        await _until(lambda: len(frames) == 3)
        assert [f.kind for f in frames] == ["verify", "fast", "verify"]
        assert frames[1].version == frames[2].version

        # 2. the verify frame comes first: the fast frame of the same camera is dropped
        s.event({"t": "orbit", "dx": 0.01, "dy": 0.0, "eid": 3})
        await _until(lambda: len(client.gates) == 4)
        s.event({"t": "end", "eid": 4})
        await _until(lambda: len(client.gates) == 5)
        client.gates[4].set()
        await _until(lambda: len(frames) == 4)
        dropped = s.dropped
        client.gates[3].set()
        await _until(lambda: s.dropped == dropped + 1)
        assert frames[-1].kind == "verify" and len(frames) == 4

        # 3. release while a fast frame of an OLDER camera is in flight: it is cancelled
        s.event({"t": "orbit", "dx": 0.01, "dy": 0.0, "eid": 5})
        await _until(lambda: len(client.gates) == 6)
        s.event({"t": "orbit", "dx": 0.01, "dy": 0.0, "eid": 6})  # moves on meanwhile
        s.event({"t": "end", "eid": 7})
        await _until(lambda: len(client.gates) == 7)
        await _until(lambda: client.cancelled == 1)
        assert client.asked[-1][:2] == ("verify", 128)
        client.gates[6].set()
        await _until(lambda: len(frames) == 5)
        assert frames[-1].kind == "verify" and frames[-1].eid == 7
        await s.stop()

    asyncio.run(scenario())


def test_quality_fits_the_fixed_part_and_rides_out_one_slow_frame():
    q = AdaptiveQuality(target_fps=10.0, min_size=64, max_size=512, size=64, a_ms=5.0)
    for _ in range(60):  # 40 ms + 0.001 ms per pixel; the prior a = 5 ms is wrong
        q.observe(q.size, 40.0 + 0.001 * q.size**2)
    assert abs(q.a_ms - 40.0) < 1.0  # fitted from the sizes it stepped through
    # the largest grid size within the budget's headroom: 40 + 0.001·224² = 90 <= 95
    assert q.size == 224 and q.predict(224) == pytest.approx(90.176)
    q.observe(q.size, 300.0)  # one frame that waited on a busy machine
    assert q.size >= 224 - 16
    for _ in range(10):
        q.observe(q.size, 40.0 + 0.001 * q.size**2)
    assert q.size == 224
    slow = AdaptiveQuality(target_fps=10.0, min_size=64, max_size=512, size=256)
    slow.observe(256, 400.0)  # far over budget: straight down to the fitted size
    assert slow.size < 256 - 16
