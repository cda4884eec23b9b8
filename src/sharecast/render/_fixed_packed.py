"""Fixed-point compositing mod q over a **packed** pool (:mod:`.packing`): the SR-MPVR
datacenter renderer reading three 42-bit share values from two int64 words per voxel.

The same arithmetic as :mod:`._fixed` (paper eqs. 7, 8, 10, 11, 17, 18):

    C'_{s,p} = Σ_v C_{v,p} D_v^(d)  mod q,   C'_p = Σ_i C'_{s_i,p} O_i^(f)  mod q

with the 8 corners' values unpacked first (``c0 = w0 & (2^42 − 1)``, ``c1 = ((w0 >> 42) &
(2^22 − 1)) | (w1 & (2^20 − 1)) << 22``, ``c2 = w1 >> 20``). The int64 8-corner sums
are the same integers as :func:`._traverse.channel_at`'s (integer addition in another
order), reduced the same way, so every share pixel is the same residue: a packed pool
renders the same share image bit for bit. ``CHANNELS = 3``: the loop's accumulators
count channels, not the pool's two words.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from ..field import addmod, mulmod, mulred_float
from ._fixed import FixedParams, fixed_weights, merge
from ._traverse import Voxels, Weights, corner_index
from .packing import M20, M22, M42, S20, S22, S42

ACC = np.int64
COMPOSITES = True
#: accumulator channels (the pool has 2 words per voxel)
CHANNELS = 3

__all__ = ["ACC", "CHANNELS", "COMPOSITES", "FixedParams", "add", "merge"]


@njit(inline="always", cache=True)
def corner_sums(vox: Voxels, b: np.uint64, dv: tuple[int, ...]) -> tuple[Any, Any, Any]:
    """(Σ_v c0_v D_v, Σ_v c1_v D_v, Σ_v c2_v D_v) over the 8 corners, int64 (exact while
    8·(q−1)·10^d < 2^63, which the caller's fast path proves)."""
    s0 = np.int64(0)
    s1 = np.int64(0)
    s2 = np.int64(0)
    v = vox.values
    for c in range(8):
        d = np.int64(dv[c])
        k = corner_index(vox, b, c)
        w0 = v[k, 0]
        w1 = v[k, 1]
        s0 += d * (w0 & M42)
        s1 += d * (((w0 >> S42) & M22) | ((w1 & M20) << S22))
        s2 += d * (w1 >> S20)
    return s0, s1, s2


@njit(inline="always", cache=True)
def corner_sums_mod(vox: Voxels, b: np.uint64, dv: tuple[int, ...], q: int) -> tuple[int, int, int]:
    """The 8-corner sums mod q with every product and sum reduced (any q ≤ 2^42)."""
    s0 = 0
    s1 = 0
    s2 = 0
    v = vox.values
    for c in range(8):
        d = dv[c]
        if d != 0:
            k = corner_index(vox, b, c)
            w0 = v[k, 0]
            w1 = v[k, 1]
            s0 = addmod(s0, mulmod(w0 & M42, d, q), q)
            s1 = addmod(s1, mulmod(((w0 >> S42) & M22) | ((w1 & M20) << S22), d, q), q)
            s2 = addmod(s2, mulmod(w1 >> S20, d, q), q)
    return s0, s1, s2


@njit(inline="always", cache=True)
def add(p: FixedParams, acc: np.ndarray, vox: Voxels, b: np.uint64, w: Weights, o_i: float) -> None:
    """acc = acc + C'_s·O_i^(f) mod q per channel, O_i^(f) = round(O_i·10^f) (as
    :func:`._fixed.add`, reading the packed corners once for all three channels)."""
    o_f = int(o_i * p.scale_f + 0.5)  # = ⌊O_i·10^f + ½⌋: O_i > 0
    if o_f > 0:
        dv = fixed_weights(w, p.scale_d)
        q = p.q
        if p.wide:
            s0, s1, s2 = corner_sums_mod(vox, b, dv, q)
            acc[0] = addmod(acc[0], mulmod(s0, o_f, q), q)
            acc[1] = addmod(acc[1], mulmod(s1, o_f, q), q)
            acc[2] = addmod(acc[2], mulmod(s2, o_f, q), q)
        else:
            x0, x1, x2 = corner_sums(vox, b, dv)
            o_over_q = o_f * p.qinv
            r = acc[0] + mulred_float(x0, o_f, o_over_q, q)
            acc[0] = r - q if r >= q else r
            r = acc[1] + mulred_float(x1, o_f, o_over_q, q)
            acc[1] = r - q if r >= q else r
            r = acc[2] + mulred_float(x2, o_f, o_over_q, q)
            acc[2] = r - q if r >= q else r
