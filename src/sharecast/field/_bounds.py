"""Bounds for SR-MPVR: rounding error (paper eqs. 13–15, Theorem 1), q, and int64 fast paths.

Fixed-point rendering (paper section 5): D_v^(d) = round(D_v·10^d), O_i^(f) = round(O_i·10^f),
C' = Σ_i (Σ_v C_v D_v^(d)) O_i^(f) = (C + ε)·10^(d+f)  (eq. 12), with, for c samples per ray,

    |ε| <= 510·c·10^-(f+d) + 127.5·c·10^-f + 1020·10^-d          (eq. 15)

(eq. 14, the lower bound, is printed with +510c·10^-(f+d); the term is -510c·10^-(f+d), which
is what |ε| <= eq. 15 needs).  |ε| <= 1 implies |ε_eff| = |floor(C+ε) - floor(C)| <= 1.

Choice of ε_max.  The modulus must exceed every reconstructed value C' <= (255 + ε_max)·10^(d+f)
(eq. 13).  We take ε_max = 1 by default (``DEFAULT_EPS_MAX``): it is the error the method
promises, and the schemes refuse a ray with more samples than ``max_samples_eq15(d, f)``, so
eq. 15 gives ε <= 1 for every admitted ray.  For d = 4, f = 6 this gives q = 2 560 000 000 013
(< 2^42; the errata's example prime).
"""

from __future__ import annotations

import math
import operator
from fractions import Fraction
from numbers import Rational

from ._floatmod import FLOAT_QUOTIENT_LIMIT, FLOAT_REDUCE_LIMIT
from ._modarith import MAX_MODULUS
from ._primes import next_prime

__all__ = [
    "DEFAULT_D",
    "DEFAULT_F",
    "DEFAULT_EPS_MAX",
    "INT64_MAX",
    "product_fits_int64",
    "mpvr_fast_path_ok",
    "mpvr_fused_ok",
    "epsilon_bound",
    "max_samples_theorem1",
    "max_samples_eq15",
    "mpvr_max_scaled_colour",
    "choose_q",
]

DEFAULT_D = 4
DEFAULT_F = 6
DEFAULT_EPS_MAX = 1
INT64_MAX = 2**63 - 1


def _nonneg_int(name: str, v: int) -> int:
    v = operator.index(v)
    if v < 0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def product_fits_int64(max_a: int, max_b: int) -> bool:
    """True iff every product a·b with 0 <= a <= max_a, 0 <= b <= max_b is < 2^63."""
    return _nonneg_int("max_a", max_a) * _nonneg_int("max_b", max_b) <= INT64_MAX


def mpvr_fast_path_ok(q: int, d: int, f: int) -> bool:
    """True iff the SR-MPVR share render may use plain int64 products, reducing after each step.

    Per sample: Σ over 8 corners of C_{v,p}·D_v^(d) with C < q, D <= 10^d, i.e. at most
    8·(q-1)·10^d; per ray: acc + (C'_s mod q)·O^(f) with acc, C'_s mod q < q and O <= 10^f,
    i.e. at most (q-1)·10^f + (q-1).  Both must be <= 2^63 - 1.  (The renderer reduces the
    8-corner sum once, then multiplies by O^(f), adds and reduces.)
    """
    q = operator.index(q)
    d = _nonneg_int("d", d)
    f = _nonneg_int("f", f)
    if q < 2:
        raise ValueError(f"q must be >= 2, got {q}")
    return bool(8 * (q - 1) * 10**d <= INT64_MAX and (q - 1) * 10**f + (q - 1) <= INT64_MAX)


def mpvr_fused_ok(q: int, d: int, f: int) -> bool:
    """True iff the SR-MPVR share renderer's one-reduction sample step is exact:
    C'_s,p·O^(f) mod q by :func:`sharecast.field.mulred_float` straight from the
    unreduced 8-corner sum x = Σ_v C_{v,p}·D_v^(d) (no reduction of x first).

    Needs x < 2^63 (x ≤ 8·(q−1)·10^d, as in :func:`mpvr_fast_path_ok`), O^(f) ≤ 10^f <
    2^53, 2^11 < q < 2^52 (the fast path's range) and the quotient x·O^(f)/q <
    2^50 (``FLOAT_QUOTIENT_LIMIT``): 8·(q−1)·10^(d+f) < 2^50·q. d = 4, f = 6: 8·10^10 ≪
    2^50 ≈ 1.1·10^15. The accumulator acc + (x·O^(f) mod q) < 2q < 2^63 then needs one
    conditional subtraction.
    """
    q = operator.index(q)
    d = _nonneg_int("d", d)
    f = _nonneg_int("f", f)
    if q < 2:
        raise ValueError(f"q must be >= 2, got {q}")
    return bool(
        2**11 < q < FLOAT_REDUCE_LIMIT
        and 8 * (q - 1) * 10**d <= INT64_MAX
        and 10**f < 2**53
        and 8 * (q - 1) * 10 ** (d + f) < FLOAT_QUOTIENT_LIMIT * q
    )


def _eps_bound_exact(c: int, d: int, f: int) -> Fraction:
    return (
        Fraction(510 * c, 10 ** (f + d)) + Fraction(1275 * c, 10 ** (f + 1)) + Fraction(1020, 10**d)
    )


def epsilon_bound(c: int, d: int, f: int) -> float:
    """Upper bound on |ε| for c samples per ray (eq. 15):
    510c·10^-(f+d) + 127.5c·10^-f + 1020·10^-d."""
    return float(_eps_bound_exact(_nonneg_int("c", c), _nonneg_int("d", d), _nonneg_int("f", f)))


def max_samples_theorem1(d: int, f: int) -> int:
    """Largest c that Theorem 1 covers: c <= 7·10^t with d >= 4 and f >= t + 3, so t = f - 3.

    Returns 0 where the theorem guarantees nothing (d < 4, or f < 3 so that 7·10^t < 1).
    """
    d = _nonneg_int("d", d)
    f = _nonneg_int("f", f)
    if d < 4 or f < 3:
        return 0
    return int(7 * 10 ** (f - 3))


def max_samples_eq15(d: int, f: int, eps: float | Rational = 1) -> int:
    """Largest c >= 0 whose eq. 15 bound is strictly below eps (exact rational arithmetic).

    Returns -1 if even c = 0 fails (the interpolation term 1020·10^-d alone reaches eps),
    so no ray is admissible.  d = 4, f = 6: 7040 (Theorem 1 gives 7000).
    """
    d = _nonneg_int("d", d)
    f = _nonneg_int("f", f)
    e = Fraction(eps)
    base = Fraction(1020, 10**d)
    if base >= e:
        return -1
    slope = Fraction(510, 10 ** (f + d)) + Fraction(1275, 10 ** (f + 1))
    c = math.ceil((e - base) / slope) - 1
    return max(c, 0)


def mpvr_max_scaled_colour(d: int, f: int, eps_max: float | Rational | None = None) -> int:
    """floor((255 + ε_max)·10^(d+f)): the largest C' a real colour can reconstruct to (eq. 13).

    A reconstructed C' above this is evidence of tampering (or of a ray beyond the admitted
    sample count).
    """
    d = _nonneg_int("d", d)
    f = _nonneg_int("f", f)
    e = Fraction(DEFAULT_EPS_MAX if eps_max is None else eps_max)
    if e < 0:
        raise ValueError(f"eps_max must be >= 0, got {eps_max}")
    return int(math.floor((255 + e) * 10 ** (d + f)))


def choose_q(
    d: int = DEFAULT_D, f: int = DEFAULT_F, eps_max: float | Rational | None = None
) -> int:
    """Smallest prime q > (255 + ε_max)·10^(d+f) (section 6.2.1); ε_max defaults to 1.

    Raises ValueError if that prime is not below 2^62 (the field arithmetic's limit).
    d = 4, f = 6 -> 2 560 000 000 013.
    """
    bound = mpvr_max_scaled_colour(d, f, eps_max)
    q = next_prime(bound)
    if q >= MAX_MODULUS:
        raise ValueError(f"d={d}, f={f} need q = {q} >= 2^62; choose smaller d + f")
    return q
