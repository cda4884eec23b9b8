"""Lagrange and Vandermonde coefficients, exact, cached per x-set.

GF(q) (section 4.2.2): for distinct x_0..x_{m-1} and a point x*,
    λ_i(x*) = Π_{j != i} (x* - x_j) / (x_i - x_j)  (mod q),   F(x*) = Σ_i λ_i(x*)·F(x_i).
At x* = 0: λ_i = Π_{j != i} x_j / (x_j - x_i).

Over the rationals (SR-MSSS, SR-RSS) the same coefficients are computed exactly with
``fractions.Fraction`` and applied in float64 in the form Σ_i (n_i·y_i) / D with integer n_i
and one common denominator D, so that integer-valued shares reconstruct exactly whenever
Σ n_i·y_i < 2^53 (one correctly rounded division at the end).

Caching follows MPyC's ``thresha._recombination_vector``: ``functools.lru_cache`` on the
tuple of x values.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Iterable
from fractions import Fraction
from functools import lru_cache
from typing import Any, cast

import numpy as np

from ..field import check_modulus, is_prime

__all__ = [
    "as_xs",
    "lagrange_coefficients_at",
    "lagrange_coefficients_at_zero",
    "real_lagrange_coefficients_at",
    "real_lagrange_coefficients_at_zero",
    "exact_lagrange_coefficients",
    "exact_vandermonde_inverse",
    "apply_rational_rows",
]


def as_xs(xs: object) -> tuple[int, ...]:
    """Share numbers as a tuple of distinct Python ints (ValueError otherwise)."""
    try:
        t = tuple(operator.index(x) for x in cast("Iterable[Any]", xs))
    except TypeError as exc:
        raise TypeError(f"share numbers must be integers, got {xs!r}") from exc
    if not t:
        raise ValueError("at least one share number is needed")
    if len(set(t)) != len(t):
        raise ValueError(f"share numbers must be distinct, got {t}")
    return t


@lru_cache(maxsize=1024)
def _check_prime(q: int) -> int:
    q = check_modulus(q)
    if not is_prime(q):
        raise ValueError(f"q = {q} is not prime: Shamir sharing needs a prime field")
    return q


@lru_cache(maxsize=4096)
def _lagrange_mod(xs: tuple[int, ...], x0: int, q: int) -> tuple[int, ...]:
    red = [x % q for x in xs]
    if len(set(red)) != len(red):
        raise ValueError(f"share numbers {xs} are not distinct modulo q = {q}")
    out = []
    for i, xi in enumerate(red):
        num = 1
        den = 1
        for j, xj in enumerate(red):
            if j != i:
                num = num * (x0 - xj) % q
                den = den * (xi - xj) % q
        out.append(num * pow(den, -1, q) % q)
    return tuple(out)


def lagrange_coefficients_at(xs: object, x0: int, q: int) -> tuple[int, ...]:
    """λ_i(x0) mod q for the points xs (prime q < 2^62), as ints in [0, q); cached."""
    qq = _check_prime(int(q))
    return _lagrange_mod(as_xs(xs), operator.index(x0) % qq, qq)


def lagrange_coefficients_at_zero(xs: object, q: int) -> tuple[int, ...]:
    """λ_i(0) = Π_{j != i} x_j / (x_j - x_i) mod q; e.g. xs = (1, 2) -> (2, q - 1), i.e. (2, -1)."""
    return lagrange_coefficients_at(xs, 0, q)


@lru_cache(maxsize=4096)
def _lagrange_exact(xs: tuple[int, ...], x0: int) -> tuple[Fraction, ...]:
    out = []
    for i, xi in enumerate(xs):
        c = Fraction(1)
        for j, xj in enumerate(xs):
            if j != i:
                c *= Fraction(x0 - xj, xi - xj)
        out.append(c)
    return tuple(out)


def exact_lagrange_coefficients(xs: object, x0: int = 0) -> tuple[Fraction, ...]:
    """λ_i(x0) over the rationals, exactly; e.g. xs = (3, 4, 5), x0 = 0 -> (10, -15, 6)."""
    return _lagrange_exact(as_xs(xs), operator.index(x0))


def real_lagrange_coefficients_at(xs: object, x0: int) -> np.ndarray:
    """λ_i(x0) over the rationals as float64 (a fresh array; the exact values are cached)."""
    return np.array([float(c) for c in exact_lagrange_coefficients(xs, x0)], dtype=np.float64)


def real_lagrange_coefficients_at_zero(xs: object) -> np.ndarray:
    """λ_i(0) as float64, e.g. (3, 4, 5) -> [10, -15, 6] (SR-MSSS reconstruction)."""
    return real_lagrange_coefficients_at(xs, 0)


@lru_cache(maxsize=1024)
def _vandermonde_inverse(xs: tuple[int, ...]) -> tuple[tuple[Fraction, ...], ...]:
    m = len(xs)
    # augmented [V | I], V[i][j] = x_i^j; Gauss–Jordan over Q
    a = [
        [Fraction(x) ** j for j in range(m)] + [Fraction(int(i == r)) for i in range(m)]
        for r, x in enumerate(xs)
    ]
    for col in range(m):
        piv = next(r for r in range(col, m) if a[r][col] != 0)
        a[col], a[piv] = a[piv], a[col]
        p = a[col][col]
        a[col] = [v / p for v in a[col]]
        for r in range(m):
            if r != col and a[r][col] != 0:
                fct = a[r][col]
                a[r] = [vr - fct * vc for vr, vc in zip(a[r], a[col], strict=True)]
    return tuple(tuple(row[m:]) for row in a)


def exact_vandermonde_inverse(xs: object) -> tuple[tuple[Fraction, ...], ...]:
    """V^-1 for V[i][j] = x_i^j, exactly: coefficient j of the interpolating polynomial is
    Σ_i V^-1[j][i]·y_i.  Row 0 equals the Lagrange coefficients at 0."""
    return _vandermonde_inverse(as_xs(xs))


def apply_rational_rows(rows: tuple[tuple[Fraction, ...], ...], ys: np.ndarray) -> np.ndarray:
    """out[r] = Σ_i rows[r][i]·ys[i] in float64 as (Σ_i n_{r,i}·ys[i]) / D_r (common D_r).

    ys has shape (m, ...); the result has shape (len(rows), ...).  Exact for integer-valued
    ys while the integer partial sums stay below 2^53.
    """
    y = np.asarray(ys, dtype=np.float64)
    out = np.empty((len(rows),) + y.shape[1:], dtype=np.float64)
    for r, row in enumerate(rows):
        if len(row) != y.shape[0]:
            raise ValueError(f"{y.shape[0]} shares given for {len(row)} coefficients")
        den = math.lcm(*(c.denominator for c in row))
        acc = np.zeros(y.shape[1:], dtype=np.float64)
        for c, yi in zip(row, y, strict=True):
            num = c.numerator * (den // c.denominator)
            if num:
                acc += float(num) * yi
        if den != 1:
            acc /= float(den)
        out[r] = acc
    return out
