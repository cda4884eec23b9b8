"""Headless Chromium for the browser test and ``benchmarks/viewer.py`` (Debian's ``chromium``
and ``chromium-driver``; Selenium is pointed at ``/usr/bin/chromedriver``, so nothing is
downloaded). Not imported by the viewer itself.
"""

from __future__ import annotations

import base64
import io
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

CHROMIUM = ("/usr/bin/chromium", "/usr/bin/chromium-browser")
DRIVER = "/usr/bin/chromedriver"


def find_browser() -> tuple[str, str] | None:
    """(browser, driver) paths, or ``None``."""
    browser = next((b for b in CHROMIUM if os.access(b, os.X_OK)), None)
    if browser and os.access(DRIVER, os.X_OK):
        return browser, DRIVER
    return None


def ensure_browser(install: bool = True) -> tuple[str, str] | str:
    """(browser, driver), installing Debian's packages as root when ``install``; else why not."""
    found = find_browser()
    if found or not install:
        return found or "chromium and chromium-driver are not installed"
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return "chromium/chromium-driver absent and apt-get is not available as root"
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    cmd = ["apt-get", "install", "-y", "-q", "chromium", "chromium-driver"]
    try:
        if subprocess.run(cmd, env=env, capture_output=True, timeout=900).returncode != 0:
            subprocess.run(["apt-get", "update", "-q"], env=env, capture_output=True, timeout=600)
            subprocess.run(cmd, env=env, capture_output=True, timeout=900)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"installing chromium failed: {exc}"
    return find_browser() or "apt-get install chromium chromium-driver did not provide them"


def start_chromium(browser: str, driver: str, *, width: int = 1200, height: int = 800) -> Any:
    """A headless Chromium WebDriver."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-extensions",
        "--force-color-profile=srgb",
        f"--window-size={width},{height}",
    ):
        opts.add_argument(arg)
    return webdriver.Chrome(service=Service(driver), options=opts)


def canvas_pixels(drv: Any) -> np.ndarray:
    """The viewer canvas as uint8 (H, W, 3), read back through ``toDataURL`` (lossless)."""
    url = drv.execute_script("return document.getElementById('view').toDataURL('image/png');")
    raw = base64.b64decode(url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(raw)).convert("RGB"))


def page_state(drv: Any) -> dict[str, Any]:
    """``window.sharecastViewer`` without the blob: frames, drawn header, status, error."""
    out: dict[str, Any] = drv.execute_script(
        "const s = window.sharecastViewer; if (!s) return null;"
        "return {frames: s.frames, drawn: s.drawn, status: s.status, error: s.error,"
        " connected: s.connected, eid: s.eid};"
    )
    return out or {}


def screenshot(drv: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    drv.save_screenshot(str(path))
    return path
