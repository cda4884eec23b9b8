"""Shamir (k, n) secret sharing over GF(q), vectorised over arrays of secrets (SR-MPVR).

Split (paper eq. 6, 16, section 6.2.1): one polynomial per secret value,
    F(x) = (S + a_1 x + ... + a_{k-1} x^(k-1)) mod q,  a_i uniform on [0, q) from os.urandom,
share p is F(p) for p = 1..n.  Evaluated by Horner, F(p) = ((a_{k-1}·p + a_{k-2})·p + ...)·p
+ S, one degree at a time: coefficient a_i is drawn for a block of secrets, folded into all n
accumulators (the output rows) and discarded, so the extra memory is one block of int64
coefficients (the output itself is n·size int64).  p·acc uses Shoup multiplication.  The
loops are compiled (``sharecast.engine._numeric``, ``csrc/numeric/shamir.cpp``).

Reconstruct (section 4.2.2): S = Σ_i λ_i·y_i mod q with λ_i the Lagrange coefficients at 0
of the given share numbers (cached per x-set), Shoup multiplication by each fixed λ_i.
"""

from __future__ import annotations

import operator
from typing import Any

import numpy as np

from ..engine.numeric import _numeric, need
from ..field import shoup_precompute, uniform_mod_q
from ._lagrange import _check_prime, as_xs, lagrange_coefficients_at_zero

__all__ = ["shamir_split", "shamir_split_with", "shamir_reconstruct", "shamir_evaluate"]

_BLOCK = 1 << 21  # secrets per block in shamir_split


def _horner_fold(
    acc: np.ndarray, xs: np.ndarray, xs_pre: np.ndarray, add: np.ndarray, q: Any
) -> None:
    """acc[p, j] <- (acc[p, j]·xs[p] + add[j]) mod q for all p, j (acc, add in [0, q)).

    ``acc`` (n, m) int64 may be a column slice of a larger array (contiguous rows, any row
    stride); ``xs`` int64 and ``xs_pre`` uint64 (Shoup constants) (n,), ``add`` int64 (m,)."""
    if not (
        isinstance(acc, np.ndarray)
        and acc.dtype == np.int64
        and acc.ndim == 2
        and acc.flags.writeable
        and (acc.shape[1] <= 1 or acc.strides[1] == 8)
        and (acc.shape[0] <= 1 or acc.shape[1] == 0 or acc.strides[0] >= 8 * acc.shape[1])
    ):
        raise ValueError("acc must be a writeable 2-D int64 array with contiguous rows")
    n, m = acc.shape
    if xs.shape != (n,) or xs_pre.shape != (n,) or add.shape != (m,):
        raise ValueError("xs, xs_pre must have acc's rows and add its columns")
    _numeric.horner_fold(
        acc,
        need(xs, np.int64, 1, "xs"),
        need(xs_pre, np.uint64, 1, "xs_pre"),
        need(add, np.int64, 1, "add"),
        int(q),
    )


def lincomb_kernel(
    ys: np.ndarray, coeffs: np.ndarray, pre: np.ndarray, q: Any, out: np.ndarray
) -> int:
    """out[j] = Σ_i coeffs[i]·ys[i, j] mod q.  Returns the number of ys outside [0, q)
    (those are reduced first, but the caller should refuse them: they are not shares).
    Row-major loop order (one pass per share row) so the inner loop streams memory.
    ``ys`` (m, n) and ``out`` (n,) int64, ``coeffs`` int64 and ``pre`` uint64 (m,)."""
    need(ys, np.int64, 2, "ys")
    need(out, np.int64, 1, "out", writeable=True)
    m, n = ys.shape
    if coeffs.shape != (m,) or pre.shape != (m,) or out.shape != (n,):
        raise ValueError("coeffs, pre must have ys's rows and out its columns")
    return _numeric.lincomb(
        ys, need(coeffs, np.int64, 1, "coeffs"), need(pre, np.uint64, 1, "pre"), int(q), out
    )


def _as_int_array(a: object, name: str) -> np.ndarray:
    arr = np.asarray(a)
    if arr.dtype.kind not in "iu":
        raise TypeError(f"{name} must be an integer array, got dtype {arr.dtype}")
    if arr.dtype == np.uint64 and arr.size and int(arr.max()) > 2**63 - 1:
        raise ValueError(f"{name} has values >= 2^63")
    return np.ascontiguousarray(arr, dtype=np.int64)


def _check_kn(k: int, n: int) -> tuple[int, int]:
    k = operator.index(k)
    n = operator.index(n)
    if not 1 <= k <= n:
        raise ValueError(f"need 1 <= k <= n, got k={k}, n={n}")
    return k, n


def shamir_split(secret: object, k: int, n: int, q: int) -> np.ndarray:
    """Shares (n, *secret.shape) int64 of every secret in [0, q); row p-1 is F(p), p = 1..n.

    Any k rows reconstruct; any k-1 rows are jointly uniform and independent of the secret
    (perfect secrecy, section 7.1.1).  q must be a prime < 2^62 with n < q.
    """
    k, n = _check_kn(k, n)
    q = _check_prime(int(q))
    if n >= q:
        raise ValueError(f"n = {n} shares need q > n (distinct non-zero x), got q = {q}")
    s = _as_int_array(secret, "secret")
    if s.size and (int(s.min()) < 0 or int(s.max()) >= q):
        raise ValueError(f"secrets must lie in [0, q) = [0, {q})")
    flat = s.reshape(-1)
    out = np.empty((n, flat.size), dtype=np.int64)
    xs = np.arange(1, n + 1, dtype=np.int64)
    xs_pre = np.array([shoup_precompute(x, q) for x in range(1, n + 1)], dtype=np.uint64)
    q64 = np.int64(q)
    for lo in range(0, flat.size, _BLOCK):
        hi = min(lo + _BLOCK, flat.size)
        acc = out[:, lo:hi]
        if k == 1:
            acc[:] = flat[lo:hi]
            continue
        acc[:] = uniform_mod_q(hi - lo, q)  # a_{k-1}
        for _ in range(k - 2):  # a_{k-2} .. a_1
            _horner_fold(acc, xs, xs_pre, uniform_mod_q(hi - lo, q), q64)
        _horner_fold(acc, xs, xs_pre, flat[lo:hi], q64)  # ·p + S
    return out.reshape((n,) + s.shape)


def _shamir_eval_kernel(
    secret: np.ndarray,
    coeffs: np.ndarray,
    xs: np.ndarray,
    xs_pre: np.ndarray,
    q: Any,
    out: np.ndarray,
) -> None:
    """out[p, j] = (S_j + Σ_i coeffs[i-1, j]·x_p^i) mod q by Horner (all in [0, q)); one
    pass per secret, GIL released. ``secret`` (m,), ``coeffs`` (k-1, m), ``xs`` (n,) int64,
    ``xs_pre`` (n,) uint64, ``out`` (n, m) int64."""
    need(secret, np.int64, 1, "secret")
    need(coeffs, np.int64, 2, "coeffs")
    need(out, np.int64, 2, "out", writeable=True)
    n, m = out.shape
    if coeffs.shape[1] != m or secret.shape != (m,) or xs.shape != (n,) or xs_pre.shape != (n,):
        raise ValueError("secret, coeffs, xs and xs_pre do not fit out")
    _numeric.shamir_eval(
        secret,
        coeffs,
        need(xs, np.int64, 1, "xs"),
        need(xs_pre, np.uint64, 1, "xs_pre"),
        int(q),
        out,
    )


def shamir_split_with(secret: object, coeffs: np.ndarray, n: int, q: int) -> np.ndarray:
    """Shares (n, *secret.shape) of ``secret`` for given coefficients: row p−1 is
    F(p) = (S + Σ_{i=1}^{k−1} a_i p^i) mod q with ``coeffs[i − 1] = a_i`` (shape
    ``(k − 1, *secret.shape)``, uniform on [0, q) from a CSPRNG for secrecy; the caller
    draws them, e.g. ``sharecast.field.Randomness``).  Equals :func:`shamir_split` given
    the same coefficients; one pass per secret (compiled, GIL released)."""
    k, n = _check_kn(coeffs.shape[0] + 1, n)
    q = _check_prime(int(q))
    if n >= q:
        raise ValueError(f"n = {n} shares need q > n (distinct non-zero x), got q = {q}")
    s = _as_int_array(secret, "secret")
    c = np.ascontiguousarray(coeffs, dtype=np.int64).reshape(k - 1, s.size)
    if s.size and (int(s.min()) < 0 or int(s.max()) >= q):
        raise ValueError(f"secrets must lie in [0, q) = [0, {q})")
    if c.size and (int(c.min()) < 0 or int(c.max()) >= q):
        raise ValueError(f"coefficients must lie in [0, q) = [0, {q})")
    out = np.empty((n, s.size), dtype=np.int64)
    xs = np.arange(1, n + 1, dtype=np.int64)
    xs_pre = np.array([shoup_precompute(x, q) for x in range(1, n + 1)], dtype=np.uint64)
    _shamir_eval_kernel(np.ascontiguousarray(s.reshape(-1)), c, xs, xs_pre, np.int64(q), out)
    return out.reshape((n,) + s.shape)


def shamir_evaluate(coeffs: object, xs: object, q: int) -> np.ndarray:
    """F(x) mod q for explicit coefficients (k, ...) (a_0 = secret first) at each x in xs.

    A deterministic twin of ``shamir_split`` for known-answer tests (paper Appendix A:
    F(x) = C + 100x) and for callers that bring their own coefficients.
    """
    q = _check_prime(int(q))
    c = _as_int_array(coeffs, "coeffs")
    if c.ndim == 0 or c.shape[0] < 1:
        raise ValueError("coeffs must have shape (k, ...)")
    if c.size and (int(c.min()) < 0 or int(c.max()) >= q):
        raise ValueError("coefficients must lie in [0, q)")
    x = as_xs(xs)
    k = c.shape[0]
    flat = c.reshape(k, -1)
    out = np.empty((len(x), flat.shape[1]), dtype=np.int64)
    xv = np.array([xi % q for xi in x], dtype=np.int64)
    xp = np.array([shoup_precompute(xi, q) for xi in xv], dtype=np.uint64)
    out[:] = flat[k - 1]
    for i in range(k - 2, -1, -1):
        _horner_fold(out, xv, xp, np.ascontiguousarray(flat[i]), np.int64(q))
    return out.reshape((len(x),) + c.shape[1:])


def shamir_reconstruct(shares: object, xs: object, q: int) -> np.ndarray:
    """S = Σ_i λ_i(0)·shares[i] mod q for shares (m, ...) at share numbers xs (len m).

    With m = k shares this is the secret.  With m > k it is the degree-(m-1) interpolation,
    equal to the secret only if all m shares are consistent: use ``shamir_robust_decode`` to
    check.  Share values outside [0, q) raise ValueError.
    """
    q = _check_prime(int(q))
    x = as_xs(xs)
    y = _as_int_array(shares, "shares")
    if y.ndim < 1 or y.shape[0] != len(x):
        raise ValueError(f"shares must have shape ({len(x)}, ...) for xs = {x}, got {y.shape}")
    lam = lagrange_coefficients_at_zero(x, q)
    coeffs = np.array(lam, dtype=np.int64)
    pre = np.array([shoup_precompute(c, q) for c in lam], dtype=np.uint64)
    out = np.empty(y.shape[1:], dtype=np.int64)
    bad = lincomb_kernel(y.reshape(len(x), -1), coeffs, pre, np.int64(q), out.reshape(-1))
    if bad:
        raise ValueError(f"{bad} share value(s) outside [0, q): not shares of GF({q})")
    return out
