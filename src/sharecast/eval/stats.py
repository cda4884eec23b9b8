"""Goodness of fit without scipy: the regularised incomplete gamma function and chi-square.

* :func:`gammaincc` — Q(a, x) = Γ(a, x) / Γ(a) = (1/Γ(a)) ∫_x^∞ t^(a−1) e^(−t) dt, by the power
  series of P = 1 − Q for x < a + 1 and by the Legendre continued fraction of Q otherwise
  (modified Lentz), both to about 1e−15 relative (Numerical Recipes §6.2; Abramowitz & Stegun
  6.5.29 and 6.5.31). Not an approximation such as Wilson–Hilferty: the p-values below are
  used to pass or fail uniformity tests, so they must be right in the tails too.
* :func:`chi2_sf` — P(χ²_ν > s) = Q(ν/2, s/2).
* :func:`chi_square_uniform` — Pearson's test that integer values are uniform on [0, q)
  (the SR-MPVR secrecy claim: a single Shamir share over GF(q) is uniform whatever the secret,
  paper §7.1.1).
"""

from __future__ import annotations

import math
import operator

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["gammaincc", "gammainc", "chi2_sf", "chi_square_uniform", "uniform_bin_edges"]

_EPS = 1e-16
_TINY = 1e-300
_MAX_ITER = 100_000


def _log_prefactor(a: float, x: float) -> float:
    """log(x^a e^−x / Γ(a))."""
    return a * math.log(x) - x - math.lgamma(a)


def _series_p(a: float, x: float) -> float:
    """P(a, x) = x^a e^−x / Γ(a+1) · Σ_{n≥0} x^n / ((a+1)…(a+n))   (A&S 6.5.29), x < a + 1."""
    term = 1.0 / a
    total = term
    ap = a
    for _ in range(_MAX_ITER):
        ap += 1.0
        term *= x / ap
        total += term
        if abs(term) < abs(total) * _EPS:
            return total * math.exp(_log_prefactor(a, x))
    raise ArithmeticError(f"gammainc series did not converge for a={a}, x={x}")


def _continued_fraction_q(a: float, x: float) -> float:
    """Q(a, x) = x^a e^−x / Γ(a) · 1/(x+1−a− 1(1−a)/(x+3−a− 2(2−a)/(x+5−a− …)))
    (A&S 6.5.31), evaluated by the modified Lentz method, x ≥ a + 1."""
    b = x + 1.0 - a
    c = 1.0 / _TINY
    d = 1.0 / b
    h = d
    for i in range(1, _MAX_ITER):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        if abs(d) < _TINY:
            d = _TINY
        c = b + an / c
        if abs(c) < _TINY:
            c = _TINY
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            return h * math.exp(_log_prefactor(a, x))
    raise ArithmeticError(f"gammaincc continued fraction did not converge for a={a}, x={x}")


def _check(a: float, x: float) -> tuple[float, float]:
    a, x = float(a), float(x)
    if not (math.isfinite(a) and a > 0):
        raise ValueError(f"gammaincc needs a > 0, got a={a!r}")
    if math.isnan(x) or x < 0:
        raise ValueError(f"gammaincc needs x >= 0, got x={x!r}")
    return a, x


def _gammaincc_scalar(a: float, x: float) -> float:
    a, x = _check(a, x)
    if x == 0.0:
        return 1.0
    if math.isinf(x):
        return 0.0
    if x < a + 1.0:
        return max(0.0, 1.0 - _series_p(a, x))
    return _continued_fraction_q(a, x)


def _gammainc_scalar(a: float, x: float) -> float:
    a, x = _check(a, x)
    if x == 0.0:
        return 0.0
    if math.isinf(x):
        return 1.0
    if x < a + 1.0:
        return min(1.0, _series_p(a, x))
    return 1.0 - _continued_fraction_q(a, x)


def gammaincc(a: ArrayLike, x: ArrayLike) -> float | np.ndarray:
    """Regularised upper incomplete gamma Q(a, x) = Γ(a, x)/Γ(a), a > 0, x ≥ 0.

    Scalars give a float, arrays (broadcast) a float64 array. Q(1, x) = e^−x,
    Q(1/2, x) = erfc(√x), Q(n, x) = e^−x Σ_{j<n} x^j/j! (the tests check these).
    """
    if np.ndim(a) == 0 and np.ndim(x) == 0:
        return _gammaincc_scalar(float(np.asarray(a)), float(np.asarray(x)))
    aa, xx = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(x, dtype=np.float64))
    out = np.empty(aa.shape, dtype=np.float64)
    for idx in np.ndindex(aa.shape):
        out[idx] = _gammaincc_scalar(float(aa[idx]), float(xx[idx]))
    return out


def gammainc(a: ArrayLike, x: ArrayLike) -> float | np.ndarray:
    """Regularised lower incomplete gamma P(a, x) = 1 − Q(a, x), accurate where P is small."""
    if np.ndim(a) == 0 and np.ndim(x) == 0:
        return _gammainc_scalar(float(np.asarray(a)), float(np.asarray(x)))
    aa, xx = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(x, dtype=np.float64))
    out = np.empty(aa.shape, dtype=np.float64)
    for idx in np.ndindex(aa.shape):
        out[idx] = _gammainc_scalar(float(aa[idx]), float(xx[idx]))
    return out


def chi2_sf(stat: float, df: float) -> float:
    """Survival function of the chi-square distribution: P(χ²_df > stat) = Q(df/2, stat/2)."""
    if not df > 0:
        raise ValueError(f"degrees of freedom must be positive, got {df!r}")
    if stat < 0:
        raise ValueError(f"a chi-square statistic is non-negative, got {stat!r}")
    return float(_gammaincc_scalar(df / 2.0, stat / 2.0))


def uniform_bin_edges(q: int, bins: int) -> np.ndarray:
    """Integer edges e_j = ⌈j·q/bins⌉, j = 0..bins, of ``bins`` near-equal bins of [0, q).

    Bin j holds the integers e_j ≤ v < e_{j+1}; computed with Python integers (q < 2^63), so
    q·bins never overflows. Returned as int64 (bins + 1,).
    """
    q = operator.index(q)
    bins = operator.index(bins)
    if q < 2 or q > 2**63 - 1:
        raise ValueError(f"q must be in [2, 2^63), got {q}")
    if not 2 <= bins <= q:
        raise ValueError(f"bins must be in [2, q], got {bins}")
    return np.array([-((-j * q) // bins) for j in range(bins + 1)], dtype=np.int64)


def chi_square_uniform(values: ArrayLike, q: int, bins: int = 64) -> tuple[float, float]:
    """Pearson's chi-square test that integer ``values`` are uniform on [0, q).

    The values are put in the ``bins`` bins of :func:`uniform_bin_edges`; with observed
    counts O_j, bin widths w_j and N values, the expected counts are E_j = N·w_j/q and

        X² = Σ_j (O_j − E_j)² / E_j,    p = P(χ²_{bins−1} > X²) = Q((bins − 1)/2, X²/2).

    Returns ``(X², p)``. A value outside [0, q) is an error, not a count. For the asymptotic
    chi-square law to hold every E_j should be at least 5: fewer values are refused.
    """
    v = np.asarray(values)
    if v.dtype.kind not in "iu":
        raise TypeError(f"values must be integers, got dtype {v.dtype}")
    v = v.reshape(-1)
    edges = uniform_bin_edges(q, bins)
    n = v.size
    widths = np.diff(edges).astype(np.float64)
    expected = n * widths / float(q)
    if n == 0 or expected.min() < 5.0:
        raise ValueError(
            f"{n} values are too few for {bins} bins (need >= 5 expected per bin): "
            "use fewer bins or more values"
        )
    if int(v.min()) < 0 or int(v.max()) >= q:
        raise ValueError(
            f"values must lie in [0, q) = [0, {q}), got [{int(v.min())}, {int(v.max())}]"
        )
    if v.dtype.kind == "u":
        v = v.astype(np.uint64)
        idx = np.searchsorted(edges.astype(np.uint64), v, side="right") - 1
    else:
        idx = np.searchsorted(edges, v.astype(np.int64), side="right") - 1
    observed = np.bincount(idx, minlength=bins).astype(np.float64)
    stat = float(np.sum((observed - expected) ** 2 / expected))
    return stat, chi2_sf(stat, bins - 1)
