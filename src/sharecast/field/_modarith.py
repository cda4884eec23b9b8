"""Arithmetic in GF(q) on int64 values, for any prime q < 2^62, without silent overflow.

Scalars are plain Python functions on Python ints (exact, so a product never overflows);
the array versions run in the compiled engine (``sharecast.engine._numeric``,
``csrc/numeric/field.cpp``; numpy's own int64 operations measured 3–8× slower for
``addmod_array``/``submod_array``, whose two reductions they cannot fuse). Elements of
GF(q) are int64 in [0, q).

Overflow rules (a machine type is used only where it provably holds the intermediate
values):

* ``addmod``/``submod``: a + b < 2q < 2^63 for q < 2^62, so int64 holds every sum.
* ``mulmod``: a·b < q^2 < 2^124 is formed exactly (Python ints; in the engine an unsigned
  128-bit product) and reduced once: a·b mod q exactly, whatever the size of q < 2^62.
* ``mulmod_shoup`` (one operand fixed, e.g. a Lagrange coefficient or a share number): Shoup's
  precomputed-quotient multiplication.  With c' = floor(c·2^64 / q) and h = floor(a·c' / 2^64)
  (the high word of the 128-bit product), a·c/q - 2 < h <= a·c/q, hence the exact value
  a·c - h·q lies in [0, 2q) and 2q < 2^63.  It is computed modulo 2^64 (uint64 arithmetic
  wraps by definition); because the exact value is known to lie in [0, 2^64) the wrapped
  result *is* the exact value.  One conditional subtraction gives [0, q).  The sharing
  kernels (``csrc/numeric/common.hpp``) use exactly this, word for word.
"""

from __future__ import annotations

import numpy as np

from ..engine.numeric import _numeric, need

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

#: Every modulus must be below this (exclusive): q < 2^62 keeps 2q < 2^63.
MAX_MODULUS = 1 << 62

_M64 = (1 << 64) - 1


def _i64(v: int) -> int:
    """v as int64 arithmetic leaves it: reduced modulo 2^64 into [−2^63, 2^63)."""
    return ((int(v) + (1 << 63)) & _M64) - (1 << 63)


def check_modulus(q: int) -> int:
    """Return ``int(q)`` if 2 <= q < 2^62, else raise ValueError (primality is not checked here)."""
    qi = int(q)
    if qi != q or not 2 <= qi < MAX_MODULUS:
        raise ValueError(f"modulus q must be an integer with 2 <= q < 2^62, got {q!r}")
    return qi


def addmod(a: int, b: int, q: int) -> int:
    """(a + b) mod q for a, b in [0, q), q < 2^62 (a + b < 2^63 always fits int64)."""
    s = int(a) + int(b)
    if s >= q:
        s -= int(q)
    return s


def submod(a: int, b: int, q: int) -> int:
    """(a - b) mod q for a, b in [0, q)."""
    d = int(a) - int(b)
    if d < 0:
        d += int(q)
    return d


def negmod(a: int, q: int) -> int:
    """(-a) mod q for a in [0, q)."""
    a = int(a)
    if a == 0:
        return a
    return int(q) - a


def mulmod(a: int, b: int, q: int) -> int:
    """a·b mod q for any int64 a, b and 2 <= q < 2^62; never overflows.

    Operands outside [0, q) are first reduced (Python semantics, result in [0, q)); the
    product is then exact (a Python int) and reduced once.
    """
    q = int(q)
    return (int(a) % q) * (int(b) % q) % q


def powmod(a: int, e: int, q: int) -> int:
    """a^e mod q for e >= 0 by square-and-multiply (Python's ``pow``).  0^0 = 1."""
    e = int(e)
    if e < 0:
        raise ValueError("powmod: negative exponent (use invmod first)")
    q = int(q)
    return pow(int(a) % q, e, q)


def invmod(a: int, q: int) -> int:
    """a^(-1) mod q by the extended Euclidean algorithm; ZeroDivisionError if gcd(a, q) != 1.

    All intermediates are bounded by q in absolute value (int64 suffices in the engine).
    """
    q = int(q)
    r0, r1 = q, int(a) % q
    t0, t1 = 0, 1
    while r1 != 0:
        quo = r0 // r1
        r0, r1 = r1, r0 - quo * r1
        t0, t1 = t1, t0 - quo * t1
    if r0 != 1:
        raise ZeroDivisionError("invmod: value has no inverse modulo q")
    if t0 < 0:
        t0 += q
    return t0


def mulhi64(a: int | np.uint64, b: int | np.uint64) -> np.uint64:
    """High 64 bits of the exact 128-bit product of two uint64: ⌊a·b / 2^64⌋."""
    return np.uint64(((int(a) & _M64) * (int(b) & _M64)) >> 64)


def shoup_precompute(c: int, q: int) -> int:
    """Shoup's constant c' = floor(c·2^64 / q) for c in [0, q) (exact, Python ints), < 2^64."""
    q = check_modulus(q)
    c = int(c) % q
    return (c << 64) // q


def mulmod_shoup(a: int, c: int, c_pre: int | np.uint64, q: int) -> int:
    """a·c mod q for a, c in [0, q), q < 2^62, given c_pre = ``shoup_precompute(c, q)``.

    h = ⌊a·c_pre / 2^64⌋ and r = (a·c − h·q) mod 2^64, less q once if r ≥ q: exact by the
    bound a·c − h·q in [0, 2q) (module docstring); about 6 multiplications and no division
    in the engine's kernels, which makes it the fast kernel for multiplications by a fixed
    constant. Here in Python ints, with the same uint64 wrapping, for any int64 inputs.
    """
    ua = int(a) & _M64
    uq = int(q) & _M64
    h = (ua * (int(c_pre) & _M64)) >> 64
    r = (ua * (int(c) & _M64) - h * uq) & _M64
    if r >= uq:
        r -= uq
    return _i64(r)


# ---------------------------------------------------------------------------- array versions


def _as_i64(x: object) -> np.ndarray:
    arr = np.asarray(x)
    if arr.dtype.kind not in "iub":
        raise TypeError(f"field elements must be integers, got dtype {arr.dtype}")
    if arr.dtype == np.uint64 and arr.size and int(arr.max()) > 2**63 - 1:
        raise ValueError("uint64 values >= 2^63 do not fit the int64 field representation")
    return arr.astype(np.int64, copy=False)


def _flat_pair(a: object, b: object) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
    """The broadcast shape and both operands as flat C-contiguous int64 arrays of it."""
    x, y = np.broadcast_arrays(_as_i64(a), _as_i64(b))
    return x.shape, np.ascontiguousarray(x).reshape(-1), np.ascontiguousarray(y).reshape(-1)


def _result(out: np.ndarray) -> np.ndarray:
    """``out``, or its scalar for 0-d operands (what a ufunc returns)."""
    res: np.ndarray = out[()] if out.ndim == 0 else out
    return res


def _addsub(a: object, b: object, q: int, sub: bool) -> np.ndarray:
    q = check_modulus(q)
    shape, x, y = _flat_pair(a, b)
    out = np.empty(x.size, dtype=np.int64)
    _numeric.addmod_flat(x, y, q, out, sub)
    return _result(out.reshape(shape))


def addmod_array(a: object, b: object, q: int) -> np.ndarray:
    """Elementwise (a + b) mod q with broadcasting; any int64 inputs (reduced first, so the
    sum lies in [0, 2q) ⊂ int64)."""
    return _addsub(a, b, q, False)


def submod_array(a: object, b: object, q: int) -> np.ndarray:
    """Elementwise (a - b) mod q with broadcasting; any int64 inputs (reduced first)."""
    return _addsub(a, b, q, True)


def mulmod_array(a: object, b: object, q: int) -> np.ndarray:
    """Elementwise a·b mod q with broadcasting (the exact 128-bit product, reduced once)."""
    q = check_modulus(q)
    shape, x, y = _flat_pair(a, b)
    out = np.empty(x.size, dtype=np.int64)
    _numeric.mulmod_flat(x, y, q, out)
    return _result(out.reshape(shape))


def powmod_array(a: object, e: object, q: int) -> np.ndarray:
    """Elementwise a^e mod q (e >= 0) with broadcasting."""
    q = check_modulus(q)
    shape, x, y = _flat_pair(a, e)
    out = np.empty(x.size, dtype=np.int64)
    if _numeric.powmod_flat(x, y, q, out) >= 0:
        raise ValueError("powmod: negative exponent (use invmod first)")
    return _result(out.reshape(shape))


def invmod_array(a: object, q: int) -> np.ndarray:
    """Elementwise a^(-1) mod q; ZeroDivisionError if any element is 0 mod q."""
    q = check_modulus(q)
    arr = _as_i64(a)
    flat = np.ascontiguousarray(arr).reshape(-1)
    out = np.empty(flat.size, dtype=np.int64)
    if _numeric.invmod_flat(flat, q, out) >= 0:
        raise ZeroDivisionError("invmod: value has no inverse modulo q")
    return _result(out.reshape(arr.shape))


def mulmod_const_array(a: object, c: int, q: int) -> np.ndarray:
    """a·c mod q for an array a with elements in [0, q) and one constant c (Shoup kernel).

    Elements outside [0, q) raise ValueError (they cannot be field elements of a share).
    """
    q = check_modulus(q)
    arr = np.ascontiguousarray(_as_i64(a))
    cc = int(c) % q
    out = np.empty(arr.shape, dtype=np.int64)
    flat = need(arr.reshape(-1), np.int64, 1, "a")
    bad = _numeric.mulmod_const(flat, cc, shoup_precompute(cc, q), q, out.reshape(-1))
    if bad:
        raise ValueError(f"{bad} element(s) outside [0, q) passed to mulmod_const_array")
    return out
