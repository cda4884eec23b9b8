"""Fixed-point compositing mod q, a sample arithmetic of the engine's traversal
(``engine/csrc/arith.hpp``: ``FixedArith``):
the SR-MPVR datacenter renderer (paper §5, §6.2.3).

Same traversal, weights, opacities O_i and termination as float compositing
(bit-identical), then

    D_v^(d) = round(D_v·10^d),   O_i^(f) = round(O_i·10^f)          (eqs. 7, 10)
    C'_{s,p} = Σ_v C_{v,p} D_v^(d)  mod q                           (eqs. 8, 17)
    C'_p     = Σ_i C'_{s_i,p} O_i^(f)  mod q                        (eqs. 11, 18)

with round(x) = ⌊x + 0.5⌋ (x ≥ 0), computed as the truncation ``int(x + 0.5)``: the same
integer, since D_v ≥ 0 and O_i > 0 make x + 0.5 positive. A sample with O_i^(f) = 0
contributes nothing, so termination at T < 0.5·10^−f is exact: every later
O_i < 0.5·10^−f rounds to 0.

Overflow: on the fast path (``wide=False``) the caller has proven
8·(q−1)·10^d < 2^63 and (q−1)·10^f + (q−1) < 2^63 (true for the default d = 4,
f = 6, q < 2^42), and :meth:`FixedParams.of` adds :func:`sharecast.field.mpvr_fused_ok`
(8·(q−1)·10^(d+f) < 2^50·q): then the int64 8-corner sum x = Σ_v C_{v,p} D_v^(d) <
2^63 is multiplied by O_i^(f) and reduced in one step, (x·O_i^(f)) mod q by
``mulred_float`` (``engine/csrc/field.hpp``; Python reference
:func:`sharecast.field.mulred_float`; exact for quotients below 2^50), and added to the
accumulator with one conditional subtraction (acc + r < 2q). Each step yields the same
residue mod q as reducing x first, so the share image is the same integer image.
Otherwise every product goes through ``mulmod`` (a 128-bit product), exact for any
q < 2^62. Two brick segments merge as C'_front + C'_back mod q (both < q: exact).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..field import mpvr_fused_ok

#: the engine's name of this arithmetic
KIND = "fixed"
#: int64 accumulators C' in [0, q); compositing by opacity (skipping is exact: A_s = 0
#: gives O_i^(f) = 0)
ACC = np.int64
COMPOSITES = True


class FixedParams(NamedTuple):
    """The modulus q with 1/q, the scales 10^d and 10^f, and whether the int64 fast path is
    unproven (``wide``: every product through the checked ``mulmod``; :meth:`of` sets it
    also where the fused step's bound :func:`sharecast.field.mpvr_fused_ok` fails)."""

    q: int
    qinv: float
    scale_d: float
    scale_f: float
    wide: bool

    @classmethod
    def of(cls, q: int, d: int, f: int, *, wide: bool) -> FixedParams:
        """The constants of (q, d, f); ``wide`` forced where the fast path is unproven."""
        wide = bool(wide) or not mpvr_fused_ok(q, d, f)
        return cls(int(q), 1.0 / q, float(10**d), float(10**f), wide)
