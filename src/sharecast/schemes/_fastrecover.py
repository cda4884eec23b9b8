"""One-pass numba kernels for the client's recovery from exactly k share images.

Each reads the k share images once, in parallel over pixels, and writes the uint8 colour:

* SR-MPVR: C' = Σ_p λ_p C'_p mod q (Lagrange at 0, Shoup products by the constant λ_p),
  colour = ⌊C' / 10^(d+f)⌋, and counts values above (255 + ε_max)·10^(d+f) and share
  values outside [0, q).
* SR-MSSS: C = (Σ_p n_p C_p) / D with λ_p = n_p / D (exact rational coefficients over a
  common denominator, as :func:`sharecast.sharing.apply_rational_rows`), colour ⌊C⌋.
* SR-RSS: the R, G, B rows of the inverse Vandermonde matrix over a common denominator D:
  N = Σ_j n_j y_j is an exact integer, colour = ⌊N / (D·10^g)⌋.

Division of exact integers below 2^53 by an integer below 2^53 rounds to the nearest
double; its floor equals the exact integer floor because a true quotient m − δ with
δ > 0 has δ ≥ 1/(D·10^g), far above half an ulp.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..field import mulmod_shoup

#: below this modulus :func:`mulmod_float` is exact (quotients < 2^50)
FLOAT_MULMOD_LIMIT = 2**50


@njit(inline="always", cache=True)
def mulmod_float(a, c, c_over_q, q):
    """a·c mod q for a, c in [0, q), q < 2^50, given c_over_q = c/q (float64).

    h = ⌊a·(c/q)⌋ is within ±1 of ⌊a·c/q⌋ (a·c/q < 2^50, float64 relative error below
    2^−51), so a·c − h·q lies in [−q, 2q): computed in wrapping 64-bit arithmetic it is
    exact, and one correction brings it into [0, q).
    """
    h = np.int64(a * c_over_q)
    r = np.int64(np.uint64(a) * np.uint64(c) - np.uint64(h) * np.uint64(q))
    if r < 0:
        r += q
    elif r >= q:
        r -= q
    return r


@njit(inline="always", cache=True)
def _finish(acc, q, limit, scale, inv_scale, flag, out, flags, i):
    """Flag C' above ``limit`` and store ⌊C'/scale⌋ clamped to 255 (exact integer floor)."""
    if acc > limit:
        flag |= np.uint8(1)
    c = np.int64(acc * inv_scale)
    if c * scale > acc:
        c -= 1
    elif (c + 1) * scale <= acc:
        c += 1
    out[i] = np.uint8(255 if c > 255 else c)
    flags[i] = flag


@njit(parallel=True, cache=True)
def mpvr_kernel_float(ys, lam, q, scale, limit, out, flags):
    """q < 2^50: ys (k, N) int64 -> out (N,) uint8 colour ⌊C'/scale⌋ clamped, and flags (N,)
    uint8: bit 0 = C' above ``limit``, bit 1 = a share value outside [0, q). Flags instead
    of reductions keep the parallel loop free of shared counters."""
    k, n = ys.shape
    lam_q = lam.astype(np.float64) / q
    inv_scale = 1.0 / scale
    for i in prange(n):
        acc = np.int64(0)
        flag = np.uint8(0)
        for j in range(k):
            y = ys[j, i]
            if y < 0 or y >= q:
                flag |= np.uint8(2)
                y = np.int64(0)
            acc += mulmod_float(y, lam[j], lam_q[j], q)
            if acc >= q:
                acc -= q
        _finish(acc, q, limit, scale, inv_scale, flag, out, flags, i)


@njit(parallel=True, cache=True)
def mpvr_kernel_shoup(ys, lam, lam_pre, q, scale, limit, out, flags):
    """As :func:`mpvr_kernel_float` for any q < 2^62, with Shoup products (``lam_pre``)."""
    k, n = ys.shape
    inv_scale = 1.0 / scale
    for i in prange(n):
        acc = np.int64(0)
        flag = np.uint8(0)
        for j in range(k):
            y = ys[j, i]
            if y < 0 or y >= q:
                flag |= np.uint8(2)
                y = np.int64(0)
            acc += mulmod_shoup(y, lam[j], lam_pre[j], q)
            if acc >= q:
                acc -= q
        _finish(acc, q, limit, scale, inv_scale, flag, out, flags, i)


def mpvr_kernel(ys, lam, lam_pre, q, scale, limit, out, flags) -> None:
    """The SR-MPVR recovery kernel for this q (float quotients below 2^50, else Shoup)."""
    if q < FLOAT_MULMOD_LIMIT:
        mpvr_kernel_float(ys, lam, q, scale, limit, out, flags)
    else:
        mpvr_kernel_shoup(ys, lam, lam_pre, q, scale, limit, out, flags)


@njit(parallel=True, cache=True)
def rational_kernel(ys, nums, den, scale, out):
    """ys (m, N) float64/int64, nums (m,) float64 numerators -> out (N,) uint8 =
    clip(⌊(Σ_j nums_j·ys_j) / (den·scale)⌋, 0, 255)."""
    m, n = ys.shape
    d = den * scale
    for i in prange(n):
        acc = 0.0
        for j in range(m):
            acc += nums[j] * ys[j, i]
        c = math.floor(acc / d)
        out[i] = np.uint8(0 if c < 0 else (255 if c > 255 else c))


@njit(parallel=True, cache=True)
def finite_count(ys) -> int:
    """Number of non-finite values in ys (m, N)."""
    m, n = ys.shape
    bad = 0
    for i in prange(n):
        for j in range(m):
            if not math.isfinite(ys[j, i]):
                bad += 1
    return bad


def stack_flat(arrays, dtype) -> np.ndarray:
    """(m, N) contiguous stack of the arrays, flattened, in ``dtype`` (one copy)."""
    first = arrays[0]
    out = np.empty((len(arrays), first.size), dtype=dtype)
    for j, a in enumerate(arrays):
        out[j] = a.reshape(-1)
    return out
