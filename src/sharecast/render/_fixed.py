"""Fixed-point compositing mod q: the SR-MPVR datacenter renderer (paper §5, §6.2.3).

Same traversal, weights and opacities as the float kernel (bit-identical), then

    D_v^(d) = round(D_v·10^d),   O_i^(f) = round(O_i·10^f)          (eqs. 7, 10)
    C'_{s,p} = Σ_v C_{v,p} D_v^(d)  mod q                           (eqs. 8, 17)
    C'_p     = Σ_i C'_{s_i,p} O_i^(f)  mod q                        (eqs. 11, 18)

with round(x) = ⌊x + 0.5⌋ (x ≥ 0). A sample with O_i^(f) = 0 contributes nothing, so
termination at T < 0.5·10^−f is exact: every later O_i < 0.5·10^−f rounds to 0.

Overflow: on the fast path (``wide=False``) the caller has proven
8·(q−1)·10^d < 2^63 and (q−1)·10^f + (q−1) < 2^63 (true for the default d = 4,
f = 6, q < 2^42), so plain int64 products and one reduction per step are exact.
Otherwise every product goes through :func:`sharecast.field.mulmod`, which is
exact for any q < 2^62.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..field import addmod, mulmod
from ._traverse import (
    RAYS_PER_ITEM,
    corner_index,
    empty_skip,
    interp_alpha,
    inverse,
    locate,
    ray,
    sample_range,
    weights,
)


@njit(inline="always", cache=True)
def reduce_fast(x, q, qinv):
    """x mod q for 0 ≤ x < 2^63 and 2^11 < q < 2^53, without an integer division.

    The float quotient x·(1/q) is within ±1 of x/q (x/q < 2^52 and float64's relative
    error ≤ 3·2^−53), so ``h = ⌊x·(1/q)⌋ − 1`` (at least 0) never exceeds ⌊x/q⌋: the
    product h·q ≤ x cannot overflow, and r = x − h·q < 3q needs at most two
    subtractions.
    """
    h = np.int64(x * qinv) - 1
    if h < 0:
        h = 0
    r = x - h * q
    while r >= q:
        r -= q
    return r


@njit(parallel=True, cache=True)
def composite_mod_q(
    shares: np.ndarray,
    alpha: np.ndarray,
    cmax: np.ndarray,
    cshift: int,
    bmax: np.ndarray,
    shift: int,
    cam: np.ndarray,
    nrays: int,
    step: float,
    tau: float,
    skip: bool,
    q: int,
    scale_d: float,
    scale_f: float,
    wide: bool,
    out_c: np.ndarray,
    out_a: np.ndarray,
) -> None:
    """Render int64 share values in [0, q) into ``out_c`` (N, C) int64 mod q and
    ``out_a`` (N,) float64 = 1 − T (identical to the plain renderer's opacity)."""
    nz, ny, nx = alpha.shape
    nch = shares.shape[3]
    af = alpha.reshape(-1)
    vf = shares.reshape(-1, nch)
    sy, sz = np.uint64(nx), np.uint64(nx * ny)
    inv_step = 1.0 / step
    qinv = 1.0 / q
    nitems = (nrays + RAYS_PER_ITEM - 1) // RAYS_PER_ITEM
    for item in prange(nitems):
        dv = np.empty(8, dtype=np.int64)
        acc = np.zeros(nch, dtype=np.int64)
        for r in range(item * RAYS_PER_ITEM, min(nrays, (item + 1) * RAYS_PER_ITEM)):
            acc[:] = 0
            ox, oy, oz, dx, dy, dz = ray(cam, r)
            ix, iy, iz = inverse(dx), inverse(dy), inverse(dz)
            i0, i1 = sample_range(ox, oy, oz, dx, dy, dz, nx, ny, nz, step)
            trans = 1.0
            i = i0
            while i <= i1:
                x0, y0, z0, fx, fy, fz = locate(ox, oy, oz, dx, dy, dz, i * step, nx, ny, nz)
                if skip:
                    nxt = empty_skip(
                        cmax, cshift, bmax, shift, ox, oy, oz, ix, iy, iz, x0, y0, z0, i, inv_step
                    )
                    if nxt >= 0:
                        i = nxt
                        continue
                w = weights(fx, fy, fz)
                b = z0 * sz + y0 * sy + x0
                a_s = interp_alpha(af, b, sy, sz, w)
                if a_s > 1.0:
                    a_s = 1.0
                if a_s > 0.0:
                    o_f = np.int64(math.floor(a_s * trans * scale_f + 0.5))
                    if o_f > 0:
                        for c in range(8):
                            dv[c] = np.int64(math.floor(w[c] * scale_d + 0.5))
                        for ch in range(nch):
                            cs = np.int64(0)
                            if wide:
                                for c in range(8):
                                    if dv[c] != 0:
                                        v = vf[corner_index(b, sy, sz, c), ch]
                                        cs = addmod(cs, mulmod(v, dv[c], q), q)
                                acc[ch] = addmod(acc[ch], mulmod(cs, o_f, q), q)
                            else:
                                for c in range(8):
                                    cs += vf[corner_index(b, sy, sz, c), ch] * dv[c]
                                acc[ch] = reduce_fast(
                                    acc[ch] + reduce_fast(cs, q, qinv) * o_f, q, qinv
                                )
                    trans = trans * (1.0 - a_s)
                    if trans < tau:
                        break
                i += 1
            for ch in range(nch):
                out_c[r, ch] = acc[ch]
            out_a[r] = 1.0 - trans
