"""Secret-shared X-ray ray sum mod q, a sample arithmetic of the engine's traversal
(``engine/csrc/arith.hpp``: ``XRayArith``):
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
``reduce_float`` (``engine/csrc/field.hpp``; Python reference
:func:`sharecast.field.reduce_float`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: the engine's name of this arithmetic
KIND = "xray"
#: int64 accumulators (a sum of reduced terms, each < q; reduced mod q after the ray)
ACC = np.int64
COMPOSITES = False


class XRayParams(NamedTuple):
    """The modulus q, 1/q, and the weight scale Δ·10^f (float64)."""

    q: int
    qinv: float
    scale: float
