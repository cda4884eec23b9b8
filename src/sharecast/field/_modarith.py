"""Arithmetic in GF(q) on int64 values, for any prime q < 2^62, without silent overflow.

Every function here is a numba ``njit`` function (usable from other numba kernels, e.g. the
renderer) or a thin numpy wrapper around a numba ufunc.  Elements of GF(q) are int64 in
[0, q); pass int64 (not uint64) from other kernels: numba turns mixed int64/uint64
arithmetic into float64.

Overflow rules (the galois approach: a machine type is used only where it provably holds the
intermediate values):

* ``addmod``/``submod``: a + b < 2q < 2^63 for q < 2^62, so int64 holds every sum.
* ``mulmod`` fast path: the product a·b is formed in int64 only after checking
  a <= (2^63 - 1) // b, i.e. a·b < 2^63.
* ``mulmod`` wide path (a·b >= 2^63): Horner over base-2^s digits of b in uint64,
  r <- (r·2^s + a·digit) mod q with s = 63 - L and L >= bit length of q.  Then
  r·2^s < 2^(L+s) = 2^63 and a·digit < 2^(L+s) = 2^63, so the sum is < 2^64: no wrap.
  Cost: ceil(bitlen(min(a, b)) / s) reductions (at most 2 for the default q ~ 2^41.2, up to
  62 for q ~ 2^62 and two full-size operands, about 0.5 us).
* ``mulmod_shoup`` (one operand fixed, e.g. a Lagrange coefficient or a share number): Shoup's
  precomputed-quotient multiplication.  With c' = floor(c·2^64 / q) and h = floor(a·c' / 2^64)
  (the high word of a 128-bit product, formed exactly from 32-bit limbs), a·c/q - 2 < h <= a·c/q,
  hence the exact value a·c - h·q lies in [0, 2q) and 2q < 2^63.  It is computed modulo 2^64
  (uint64 arithmetic wraps by definition); because the exact value is known to lie in [0, 2^64)
  the wrapped result *is* the exact value.  One conditional subtraction gives [0, q).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

__all__ = [
    "MAX_MODULUS",
    "addmod",
    "submod",
    "negmod",
    "mulmod",
    "powmod",
    "invmod",
    "mulhi64",
    "mulmod_shoup",
    "shoup_precompute",
    "check_modulus",
    "addmod_array",
    "submod_array",
    "mulmod_array",
    "powmod_array",
    "invmod_array",
    "mulmod_const_array",
]

#: Every modulus must be below this (exclusive): q < 2^62 keeps 2q < 2^63 and the wide path valid.
MAX_MODULUS = 1 << 62

_INT64_MAX = np.int64(2**63 - 1)
_M32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_U1 = np.uint64(1)
_U0 = np.uint64(0)


def check_modulus(q: int) -> int:
    """Return ``int(q)`` if 2 <= q < 2^62, else raise ValueError (primality is not checked here)."""
    qi = int(q)
    if qi != q or not 2 <= qi < MAX_MODULUS:
        raise ValueError(f"modulus q must be an integer with 2 <= q < 2^62, got {q!r}")
    return qi


@numba.njit(cache=True)
def addmod(a: int, b: int, q: int) -> int:
    """(a + b) mod q for a, b in [0, q), q < 2^62 (a + b < 2^63 always fits int64)."""
    s = a + b
    if s >= q:
        s -= q
    return s


@numba.njit(cache=True)
def submod(a: int, b: int, q: int) -> int:
    """(a - b) mod q for a, b in [0, q)."""
    d = a - b
    if d < 0:
        d += q
    return d


@numba.njit(cache=True)
def negmod(a: int, q: int) -> int:
    """(-a) mod q for a in [0, q)."""
    if a == 0:
        return a
    return q - a


@numba.njit(cache=True)
def _mulmod_wide(a: int, b: int, q: int) -> int:
    """a·b mod q for a, b in [0, q), q < 2^62, via base-2^s Horner in uint64 (see module doc)."""
    # L_bound >= bit length of q: frexp of float(q) can only round q up, never below 2^(L-1).
    e = math.frexp(float(q))[1]
    if e > 62:
        e = 62  # q < 2^62 means the bit length is at most 62
    s = np.uint64(63 - e)
    mask = (_U1 << s) - _U1
    # digits are taken from the smaller operand: fewer steps when one factor is small
    # (the renderer's D^(d) <= 10^d and O^(f) <= 10^f)
    ua = np.uint64(max(a, b))
    ub = np.uint64(min(a, b))
    uq = np.uint64(q)
    ndig = 0
    t = ub
    while t > _U0:
        t = t >> s
        ndig += 1
    r = _U0
    for i in range(ndig - 1, -1, -1):
        digit = (ub >> (np.uint64(i) * s)) & mask
        r = ((r << s) + ua * digit) % uq
    return int(np.int64(r))


@numba.njit(cache=True)
def mulmod(a: int, b: int, q: int) -> int:
    """a·b mod q for any int64 a, b and 2 <= q < 2^62; never overflows.

    Operands outside [0, q) are first reduced (Python semantics, result in [0, q)).  The
    int64 product is used only when a <= (2^63-1) // b; otherwise the checked wide path.
    """
    if a < 0 or a >= q:
        a = a % q
    if b < 0 or b >= q:
        b = b % q
    if a == 0 or b == 0:
        return 0
    if a <= _INT64_MAX // b:
        return (a * b) % q
    return _mulmod_wide(a, b, q)


@numba.njit(cache=True)
def powmod(a: int, e: int, q: int) -> int:
    """a^e mod q for e >= 0 by square-and-multiply (``mulmod`` at every step).  0^0 = 1."""
    if e < 0:
        raise ValueError("powmod: negative exponent (use invmod first)")
    result = 1 % q
    base = a % q
    while e > 0:
        if e & 1:
            result = mulmod(result, base, q)
        base = mulmod(base, base, q)
        e >>= 1
    return result


@numba.njit(cache=True)
def invmod(a: int, q: int) -> int:
    """a^(-1) mod q by the extended Euclidean algorithm; ZeroDivisionError if gcd(a, q) != 1.

    All intermediates are bounded by q in absolute value, so int64 suffices.
    """
    r0 = q
    r1 = a % q
    t0 = 0
    t1 = 1
    while r1 != 0:
        quo = r0 // r1
        r0, r1 = r1, r0 - quo * r1
        t0, t1 = t1, t0 - quo * t1
    if r0 != 1:
        raise ZeroDivisionError("invmod: value has no inverse modulo q")
    if t0 < 0:
        t0 += q
    return t0


@numba.njit(cache=True)
def mulhi64(a: np.uint64, b: np.uint64) -> np.uint64:
    """High 64 bits of the exact 128-bit product of two uint64 (schoolbook on 32-bit limbs).

    Each limb product is < 2^64; ``mid`` < 3·2^32; nothing wraps.
    """
    a_lo = a & _M32
    a_hi = a >> _S32
    b_lo = b & _M32
    b_hi = b >> _S32
    ll = a_lo * b_lo
    lh = a_lo * b_hi
    hl = a_hi * b_lo
    hh = a_hi * b_hi
    mid = (ll >> _S32) + (lh & _M32) + (hl & _M32)
    return hh + (lh >> _S32) + (hl >> _S32) + (mid >> _S32)


def shoup_precompute(c: int, q: int) -> int:
    """Shoup's constant c' = floor(c·2^64 / q) for c in [0, q) (exact, Python ints), < 2^64."""
    q = check_modulus(q)
    c = int(c) % q
    return (c << 64) // q


@numba.njit(cache=True)
def mulmod_shoup(a: int, c: int, c_pre: np.uint64, q: int) -> int:
    """a·c mod q for a, c in [0, q), q < 2^62, given c_pre = ``shoup_precompute(c, q)``.

    Exact by the bound a·c - h·q in [0, 2q) (module docstring); about 6 multiplications and
    no division, which makes it the fast kernel for multiplications by a fixed constant.
    """
    ua = np.uint64(a)
    uq = np.uint64(q)
    h = mulhi64(ua, np.uint64(c_pre))
    r = ua * np.uint64(c) - h * uq
    if r >= uq:
        r -= uq
    return int(np.int64(r))


# ---------------------------------------------------------------------------- array versions


_UfuncDecorator = Callable[[Callable[..., int]], Callable[..., np.ndarray]]


def _ufunc(sig: str) -> _UfuncDecorator:
    """``numba.vectorize`` with one signature, cached (typed for the callers)."""
    deco: _UfuncDecorator = numba.vectorize([sig], cache=True)  # type: ignore[no-untyped-call]
    return deco


@_ufunc("int64(int64, int64, int64)")
def _addmod_u(a: int, b: int, q: int) -> int:
    return addmod(a % q, b % q, q)


@_ufunc("int64(int64, int64, int64)")
def _submod_u(a: int, b: int, q: int) -> int:
    return submod(a % q, b % q, q)


@_ufunc("int64(int64, int64, int64)")
def _mulmod_u(a: int, b: int, q: int) -> int:
    return mulmod(a, b, q)


@_ufunc("int64(int64, int64, int64)")
def _powmod_u(a: int, e: int, q: int) -> int:
    return powmod(a, e, q)


@_ufunc("int64(int64, int64)")
def _invmod_u(a: int, q: int) -> int:
    return invmod(a, q)


def _i64(x: object) -> np.ndarray:
    arr = np.asarray(x)
    if arr.dtype.kind not in "iub":
        raise TypeError(f"field elements must be integers, got dtype {arr.dtype}")
    if arr.dtype == np.uint64 and arr.size and int(arr.max()) > 2**63 - 1:
        raise ValueError("uint64 values >= 2^63 do not fit the int64 field representation")
    return arr.astype(np.int64, copy=False)


def addmod_array(a: object, b: object, q: int) -> np.ndarray:
    """Elementwise (a + b) mod q with broadcasting; any int64 inputs (reduced first)."""
    return _addmod_u(_i64(a), _i64(b), np.int64(check_modulus(q)))


def submod_array(a: object, b: object, q: int) -> np.ndarray:
    """Elementwise (a - b) mod q with broadcasting; any int64 inputs (reduced first)."""
    return _submod_u(_i64(a), _i64(b), np.int64(check_modulus(q)))


def mulmod_array(a: object, b: object, q: int) -> np.ndarray:
    """Elementwise a·b mod q with broadcasting (``mulmod``: fast path only where it fits)."""
    return _mulmod_u(_i64(a), _i64(b), np.int64(check_modulus(q)))


def powmod_array(a: object, e: object, q: int) -> np.ndarray:
    """Elementwise a^e mod q (e >= 0) with broadcasting."""
    return _powmod_u(_i64(a), _i64(e), np.int64(check_modulus(q)))


def invmod_array(a: object, q: int) -> np.ndarray:
    """Elementwise a^(-1) mod q; ZeroDivisionError if any element is 0 mod q."""
    return _invmod_u(_i64(a), np.int64(check_modulus(q)))


@numba.njit(cache=True)
def _mulmod_const_kernel(a: np.ndarray, c: int, c_pre: np.uint64, q: int, out: np.ndarray) -> int:
    bad = 0
    for i in range(a.size):
        v = a[i]
        if v < 0 or v >= q:
            bad += 1
            v = v % q
        out[i] = mulmod_shoup(v, c, c_pre, q)
    return bad


def mulmod_const_array(a: object, c: int, q: int) -> np.ndarray:
    """a·c mod q for an array a with elements in [0, q) and one constant c (Shoup kernel).

    Elements outside [0, q) raise ValueError (they cannot be field elements of a share).
    """
    q = check_modulus(q)
    arr = np.ascontiguousarray(_i64(a))
    cc = int(c) % q
    out = np.empty(arr.shape, dtype=np.int64)
    bad = _mulmod_const_kernel(
        arr.reshape(-1), cc, np.uint64(shoup_precompute(cc, q)), q, out.reshape(-1)
    )
    if bad:
        raise ValueError(f"{bad} element(s) outside [0, q) passed to mulmod_const_array")
    return out
