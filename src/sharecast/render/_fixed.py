"""Fixed-point compositing mod q, a sample arithmetic of :mod:`sharecast.render._loop`:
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
:func:`sharecast.field.mulred_float` (exact for quotients below 2^50), and added to the
accumulator with one conditional subtraction (acc + r < 2q). Each step yields the same
residue mod q as reducing x first, so the share image is the same integer image.
Otherwise every product goes through :func:`sharecast.field.mulmod`, which is exact for
any q < 2^62.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..field import addmod, mpvr_fused_ok, mulmod, mulred_float
from ._traverse import FixedWeights, Voxels, Weights, channel_at, corner_index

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
        wide = bool(wide) or not mpvr_fused_ok(q, d, f)
        return cls(int(q), 1.0 / q, float(10**d), float(10**f), wide)


@njit(inline="always", cache=True)
def fixed_weights(w: Weights, scale: float) -> FixedWeights:
    """D_v^(d) = ⌊D_v·10^d + ½⌋ for the 8 corners (eq. 7), as the truncation
    ``int(D_v·10^d + ½)`` (the same integer: D_v ≥ 0 and scale > 0)."""
    return (
        int(w[0] * scale + 0.5),
        int(w[1] * scale + 0.5),
        int(w[2] * scale + 0.5),
        int(w[3] * scale + 0.5),
        int(w[4] * scale + 0.5),
        int(w[5] * scale + 0.5),
        int(w[6] * scale + 0.5),
        int(w[7] * scale + 0.5),
    )


@njit(inline="always", cache=True)
def channel_mod(vox: Voxels, ch: int, b: np.uint64, dv: FixedWeights, q: int) -> int:
    """Σ_v C_v D_v^(d) mod q with every product and sum reduced (any q < 2^62)."""
    cs = 0
    for c in range(8):
        if dv[c] != 0:
            cs = addmod(cs, mulmod(vox.values[corner_index(vox, b, c), ch], dv[c], q), q)
    return cs


@njit(inline="always", cache=True)
def add(p: FixedParams, acc: np.ndarray, vox: Voxels, b: np.uint64, w: Weights, o_i: float) -> None:
    """acc = acc + C'_s·O_i^(f) mod q with O_i^(f) = round(O_i·10^f) (nothing when it is 0).

    D^(d) and O^(f)/q are formed once per sample for all channels.
    """
    o_f = int(o_i * p.scale_f + 0.5)  # = ⌊O_i·10^f + ½⌋: O_i > 0
    if o_f > 0:
        dv = fixed_weights(w, p.scale_d)
        q = p.q
        if p.wide:
            for ch in range(acc.size):
                acc[ch] = addmod(acc[ch], mulmod(channel_mod(vox, ch, b, dv, q), o_f, q), q)
        else:
            o_over_q = o_f * p.qinv
            for ch in range(acc.size):
                r = acc[ch] + mulred_float(channel_at(vox, ch, b, dv), o_f, o_over_q, q)
                if r >= q:
                    r -= q
                acc[ch] = r


@njit(inline="always", cache=True)
def merge(p: FixedParams, total: int, part: int) -> int:
    """Two consecutive stretches of a ray combined: C' = C'_front + C'_back mod q (both in
    [0, q), so the sum is below 2q: exact on either path)."""
    if p.wide:
        return int(addmod(total, part, p.q))
    r = total + part
    return r - p.q if r >= p.q else r
