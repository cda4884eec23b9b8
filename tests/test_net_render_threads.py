"""A datacenter's render threads sleep while idle (``OMP_WAIT_POLICY=PASSIVE``) unless its
environment chose otherwise, the policy is in effect in the OpenMP runtime itself, and the
render threads are bounded by ``--threads`` / ``SHARECAST_THREADS`` and by the cores given.

libgomp reads ``OMP_WAIT_POLICY`` once, when the engine's extension loads it; the check
runs in a fresh interpreter that imports everything ``sharecast datacenter`` imports and
renders once, with ``OMP_DISPLAY_ENV=true`` so that libgomp prints the policy it adopted.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

_PROBE = r"""
import os
import sharecast.cli, sharecast.cli._net_cmds, sharecast.net.app, uvicorn
import sharecast.net.server as server
from sharecast.net.service import warm_kernels
from sharecast import engine
print(server.passive_render_threads())
print(server.render_threads(None))
warm_kernels()  # a parallel render of every scheme
print("libgomp" in open("/proc/self/maps").read())
"""


def _probe(env: dict[str, str]) -> tuple[list[str], str]:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE],
        env={**env, "OMP_DISPLAY_ENV": "true"},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.split(), out.stderr


def _runtime_policy(stderr: str) -> str:
    m = re.search(r"OMP_WAIT_POLICY\s*=\s*'(\w+)'", stderr)
    assert m, f"libgomp printed no OMP_WAIT_POLICY: {stderr[-2000:]}"
    return m.group(1)


def _base_env() -> dict[str, str]:
    return {
        k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "SHARECAST_THREADS")
    }


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs Linux /proc")
def test_a_datacenter_runs_passive_render_threads():
    (policy, _threads, loaded), stderr = _probe(_base_env())
    assert policy == "PASSIVE" and loaded == "True"
    assert _runtime_policy(stderr) == "PASSIVE"


def test_an_operator_chosen_wait_policy_is_kept():
    (policy, _t, _l), stderr = _probe({**_base_env(), "OMP_WAIT_POLICY": "ACTIVE"})
    assert policy == "ACTIVE"
    assert _runtime_policy(stderr) == "ACTIVE"


def test_render_threads_follow_the_environment_and_never_exceed_the_cores():
    from sharecast.net.server import cores_given

    (_, threads, _), _ = _probe({**_base_env(), "SHARECAST_THREADS": "1"})
    assert threads == "1"
    (_, threads, _), _ = _probe({**_base_env(), "SHARECAST_THREADS": "4096"})
    assert threads == str(cores_given())
    (_, threads, _), _ = _probe(_base_env())
    assert threads == str(cores_given())


def test_the_threads_option_bounds_the_engine():
    from sharecast import engine
    from sharecast.net.server import cores_given, render_threads

    before = engine.threads()
    try:
        assert render_threads(1) == 1 and engine.threads() == 1
        assert render_threads(10_000) == cores_given() == engine.threads()
    finally:
        engine.set_threads(before)


def test_a_bad_thread_count_is_a_clear_error():
    out = subprocess.run(
        [sys.executable, "-c", "import sharecast.engine"],
        env={**_base_env(), "SHARECAST_THREADS": "many"},
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode != 0
    assert "SHARECAST_THREADS must be a whole number" in out.stderr
