"""Secret-shared X-ray ray sum mod q, a sample arithmetic of :mod:`sharecast.render._loop`:
the datacenter renderer of the ``xray`` scheme (:mod:`sharecast.schemes.xray`).

No opacity, no skipping, no termination (``COMPOSITES = False``): every sample of the
ray's interval inside the box of voxel centres is visited, whatever the volume holds, so
the work per ray depends only on the public geometry. Per sample i and corner v

    W_{i,v} = round(D_{i,v}·Δ·10^f)                      (step-weighted trilinear weight)
    S'_p   += Σ_v W_{i,v} s_{v,p}  mod q                  (s_{v,p}: share of μ_v^(d))

with round(x) = ⌊x + ½⌋ (x ≥ 0) and Δ the sample spacing in world units; the caller
reduces the accumulator mod q once per ray (:func:`sharecast.render.shares.render_raysum_mod_q`).

Overflow (proven by the caller before it runs the kernel): Σ_v W_{i,v} ≤ Δ·10^f + 4, so
the 8-corner sum is below (q − 1)(Δ·10^f + 5) < 2^63; each reduced term is below q and a
ray adds at most c of them, c·q < 2^63; 2^11 < q < 2^52 for
:func:`sharecast.field.reduce_float`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..field import reduce_float
from ._fixed import fixed_weights
from ._traverse import Voxels, Weights, channel_at

#: int64 accumulators (a sum of reduced terms, each < q; reduced mod q after the ray)
ACC = np.int64
COMPOSITES = False


class XRayParams(NamedTuple):
    """The modulus q, 1/q, and the weight scale Δ·10^f (float64)."""

    q: int
    qinv: float
    scale: float


@njit(inline="always", cache=True)
def add(
    p: XRayParams, acc: np.ndarray, vox: Voxels, b: np.uint64, w: Weights, weight: float
) -> None:
    """acc += (Σ_v round(D_v·Δ·10^f)·s_v mod q) for every channel (``weight`` is 1)."""
    dv = fixed_weights(w, p.scale)
    for ch in range(acc.size):
        acc[ch] += reduce_float(channel_at(vox, ch, b, dv), p.q, p.qinv)


@njit(inline="always", cache=True)
def merge(p: XRayParams, total: int, part: int) -> int:
    """Two stretches of a ray combined: their sums of reduced terms added (reduced mod q
    after the ray, as one unsegmented sum; the bound c·(q − 1) < 2^63 covers the total)."""
    return total + part
