"""Division-free reductions mod q from a float64 quotient (for the hot loops of other kernels).

An int64 division costs 20–40 cycles; a float64 multiplication by a precomputed 1/q (or c/q)
gives the quotient to within ±1, and the exact remainder then needs at most two integer
corrections. The compiled kernels inline the same steps (the render engine's
``csrc/field.hpp``, the client's SR-MPVR recovery in ``csrc/numeric/common.hpp``); the
functions here are their exact Python statement, scalar, with the machine's int64
semantics: int(x) of a float64 truncates (NaN or out of int64's range: −2^63, as x86's
``cvttsd2si``) and integer results wrap modulo 2^64 like the kernels' arithmetic.

* :func:`reduce_float` — x mod q for 0 <= x < 2^63 and 2^11 < q < 2^52
  (:data:`FLOAT_REDUCE_LIMIT`), given qinv = 1/q.
* :func:`mulmod_float` — a·c mod q for a, c in [0, q) and q < 2^50
  (:data:`FLOAT_MULMOD_LIMIT`), given c/q.
* :func:`mulred_float` — x·c mod q for an *unreduced* 0 ≤ x < 2^63, 0 ≤ c < 2^53 and
  q < 2^62 whenever x·c/q < 2^50 (:data:`FLOAT_QUOTIENT_LIMIT`), given c/q: one
  reduction instead of ``reduce_float`` followed by a product and a second reduction.
"""

from __future__ import annotations

__all__ = [
    "FLOAT_MULMOD_LIMIT",
    "FLOAT_QUOTIENT_LIMIT",
    "FLOAT_REDUCE_LIMIT",
    "mulmod_float",
    "mulred_float",
    "reduce_float",
]

#: :func:`reduce_float` is exact for moduli below this (exclusive): x/q < 2^52 for x < 2^63
#: needs q > 2^11, and 1/q as a float64 is within 2^−53 relative error.
FLOAT_REDUCE_LIMIT = 2**52
#: :func:`mulmod_float` is exact for moduli below this (exclusive): quotients < 2^50.
FLOAT_MULMOD_LIMIT = 2**50
#: :func:`mulred_float` is exact while the true quotient x·c/q is below this (exclusive).
FLOAT_QUOTIENT_LIMIT = 2**50

_M64 = (1 << 64) - 1
_I64_MIN = -(1 << 63)


def _f2i(v: float) -> int:
    """int64(v) as the kernels compute it: truncation; NaN or out of range gives −2^63."""
    if not -9.223372036854775808e18 <= v < 9.223372036854775808e18:
        return _I64_MIN
    return int(v)


def _wrap(v: int) -> int:
    """v reduced modulo 2^64 into int64's range (two's-complement wrapping)."""
    return ((v - _I64_MIN) & _M64) + _I64_MIN


def reduce_float(x: int, q: int, qinv: float) -> int:
    """x mod q for 0 ≤ x < 2^63 and 2^11 < q < 2^52, given qinv = 1/q, without a division.

    The float quotient x·(1/q) is within ±1 of x/q (x/q < 2^52 and float64's relative
    error ≤ 3·2^−53), so ``h = ⌊x·(1/q)⌋ − 1`` (at least 0) never exceeds ⌊x/q⌋: the
    product h·q ≤ x cannot overflow, and r = x − h·q < 3q needs at most two
    subtractions.
    """
    x, q = int(x), int(q)
    h = _wrap(_f2i(float(x) * qinv) - 1)
    if h < 0:
        h = 0
    r = _wrap(x - h * q)
    while r >= q:
        r -= q
    return r


def mulmod_float(a: int, c: int, c_over_q: float, q: int) -> int:
    """a·c mod q for a, c in [0, q), q < 2^50, given c_over_q = c/q (float64).

    h = ⌊a·(c/q)⌋ is within ±1 of ⌊a·c/q⌋ (a·c/q < 2^50, float64 relative error below
    2^−51), so a·c − h·q lies in [−q, 2q): computed in wrapping 64-bit arithmetic it is
    exact, and one correction brings it into [0, q).
    """
    a, c, q = int(a), int(c), int(q)
    h = _f2i(float(a) * c_over_q)
    r = _wrap(a * c - h * q)
    if r < 0:
        r += q
    elif r >= q:
        r -= q
    return r


def mulred_float(x: int, c: int, c_over_q: float, q: int) -> int:
    """x·c mod q for 0 ≤ x < 2^63, 0 ≤ c < 2^53 and 2 ≤ q < 2^62 with x·c/q < 2^50
    (:data:`FLOAT_QUOTIENT_LIMIT`, the caller's proof), given c_over_q = fl(c·fl(1/q))
    or fl(c/q); x need not be reduced.

    Let Q = x·c/q. float(x), fl(1/q), the product c·(1/q) and the final product each
    add a relative error of at most u = 2^−53 (c < 2^53 converts exactly), so
    t = fl(float(x)·c_over_q) = Q(1 + δ) with |δ| ≤ (1 + u)^4 − 1 < 4.0001·u, and
    |t − Q| < 2^50·4.0001·2^−53 < 0.51: h = ⌊t⌋ (t ≥ 0, so truncation) is ⌊Q⌋ − 1, ⌊Q⌋
    or ⌊Q⌋ + 1, and x·c − h·q lies in [−q, 2q) ⊂ (−2^63, 2^63). Computed in wrapping
    64-bit arithmetic it is therefore exact, and one correction brings it into [0, q).
    """
    x, c, q = int(x), int(c), int(q)
    h = _f2i(float(x) * c_over_q)
    r = _wrap(x * c - h * q)
    if r < 0:
        r += q
    elif r >= q:
        r -= q
    return r
