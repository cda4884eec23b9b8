"""``sharecast viewer --demo``: starts 5 datacenters, serves the page behind its token and
Host check, with every asset from the package (no CDN), and Ctrl-C stops every process."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import httpx
import pytest

from sharecast.cli import build_parser


def test_viewer_arguments():
    p = build_parser()
    a = p.parse_args(["viewer", "--demo", "--no-browser", "--size", "256", "--fps", "15"])
    assert a.demo and a.no_browser and a.size == 256 and a.fps == 15.0 and a.host == "127.0.0.1"
    with pytest.raises(SystemExit):
        p.parse_args(["viewer"])  # --manifest or --demo
    with pytest.raises(SystemExit):
        p.parse_args(["viewer", "--demo", "--manifest", "m.json"])


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is gone for our purposes
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _ignore_sigint() -> None:  # pragma: no cover - runs in the child
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("inherited", ["default", "ignored"])
def test_viewer_demo_serves_and_ctrl_c_stops_everything(tmp_path, inherited):
    """``ignored``: started as a background job of a non-interactive shell (SIGINT comes in
    ignored, and Python leaves it so): Ctrl-C must stop it all the same."""
    cmd = [sys.executable, "-m", "sharecast.cli", "viewer", "--demo", "--no-browser"]
    cmd += ["--phantom-size", "32", "--size", "64"]
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "TMPDIR": str(tmp_path)}
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
        preexec_fn=_ignore_sigint if inherited == "ignored" else None,
    )  # fmt: skip
    pids, url, lines = [], None, []
    try:
        deadline = time.monotonic() + 240
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if m := re.search(r"\(pid (\d+)\)", line):
                pids.append(int(m.group(1)))
            if line.startswith("viewer: "):
                url = line.split(" ", 1)[1].strip()
        assert url, "".join(lines)
        assert len(pids) == 5 and all(_alive(p) for p in pids)
        base, token = url.split("/?token=")
        assert base.startswith("http://127.0.0.1:") and len(token) >= 40
        page = httpx.get(url, timeout=10)
        assert page.status_code == 200 and "sharecast-token" in page.text
        assert page.headers["cache-control"] == "no-store"
        assert "frame-ancestors" in page.headers["content-security-policy"]
        for asset in ("viewer.js", "viewer.css"):
            r = httpx.get(f"{base}/static/{asset}?token={token}", timeout=10)
            assert r.status_code == 200 and len(r.text) > 500
            assert "https://" not in r.text and "//cdn" not in r.text  # nothing from a CDN
        assert "https://" not in page.text
        assert httpx.get(base + "/", timeout=10).status_code == 403
        assert httpx.get(f"{base}/static/viewer.js", timeout=10).status_code == 403
        port = base.rsplit(":", 1)[1]
        r = httpx.get(url, headers={"host": f"rebound.example:{port}"}, timeout=10)
        assert r.status_code == 403  # DNS rebinding: another name for 127.0.0.1
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
            for p in pids:
                if _alive(p):
                    os.kill(p, signal.SIGKILL)
            raise
    assert proc.returncode in (0, 130), "".join(lines) + out
    assert "stopping" in out
    assert token not in out.replace(url, "")  # printed once, in the URL only
    time.sleep(0.2)
    assert not [p for p in pids if _alive(p)]
