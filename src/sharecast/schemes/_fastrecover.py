"""One-pass kernels for the client's recovery from exactly k share images (compiled at
install: ``sharecast.engine._numeric``, ``csrc/numeric/recover.cpp``).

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

The float sums are evaluated in the order written here, element by element converted to
float64, without FMA contraction (``-ffp-contract=off``): bit for bit what the former numba
kernels computed. Floors convert as the machine does (NaN or out of int64's range: −2^63,
so such a pixel clips to 0).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from fractions import Fraction
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from ..engine.numeric import _numeric, need
from ..field import FLOAT_MULMOD_LIMIT

Arrays = tuple[np.ndarray, ...]


#: the share dtypes the compiled kernels read (others are converted to float64 first: the
#: kernels convert each value to float64 before they multiply, so that is the same sum)
_SHARE_DTYPES = (np.dtype(np.int64), np.dtype(np.float64), np.dtype(np.float32))


def _shares(ys: Arrays, dtypes: Sequence[np.dtype] = _SHARE_DTYPES) -> Arrays:
    """The share arrays checked for the kernels: a non-empty tuple of flat C-contiguous
    arrays of one size, each of a dtype the kernels read (others become float64)."""
    if not isinstance(ys, tuple | list) or not ys:
        raise ValueError("ys must be a non-empty tuple of flat arrays")
    out = []
    for a in ys:
        arr = np.ascontiguousarray(a).reshape(-1) if np.ndim(a) == 1 else np.asarray(a)
        if arr.dtype not in dtypes:
            if len(dtypes) == 1:
                raise ValueError(f"share arrays must be {dtypes[0]}, got {arr.dtype}")
            arr = arr.astype(np.float64)
        out.append(need(arr, arr.dtype, 1, "share array"))
    if len({a.size for a in out}) != 1:
        raise ValueError("share arrays must have one size")
    return tuple(out)


def _lincomb_float(ys: Arrays, lam: np.ndarray, q: Any, acc: np.ndarray) -> Any:
    """acc = Σ_j λ_j·ys_j mod q (q < 2^50, float quotients ``mulmod_float`` with
    f_j = λ_j/q), one pass per share so the inner loop vectorises; ``ys`` a tuple of k flat
    int64 arrays. Returns the number of share values outside [0, q)."""
    ys = _shares(ys, (np.dtype(np.int64),))
    need(acc, np.int64, 1, "acc", writeable=True)
    none = np.empty(0, dtype=np.uint64)  # no Shoup constants: float quotients
    return _numeric.mpvr_lincomb(ys, need(lam, np.int64, 1, "lam"), none, int(q), acc)


def _lincomb_shoup(
    ys: Arrays, lam: np.ndarray, lam_pre: np.ndarray, q: Any, acc: np.ndarray
) -> Any:
    """As :func:`_lincomb_float` for any q < 2^62, with Shoup products (a share value
    outside [0, q) counts and adds 0)."""
    ys = _shares(ys, (np.dtype(np.int64),))
    need(acc, np.int64, 1, "acc", writeable=True)
    return _numeric.mpvr_lincomb(
        ys, need(lam, np.int64, 1, "lam"), need(lam_pre, np.uint64, 1, "lam_pre"), int(q), acc
    )


def _colours(acc: np.ndarray, scale: Any, limit: Any, out: np.ndarray) -> Any:
    """out = min(⌊acc/scale⌋, 255) (exact integer floor from a corrected float quotient:
    c = int(acc·(1/scale)), less 1 if c·scale > acc, plus 1 if (c + 1)·scale ≤ acc);
    returns how many acc exceed ``limit``."""
    need(acc, np.int64, 1, "acc")
    need(out, np.uint8, 1, "out", writeable=True)
    return _numeric.mpvr_colours(acc, int(scale), int(limit), out)


#: share counts the fused kernels take (fewer are padded with zero coefficients)
FUSED = 5


def _pad(ys: Arrays, coeffs: np.ndarray, to: int = FUSED) -> tuple[Arrays, np.ndarray]:
    """Pad to ``to`` shares: extra shares repeat the first with coefficient 0, which adds
    exact zeros (the sums and their order are unchanged)."""
    m = len(ys)
    extra = to - m
    c = np.concatenate([coeffs, np.zeros(coeffs.shape[:-1] + (extra,), coeffs.dtype)], axis=-1)
    return tuple(ys) + (ys[0],) * extra, c


def _mpvr_fused3(
    ys: Arrays, lam: np.ndarray, q: Any, scale: Any, limit: Any, out: np.ndarray
) -> Any:
    """Three shares (the default k) in one pass, the sum kept in a register:
    acc = ((λ_0 y_0 mod q) + λ_1 y_1 mod q) + λ_2 y_2 mod q (float-quotient ``mulmod_float``,
    f_j = λ_j/q), then the colour as :func:`_colours`. Returns (over, bad): pixels above
    ``limit`` and pixels with a share value outside [0, q)."""
    return _fused(ys, lam, q, scale, limit, out, 3)


def _mpvr_fused(
    ys: Arrays, lam: np.ndarray, q: Any, scale: Any, limit: Any, out: np.ndarray
) -> Any:
    """Five shares in one pass, the sum kept in a register (float-quotient mulmod)."""
    return _fused(ys, lam, q, scale, limit, out, 5)


def _fused(
    ys: Arrays, lam: np.ndarray, q: Any, scale: Any, limit: Any, out: np.ndarray, k: int
) -> tuple[int, int]:
    ys = _shares(ys, (np.dtype(np.int64),))
    if len(ys) != k:
        raise ValueError(f"the fused kernel takes {k} shares, got {len(ys)}")
    need(out, np.uint8, 1, "out", writeable=True)
    over, bad = _numeric.mpvr_fused(
        ys, need(lam, np.int64, 1, "lam"), int(q), int(scale), int(limit), out
    )
    return over, bad


def _rational_fused(
    ys: Arrays, nums: np.ndarray, den: np.ndarray, scale: float, offset: float, out: np.ndarray
) -> None:
    """Five shares in one pass per row:
    out[r] = clip(⌊((((c0·y0 + c1·y1) + c2·y2) + c3·y3) + c4·y4) / (den_r·scale) + offset⌋)."""
    ys = _shares(ys)
    if len(ys) != FUSED or len({a.dtype for a in ys}) != 1:
        raise ValueError("the fused kernel takes five shares of one dtype")
    _rational(ys, nums, den, scale, offset, out, True)


def _rational(
    ys: Arrays,
    nums: np.ndarray,
    den: np.ndarray,
    scale: float,
    offset: float,
    out: np.ndarray,
    fused: bool,
) -> None:
    need(nums, np.float64, 2, "nums")
    need(den, np.float64, 1, "den")
    need(out, np.uint8, 2, "out", writeable=True)
    if nums.shape != (den.size, len(ys)) or out.shape != (den.size, ys[0].size):
        raise ValueError("nums, den and out do not fit the shares")
    _numeric.rational(ys, nums, den, float(scale), float(offset), out, fused)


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


def _rational_loop(
    ys: Arrays, nums: np.ndarray, den: np.ndarray, scale: float, offset: float, out: np.ndarray
) -> None:
    """ys a tuple of m flat arrays (float64 or int64), nums (r, m) float64 numerators,
    den (r,) -> out (r, N) uint8 = clip(⌊(Σ_j nums[r, j]·ys_j) / (den_r·scale)⌋, 0, 255);
    one vectorisable pass per share and row (acc_i = 0.0, then acc_i += c_j·y_j[i] for
    j = 0 … m − 1)."""
    _rational(_shares(ys), nums, den, scale, offset, out, False)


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


def finite_count(ys: Arrays) -> Any:
    """Number of non-finite values in the tuple of flat arrays ys (integers: none)."""
    return _numeric.nonfinite_count(_shares(ys))


def outside_count(ys: Arrays, his: np.ndarray) -> int:
    """Number of values of the flat arrays ys with not (0 <= ys[j][i] <= his[j]): values
    outside the range honest share images take, NaN and ±inf included (a NaN fails both
    comparisons, so it is counted, never passed). numpy: one pass of two comparisons per
    array, as fast as a compiled loop at image sizes."""
    arrs = _shares(ys)
    hi = np.asarray(his)
    if hi.shape != (len(arrs),):
        raise ValueError(f"one bound per share array: {len(arrs)} arrays, bounds {hi.shape}")
    bad = 0
    for y, h in zip(arrs, hi.tolist(), strict=True):
        ok = (y >= 0) & (y <= h)  # NaN: both False
        bad += int(y.size - np.count_nonzero(ok))
    return bad
