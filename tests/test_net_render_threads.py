"""A datacenter's render threads sleep while idle (``OMP_WAIT_POLICY=PASSIVE``) unless its
environment chose otherwise, and the policy is set before the OpenMP runtime reads it.

libgomp reads ``OMP_WAIT_POLICY`` once, when numba loads it for the first parallel
render; the check runs in a fresh interpreter that imports everything ``sharecast
datacenter`` imports, sets the policy as :func:`sharecast.net.server.serve` does, and
only then renders."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

_PROBE = r"""
import os
import numba
import sharecast.cli, sharecast.cli._net_cmds, sharecast.net.app, uvicorn
import sharecast.net.server as server
from sharecast.net.service import Datacenter
maps = lambda: open("/proc/self/maps").read()
assert "libgomp" not in maps(), "the OpenMP runtime was loaded before the policy was set"
print(server.passive_render_threads())
from sharecast.net.service import warm_kernels
warm_kernels()  # a parallel render of every scheme: loads the threading layer
layer = numba.threading_layer()
print(layer, "libgomp" in maps())
"""


def _probe(env: dict[str, str]) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.split()


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs Linux /proc")
def test_a_datacenter_sets_passive_waiting_before_the_openmp_runtime_loads():
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    policy, layer, loaded = _probe(env)
    assert policy == "PASSIVE"
    if layer == "omp":  # the runtime that reads it was loaded after, by the first render
        assert loaded == "True"


def test_an_operator_chosen_wait_policy_is_kept():
    env = {**os.environ, "OMP_WAIT_POLICY": "ACTIVE"}
    policy = _probe(env)[0]
    assert policy == "ACTIVE"
