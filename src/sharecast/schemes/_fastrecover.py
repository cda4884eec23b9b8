"""One-pass numba kernels for the client's recovery from exactly k share images.

Each reads the k share images once, in parallel over pixels, and writes the uint8 colour:

* SR-MPVR: C' = Σ_p λ_p C'_p mod q (Lagrange at 0, Shoup products by the constant λ_p),
  colour = ⌊C' / 10^(d+f)⌋, and counts values above (255 + ε_max)·10^(d+f) and share
  values outside [0, q).
* SR-MSSS: C = (Σ_p n_p C_p) / D with λ_p = n_p / D (exact rational coefficients over a
  common denominator, as :func:`sharecast.sharing._lagrange.apply_rational_rows`), colour ⌊C⌋.
* SR-RSS: the R, G, B rows of the inverse Vandermonde matrix over a common denominator D:
  N = Σ_j n_j y_j is an exact integer, colour = ⌊N / (D·10^g)⌋.

Division of exact integers below 2^53 by an integer below 2^53 rounds to the nearest
double; its floor equals the exact integer floor because a true quotient m − δ with
δ > 0 has δ ≥ 1/(D·10^g), far above half an ulp.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from fractions import Fraction
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import DTypeLike

from ..field import FLOAT_MULMOD_LIMIT, mulmod_float, mulmod_shoup

Arrays = tuple[np.ndarray, ...]


@njit(cache=True)
def _lincomb_float(ys: Arrays, lam: np.ndarray, q: Any, acc: np.ndarray) -> Any:
    """acc = Σ_j λ_j·ys_j mod q (q < 2^50, float quotients), one pass per share so the
    inner loop vectorises; ``ys`` a tuple of k flat int64 arrays. Returns the number of
    share values outside [0, q)."""
    n = acc.size
    acc[:] = 0
    bad = 0
    for j in range(len(ys)):
        lj = lam[j]
        fj = lj / q
        yj = ys[j]
        for i in range(n):
            y = yj[i]
            bad += (y < 0) | (y >= q)
            a = acc[i] + mulmod_float(y, lj, fj, q)
            if a >= q:
                a -= q
            acc[i] = a
    return bad


@njit(cache=True)
def _lincomb_shoup(
    ys: Arrays, lam: np.ndarray, lam_pre: np.ndarray, q: Any, acc: np.ndarray
) -> Any:
    """As :func:`_lincomb_float` for any q < 2^62, with Shoup products."""
    n = acc.size
    acc[:] = 0
    bad = 0
    for j in range(len(ys)):
        yj = ys[j]
        for i in range(n):
            y = yj[i]
            if y < 0 or y >= q:
                bad += 1
                y = np.int64(0)
            a = acc[i] + mulmod_shoup(y, lam[j], lam_pre[j], q)
            if a >= q:
                a -= q
            acc[i] = a
    return bad


@njit(cache=True)
def _colours(acc: np.ndarray, scale: Any, limit: Any, out: np.ndarray) -> Any:
    """out = min(⌊acc/scale⌋, 255) (exact integer floor from a corrected float quotient);
    returns how many acc exceed ``limit``."""
    inv = 1.0 / scale
    over = 0
    for i in range(acc.size):
        a = acc[i]
        over += a > limit
        c = np.int64(float(a) * inv)
        if c * scale > a:
            c -= 1
        elif (c + 1) * scale <= a:
            c += 1
        out[i] = np.uint8(255 if c > 255 else c)
    return over


#: share counts the fused kernels take (fewer are padded with zero coefficients)
FUSED = 5


def _pad(ys: Arrays, coeffs: np.ndarray, to: int = FUSED) -> tuple[Arrays, np.ndarray]:
    """Pad to ``to`` shares: extra shares repeat the first with coefficient 0, which adds
    exact zeros (the sums and their order are unchanged)."""
    m = len(ys)
    extra = to - m
    c = np.concatenate([coeffs, np.zeros(coeffs.shape[:-1] + (extra,), coeffs.dtype)], axis=-1)
    return tuple(ys) + (ys[0],) * extra, c


@njit(inline="always", cache=True)
def _out_of_field(a: Any, q: Any) -> Any:
    return (a < 0) | (a >= q)


@njit(inline="always", cache=True)
def _add_term(acc: Any, a: Any, lam: Any, f: Any, q: Any) -> Any:
    """(acc + a·λ) mod q for acc, a in [0, q)."""
    acc += mulmod_float(a, lam, f, q)
    return acc - q if acc >= q else acc


@njit(inline="always", cache=True)
def _store_colour(acc: Any, scale: Any, inv: Any, out: np.ndarray, i: Any) -> None:
    """out[i] = min(⌊acc / scale⌋, 255), the exact integer floor from a float quotient."""
    c = np.int64(float(acc) * inv)
    if c * scale > acc:
        c -= 1
    elif (c + 1) * scale <= acc:
        c += 1
    out[i] = np.uint8(255 if c > 255 else c)


@njit(cache=True)
def _mpvr_fused3(
    ys: Arrays, lam: np.ndarray, q: Any, scale: Any, limit: Any, out: np.ndarray
) -> Any:
    """Three shares (the default k) in one pass, the sum kept in a register."""
    y0, y1, y2 = ys
    l0, l1, l2 = lam[0], lam[1], lam[2]
    f0, f1, f2 = l0 / q, l1 / q, l2 / q
    inv = 1.0 / scale
    bad = 0
    over = 0
    for i in range(out.size):
        a0, a1, a2 = y0[i], y1[i], y2[i]
        bad += _out_of_field(a0, q) | _out_of_field(a1, q) | _out_of_field(a2, q)
        acc = _add_term(_add_term(mulmod_float(a0, l0, f0, q), a1, l1, f1, q), a2, l2, f2, q)
        over += acc > limit
        _store_colour(acc, scale, inv, out, i)
    return over, bad


@njit(cache=True)
def _mpvr_fused(
    ys: Arrays, lam: np.ndarray, q: Any, scale: Any, limit: Any, out: np.ndarray
) -> Any:
    """Five shares in one pass, the sum kept in a register (float-quotient mulmod)."""
    y0, y1, y2, y3, y4 = ys
    l0, l1, l2, l3, l4 = lam[0], lam[1], lam[2], lam[3], lam[4]
    f0, f1, f2, f3, f4 = l0 / q, l1 / q, l2 / q, l3 / q, l4 / q
    inv = 1.0 / scale
    bad = 0
    over = 0
    for i in range(out.size):
        a0, a1, a2, a3, a4 = y0[i], y1[i], y2[i], y3[i], y4[i]
        bad += (
            _out_of_field(a0, q)
            | _out_of_field(a1, q)
            | _out_of_field(a2, q)
            | _out_of_field(a3, q)
            | _out_of_field(a4, q)
        )
        acc = _add_term(_add_term(mulmod_float(a0, l0, f0, q), a1, l1, f1, q), a2, l2, f2, q)
        acc = _add_term(_add_term(acc, a3, l3, f3, q), a4, l4, f4, q)
        over += acc > limit
        _store_colour(acc, scale, inv, out, i)
    return over, bad


@njit(cache=True)
def _rational_fused(
    ys: Arrays, nums: np.ndarray, den: np.ndarray, scale: float, offset: float, out: np.ndarray
) -> None:
    """Five shares in one pass per row:
    out[r] = clip(⌊Σ_j nums[r, j]·y_j / (den_r·scale) + offset⌋)."""
    y0, y1, y2, y3, y4 = ys
    for r in range(nums.shape[0]):
        c0, c1, c2, c3, c4 = nums[r, 0], nums[r, 1], nums[r, 2], nums[r, 3], nums[r, 4]
        d = den[r] * scale
        for i in range(out.shape[1]):
            v = math.floor(
                (((c0 * y0[i] + c1 * y1[i]) + c2 * y2[i]) + c3 * y3[i] + c4 * y4[i]) / d + offset
            )
            out[r, i] = np.uint8(0 if v < 0 else (255 if v > 255 else v))


def mpvr_kernel(
    ys: Arrays,
    lam: np.ndarray,
    lam_pre: np.ndarray,
    q: int,
    scale: int,
    limit: int,
    out: np.ndarray,
) -> tuple[int, int]:
    """SR-MPVR colour from k shares: ys a tuple of k flat int64 arrays → out (N,) uint8.

    Returns ``(values above limit, share values outside [0, q))``. Serial and in two
    vectorisable passes: for a few-millisecond pass over 512² pixels, waking a thread
    pool costs more than a second core gains on this memory-bound loop.
    """
    if q < FLOAT_MULMOD_LIMIT and len(ys) <= FUSED:
        args = (np.int64(q), np.int64(scale), np.int64(limit), out)
        if len(ys) <= 3:
            pys, plam = _pad(ys, lam, 3)
            over, bad = _mpvr_fused3(pys, plam, *args)
        else:
            pys, plam = _pad(ys, lam)
            over, bad = _mpvr_fused(pys, plam, *args)
        return int(over), int(bad)
    acc = np.empty(out.size, dtype=np.int64)
    if q < FLOAT_MULMOD_LIMIT:
        bad = _lincomb_float(ys, lam, np.int64(q), acc)
    else:
        bad = _lincomb_shoup(ys, lam, lam_pre, np.int64(q), acc)
    over = _colours(acc, np.int64(scale), np.int64(limit), out)
    return int(over), int(bad)


@njit(cache=True)
def _rational_loop(
    ys: Arrays, nums: np.ndarray, den: np.ndarray, scale: float, offset: float, out: np.ndarray
) -> None:
    """ys a tuple of m flat arrays (float64 or int64), nums (r, m) float64 numerators,
    den (r,) -> out (r, N) uint8 = clip(⌊(Σ_j nums[r, j]·ys_j) / (den_r·scale)⌋, 0, 255);
    one vectorisable pass per share and row."""
    r_rows, m = nums.shape
    n = out.shape[1]
    acc = np.empty(n)
    for r in range(r_rows):
        acc[:] = 0.0
        for j in range(m):
            c = nums[r, j]
            yj = ys[j]
            for i in range(n):
                acc[i] += c * yj[i]
        d = den[r] * scale
        for i in range(n):
            v = math.floor(acc[i] / d + offset)
            out[r, i] = np.uint8(0 if v < 0 else (255 if v > 255 else v))


def rational_kernel(
    ys: Arrays,
    nums: np.ndarray,
    den: np.ndarray,
    scale: float,
    out: np.ndarray,
    offset: float = 0.0,
) -> None:
    """out (r, N) uint8 = clip(⌊(Σ_j nums[r, j]·ys_j) / (den_r·scale) + offset⌋, 0, 255) for
    a tuple of m flat share arrays (one fused pass for m ≤ 5, else one pass per share)."""
    if len(ys) <= FUSED and len({a.dtype for a in ys}) == 1:
        pys, pnums = _pad(ys, nums)
        _rational_fused(pys, pnums, den, float(scale), float(offset), out)
    else:
        _rational_loop(ys, nums, den, float(scale), float(offset), out)


def rational_rows(rows: Iterable[Sequence[Fraction]]) -> tuple[np.ndarray, np.ndarray]:
    """Exact rational rows (tuples of Fractions) as integer numerators over a common
    denominator per row: ``(nums (r, m) float64, den (r,) float64)``."""
    nums, dens = [], []
    for row in rows:
        den = math.lcm(*(f.denominator for f in row))
        nums.append([float(f.numerator * (den // f.denominator)) for f in row])
        dens.append(float(den))
    return np.array(nums), np.array(dens)


def flat_views(arrays: Iterable[np.ndarray], dtype: DTypeLike | None = None) -> Arrays:
    """The arrays as a tuple of flat contiguous arrays (of ``dtype`` if given; views when
    they already are). The kernels convert element by element, so no copy is needed for
    int64 or float32 share images."""
    return tuple(np.ascontiguousarray(a, dtype=dtype).reshape(-1) for a in arrays)


@njit(cache=True)
def finite_count(ys: Arrays) -> Any:
    """Number of non-finite values in the tuple of flat arrays ys."""
    bad = 0
    for j in range(len(ys)):
        yj = ys[j]
        for i in range(yj.size):
            bad += not math.isfinite(yj[i])
    return bad


@njit(cache=True)
def outside_count(ys: Arrays, his: np.ndarray) -> Any:
    """Number of values of the flat arrays ys with not (0 <= ys[j][i] <= his[j]): values
    outside the range honest share images take, NaN and ±inf included (a NaN fails both
    comparisons, so it is counted, never passed)."""
    bad = 0
    for j in range(len(ys)):
        yj = ys[j]
        h = his[j]
        for i in range(yj.size):
            v = yj[i]
            bad += not (v >= 0 and v <= h)
    return bad
