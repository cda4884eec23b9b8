"""The viewer in a real browser: headless Chromium (Debian's ``chromium`` + ``chromium-driver``,
installed by the setup as root when absent, else skipped) drives the page of a viewer on a
phantom published on 5 real datacenter processes: drag, frames, pixel-exact comparison with
the in-process recovery of the same camera, a killed datacenter and a tampering one named.

Screenshots (drag frame, settled verified frame, datacenter down, tampering named) are written
to ``tmp_path/screenshots`` and, when ``SHARECAST_VIEWER_SHOTS`` names a folder, there too
(the copies in ``docs/viewer/`` come from ``SHARECAST_VIEWER_SHOTS=docs/viewer``).
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sharecast.net import Client
from sharecast.render import INTERACTIVE_TAU, Camera, ViewOptions, over_background
from sharecast.viewer import Settings, ViewerServer
from sharecast.viewer.browser import (
    canvas_pixels,
    ensure_browser,
    page_state,
    screenshot,
    start_chromium,
)
from sharecast.viewer.demo import local_volume

SIZE = 256


@pytest.fixture(scope="module")
def browser_paths():
    found = ensure_browser(install=True)
    if isinstance(found, str):
        pytest.skip(f"no headless browser for the viewer test: {found}")
    return found


@pytest.fixture(scope="module")
def published(tmp_path_factory):
    root = tmp_path_factory.mktemp("viewer-dcs")
    with local_volume(root, phantom_size=64, env={"NUMBA_NUM_THREADS": "1"}) as demo:
        yield demo


def _wait(drv, pred, timeout=30.0, what="condition"):
    deadline = time.monotonic() + timeout
    st = {}
    while time.monotonic() < deadline:
        st = page_state(drv)
        if st and pred(st):
            return st
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}; page state: {st}")


def _row(st, dc_id):
    return next(r for r in st["drawn"]["status"] if r["id"] == dc_id)


def _save(drv, tmp_path, name):
    p = screenshot(drv, tmp_path / "screenshots" / name)
    extra = os.environ.get("SHARECAST_VIEWER_SHOTS")
    if extra:
        Path(extra).mkdir(parents=True, exist_ok=True)
        shutil.copy(p, Path(extra) / name)
    return p


def _in_process(demo, header, options=None) -> np.ndarray:
    """The same camera and view options (default: the frame's own, from its header)
    recovered here, composited as the viewer does."""
    cam = Camera.from_dict(header["camera"])
    if options is None and "options" in header:
        options = ViewOptions.from_dict(header["options"])
    c = demo.creds
    with Client(demo.manifest, key=c.key, owner_key=c.owner_key, ca=c.ca) as client:
        res = client.view(cam, mode="verify", options=options)
    return over_background(res.rgb, res.alpha, "black")


def test_viewer_in_chromium(browser_paths, published, tmp_path):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.actions.wheel_input import ScrollOrigin
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    demo = published
    # SR-MPVR (3, 5): the coalition-safe radius is 0 (detect only); naming and correcting the
    # one tamperer below is the explicit assumption a user makes with `viewer --correct 1`
    settings = Settings(
        width=SIZE, height=SIZE, target_fps=10.0, min_size=64, probe_s=0.5, correct=1
    )
    with ViewerServer(demo.manifest, demo.creds, settings) as v:
        drv = start_chromium(*browser_paths)
        try:
            # no token, no page
            drv.get(v.url.split("?")[0])
            assert "refused" in drv.page_source
            drv.get(v.url)
            st = _wait(drv, lambda s: s["drawn"] and s["drawn"]["kind"] == "verify", 60, "frame")
            assert st["drawn"]["guarantee"]["level"] == "verified"
            home = st["drawn"]["camera"]

            # drag: fast frames at a reduced size while the button is held
            canvas = drv.find_element(By.ID, "view")
            seq0 = st["drawn"]["seq"]
            chain = ActionChains(drv, duration=20).move_to_element(canvas).click_and_hold()
            for _ in range(12):
                chain.move_by_offset(12, 3).pause(0.06)
            chain.perform()
            st = _wait(
                drv,
                lambda s: s["drawn"]["kind"] == "fast" and s["drawn"]["seq"] > seq0,
                30,
                "a fast frame during the drag",
            )
            assert st["drawn"]["width"] < SIZE
            assert st["drawn"]["guarantee"]["level"] == "not verified"
            kind_text = drv.find_element(By.ID, "frame-kind").text
            assert kind_text.startswith("FAST"), kind_text
            assert "VTK's termination threshold" in kind_text, kind_text
            _save(drv, tmp_path, "1-drag-fast-frame.png")
            ActionChains(drv).release().perform()

            # settle: a full-resolution verify frame, equal to the in-process recovery
            seq1 = st["drawn"]["seq"]
            st = _wait(
                drv,
                lambda s: s["drawn"]["kind"] == "verify" and s["drawn"]["seq"] > seq1,
                30,
                "the verify frame after release",
            )
            time.sleep(0.3)
            st = page_state(drv)
            header = st["drawn"]
            assert header["kind"] == "verify" and header["width"] == SIZE
            shown = canvas_pixels(drv)
            expected = _in_process(demo, header)
            assert shown.shape == expected.shape == (SIZE, SIZE, 3)
            assert np.array_equal(shown, expected), int(np.abs(shown.astype(int) - expected).max())
            assert expected.max() > 0  # not a blank frame
            assert drv.find_element(By.ID, "frame-kind").text.startswith("VERIFY")
            _save(drv, tmp_path, "2-settled-verified-frame.png")

            # "s" saves the frame on screen as a PNG: the same pixels
            downloads = tmp_path / "downloads"
            downloads.mkdir()
            drv.execute_cdp_cmd(
                "Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)}
            )
            canvas.send_keys("s")
            name = f"sharecast-verify-{header['seq']}.png"
            deadline = time.monotonic() + 20
            while not (downloads / name).exists() and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.2)
            saved = np.asarray(Image.open(downloads / name).convert("RGB"))
            assert np.array_equal(saved, expected)

            # a named view (button), a wheel zoom, reset
            def verify_after(seq):
                return lambda s: s["drawn"]["kind"] == "verify" and s["drawn"]["seq"] > seq

            def distance(cam):
                return float(np.linalg.norm(np.subtract(cam["eye"], cam["target"])))

            drv.find_element(By.XPATH, "//button[text()='Superior']").click()
            st = _wait(drv, verify_after(header["seq"]), 30, "the superior view")
            sup = st["drawn"]["camera"]
            up_z = sup["eye"][2] - sup["target"][2]
            assert up_z > 0.99 * distance(sup)  # looking down from +z (LPS superior)
            ActionChains(drv).scroll_from_origin(
                ScrollOrigin.from_element(canvas), 0, -300
            ).perform()
            st = _wait(
                drv,
                lambda s: (
                    verify_after(st["drawn"]["seq"])(s)
                    and distance(s["drawn"]["camera"]) < 0.9 * distance(sup)
                ),
                30,
                "a zoomed-in verify frame after the wheel",
            )
            drv.find_element(By.XPATH, "//button[text()='Reset']").click()
            st = _wait(
                drv,
                lambda s: (
                    verify_after(st["drawn"]["seq"])(s)
                    and np.allclose(s["drawn"]["camera"]["eye"], home["eye"])
                ),
                30,
                "the reset view",
            )
            header = st["drawn"]

            # a view-time control: jitter off → a verify frame with those options, equal to
            # the recovery here with the same ViewOptions; the status line says so
            drv.find_element(By.ID, "jitter").click()
            st = _wait(
                drv,
                lambda s: verify_after(header["seq"])(s) and not s["drawn"]["options"]["jitter"],
                30,
                "a verify frame without jitter",
            )
            time.sleep(0.3)
            header = page_state(drv)["drawn"]
            assert header["active"] == "no jitter"
            assert drv.find_element(By.ID, "active").text == "no jitter"
            assert header["options"]["tau"] == INTERACTIVE_TAU  # the settled frames' default
            nojit = _in_process(demo, header)
            assert np.array_equal(canvas_pixels(drv), nojit)
            jittered = ViewOptions.from_dict({**header["options"], "jitter": True})
            assert not np.array_equal(nojit, _in_process(demo, header, jittered))
            drv.find_element(By.ID, "jitter").click()
            st = _wait(
                drv,
                lambda s: verify_after(header["seq"])(s) and s["drawn"]["options"]["jitter"],
                30,
                "a verify frame with jitter again",
            )
            header = st["drawn"]

            # "exact termination": the settled frame at the scheme's exact τ (tau null)
            drv.find_element(By.ID, "exact-tau").click()
            st = _wait(
                drv,
                lambda s: verify_after(header["seq"])(s) and s["drawn"]["options"]["tau"] is None,
                30,
                "a verify frame with exact termination",
            )
            time.sleep(0.3)
            header = page_state(drv)["drawn"]
            assert header["termination"].startswith("exact termination")
            exact = _in_process(demo, header)
            assert np.array_equal(canvas_pixels(drv), exact)
            drv.find_element(By.ID, "exact-tau").click()
            st = _wait(
                drv,
                lambda s: (
                    verify_after(header["seq"])(s)
                    and s["drawn"]["options"]["tau"] == INTERACTIVE_TAU
                ),
                30,
                "a verify frame at VTK's threshold again",
            )
            header = st["drawn"]

            # a datacenter killed while the viewer is open: shown on the next frame
            seq2 = header["seq"]
            demo.datacenters[1].kill()
            canvas.send_keys(Keys.ARROW_LEFT)
            st = _wait(drv, lambda s: s["drawn"]["seq"] > seq2, 30, "a frame after the kill")
            assert _row(st, "dc2")["state"] == "down", st["drawn"]["status"]
            st = _wait(
                drv,
                lambda s: s["drawn"]["kind"] == "verify" and s["drawn"]["seq"] > seq2,
                30,
                "a verify frame after the kill",
            )
            assert _row(st, "dc2")["state"] == "down"
            assert "down" in drv.find_element(By.CSS_SELECTOR, 'tr[data-id="dc2"]').text
            _save(drv, tmp_path, "3-datacenter-down.png")

            # restarted as a tampering adversary (same port, same store): named, corrected
            demo.datacenters[1].restart(tamper="pixels")
            seq3 = page_state(drv)["drawn"]["seq"]
            st = _wait(
                drv,
                lambda s: (
                    s["drawn"]["kind"] == "verify"
                    and s["drawn"]["seq"] > seq3
                    and _row(s, "dc2")["state"] == "tampering"
                ),
                30,
                "dc2 named as tampering",
            )
            assert st["drawn"]["seq"] - seq3 <= 2  # the next frame(s), not eventually
            assert st["drawn"]["guarantee"]["level"] == "corrected"
            text = st["drawn"]["guarantee"]["text"]
            assert "2" in text and "assum" in text, text  # share 2 named, under the assumption
            assert all(_row(st, f"dc{i}")["state"] in ("answered", "slow") for i in (1, 3, 4, 5))
            assert "tampering" in drv.find_element(By.CSS_SELECTOR, 'tr[data-id="dc2"]').text
            _save(drv, tmp_path, "4-tampering-named.png")
            # SR-MPVR (3, 5) corrects one wrong share: the shown image is the true one, equal
            # to the recovery here once datacenter 2 is honest again
            time.sleep(0.3)
            header = page_state(drv)["drawn"]
            assert _row({"drawn": header}, "dc2")["state"] == "tampering"
            shown = canvas_pixels(drv)
            # fast frames now leave the named datacenter out (they could not check it)
            canvas.send_keys(Keys.ARROW_RIGHT)
            st = _wait(
                drv,
                lambda s: s["drawn"]["kind"] == "fast" and s["drawn"]["seq"] > header["seq"],
                30,
                "a fast frame after the tampering was named",
            )
            assert "from [1, 3, 4]" in st["drawn"]["summary"], st["drawn"]["summary"]
            demo.datacenters[1].restart(tamper=None)
            assert np.array_equal(shown, _in_process(demo, header))
        finally:
            drv.quit()


def test_python_api_render_orbit_and_viewer(published):
    from sharecast.viewer import RemoteVolume

    demo = published
    with RemoteVolume(demo.manifest, demo.creds) as vol:
        v = vol.render(azimuth=40, elevation=10, size=48)
        assert v.image.shape == (48, 48, 3) and v.image.dtype == np.uint8
        assert v.guarantee.level == "verified"
        assert all(r["state"] in ("answered", "slow") for r in v.status), v.status
        assert np.array_equal(v.image, over_background(v.rgb, v.alpha, "black"))
        again = _in_process(demo, {"camera": v.camera.to_dict()})
        assert np.array_equal(v.image, again)
        # with view options: VTK's threshold, as the web viewer's settled frames
        vtk = ViewOptions(tau=INTERACTIVE_TAU)
        t = vol.render(v.camera, options=vtk)
        assert t.guarantee.level == "verified"
        assert np.array_equal(t.image, _in_process(demo, {"camera": v.camera.to_dict()}, vtk))
        fast = list(vol.orbit(2, size=32, mode="fast"))
        assert [f.guarantee.level for f in fast] == ["not verified"] * 2
        assert not np.array_equal(fast[0].image, fast[1].image)  # two azimuths
        viewer = vol.viewer(Settings(width=48, height=48))
        f = viewer.wait_frame(kind="verify", timeout=60)
        assert f.camera.width == 48 and f.guarantee.level == "verified"
        viewer.send({"t": "view", "name": "superior", "eid": 1})
        g = viewer.wait_frame(kind="verify", after=f.seq, timeout=60)
        assert g.eid == 1 and g.camera.eye != f.camera.eye
        if _has_ipython():  # the Jupyter view is an IFrame of the same page
            assert viewer.show().src == viewer.url
    assert viewer._thread is not None and not viewer._thread.is_alive()  # closed with the volume


def _has_ipython() -> bool:
    try:
        import IPython  # noqa: F401
    except ImportError:
        return False
    return True
