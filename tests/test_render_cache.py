"""Numba's on-disk cache must serve every renderer kernel to a fresh process.

Datacenter processes, the viewer and CLI calls all load the kernels that an earlier process
compiled; a cache miss costs each of them minutes of compilation (a datacenter not ready).
Numba keys a closure's cache entry by the pickled contents of its closure cells, so the
key must not depend on the process: these tests compute that key in two separate
processes and require it to be equal, for every specialised kernel.
"""

from __future__ import annotations

import json
import subprocess
import sys

_KEYS = r"""
import hashlib, json
from numba.core.serialize import dumps
from sharecast.render import _loop, bricked

def key(dispatcher):
    f = dispatcher.py_func
    cells = tuple(c.cell_contents for c in (f.__closure__ or ()))
    return hashlib.sha256(dumps(cells)).hexdigest()

out = {}
for name in ("_float", "_fixed", "_xray", "_raysum"):
    arith = bricked.arithmetic("sharecast.render." + name)
    out["loop" + name] = key(_loop.traversal_kernel(arith))
    out["brick" + name] = key(bricked.brick_kernel(arith))
    out["merge" + name] = key(bricked.compositor(arith))
# the datacenter's packed SR-MPVR pool (one loop only: the brick pass reads stored bricks)
packed = bricked.arithmetic("sharecast.render._fixed_packed")
out["loop_fixed_packed"] = key(_loop.traversal_kernel(packed))
print(json.dumps(out))
"""


def _keys() -> dict[str, str]:
    run = subprocess.run(
        [sys.executable, "-c", _KEYS], capture_output=True, text=True, timeout=120, check=True
    )
    keys: dict[str, str] = json.loads(run.stdout.strip().splitlines()[-1])
    return keys


def test_kernel_cache_keys_are_the_same_in_every_process() -> None:
    first, second = _keys(), _keys()
    assert len(first) == 13
    assert first == second, {k: (first[k], second[k]) for k in first if first[k] != second[k]}
