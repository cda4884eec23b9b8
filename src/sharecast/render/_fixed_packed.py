"""Fixed-point compositing mod q over a **packed** pool (:mod:`.packing`): the SR-MPVR
datacenter renderer reading three 42-bit share values from two int64 words per voxel.

The same arithmetic as :mod:`._fixed` (paper eqs. 7, 8, 10, 11, 17, 18):

    C'_{s,p} = Σ_v C_{v,p} D_v^(d)  mod q,   C'_p = Σ_i C'_{s_i,p} O_i^(f)  mod q

with the 8 corners' values unpacked first (``c0 = w0 & (2^42 − 1)``, ``c1 = ((w0 >> 42) &
(2^22 − 1)) | (w1 & (2^20 − 1)) << 22``, ``c2 = w1 >> 20``). The int64 8-corner sums
are the same integers as the unpacked pool's (integer addition in another
order), reduced the same way, so every share pixel is the same residue: a packed pool
renders the same share image bit for bit. ``CHANNELS = 3``: the loop's accumulators
count channels, not the pool's two words. (Engine: ``engine/csrc/arith.hpp``, ``PackedArith``.)
"""

from __future__ import annotations

import numpy as np

from ._fixed import FixedParams

#: the engine's name of this arithmetic
KIND = "packed"
ACC = np.int64
COMPOSITES = True
#: accumulator channels (the pool has 2 words per voxel)
CHANNELS = 3

__all__ = ["ACC", "CHANNELS", "COMPOSITES", "KIND", "FixedParams"]
