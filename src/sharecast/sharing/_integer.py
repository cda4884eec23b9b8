"""Shamir sharing over the integers, without the modulus (SR-MSSS, paper section 6.3).

C_{v,p} = C_v + Σ_{i=1}^{k-1} a_{v,i}·p^i with integer a_{v,i} uniform on ``coeff_range``
(from os.urandom).  Shares are linear in the secret with no wrap-around, so datacenters may
render them with ordinary floating-point compositing; the client recovers
C = Σ_i λ_i(0)·C_p (real-valued Lagrange at 0).

Secrecy is weaker than GF(q) Shamir (section 7.1.1): a share constrains the secret, e.g. a
share below the smallest possible a-part pins it.  The paper asks for a_i > 256.  Default
``DEFAULT_COEFF_RANGE = (257, 1024)``: every a_i > 256, and for (3, 5) the largest share is
255 + 1024·(5 + 25) = 30975 < 2^15, the ~3·10^4 magnitude the DESIGN's float-precision
analysis assumes (a float32 share image then rounds by ≈ 0.001; larger a_max buys more
candidate secrets per share at the price of precision, since the rounding error of a rendered
share grows with its magnitude and is amplified by Σ|λ_i|, e.g. 31 for x = {3, 4, 5}).
"""

from __future__ import annotations

import operator

import numpy as np

from ..field import uniform_int_range
from ._lagrange import apply_rational_rows, as_xs, exact_lagrange_coefficients

__all__ = [
    "integer_split_with",
    "DEFAULT_COEFF_RANGE",
    "integer_share_bound",
    "integer_split",
    "integer_reconstruct",
]

DEFAULT_COEFF_RANGE: tuple[int, int] = (257, 1024)
_BLOCK = 1 << 21


def _check_range(coeff_range: tuple[int, int]) -> tuple[int, int]:
    lo, hi = (operator.index(v) for v in coeff_range)
    if not 0 <= lo <= hi:
        raise ValueError(f"coeff_range must satisfy 0 <= lo <= hi, got {coeff_range}")
    return lo, hi


def integer_share_bound(
    k: int, n: int, coeff_range: tuple[int, int] = DEFAULT_COEFF_RANGE, secret_max: int = 255
) -> int:
    """Largest possible share value: secret_max + hi·Σ_{i=1}^{k-1} n^i ((3, 5): 255 + 30·hi)."""
    _, hi = _check_range(coeff_range)
    return int(operator.index(secret_max) + hi * sum(n**i for i in range(1, k)))


def integer_split(
    secret: object, k: int, n: int, coeff_range: tuple[int, int] = DEFAULT_COEFF_RANGE
) -> np.ndarray:
    """Shares (n, *secret.shape) of non-negative integer secrets at x = 1..n, no modulus.

    dtype int32 if ``integer_share_bound`` fits int32, else int64 (ValueError beyond int64).
    """
    k = operator.index(k)
    n = operator.index(n)
    if not 1 <= k <= n:
        raise ValueError(f"need 1 <= k <= n, got k={k}, n={n}")
    lo, hi = _check_range(coeff_range)
    s = np.asarray(secret)
    if s.dtype.kind not in "iu":
        raise TypeError(f"secret must be an integer array, got dtype {s.dtype}")
    smax = int(s.max()) if s.size else 0
    if s.size and int(s.min()) < 0:
        raise ValueError("integer sharing needs non-negative secrets")
    bound = integer_share_bound(k, n, (lo, hi), smax)
    if bound > 2**63 - 1:
        raise ValueError(f"share values up to {bound} do not fit int64; lower coeff_range")
    dtype = np.int32 if bound <= 2**31 - 1 else np.int64
    flat = s.reshape(-1)
    out = np.empty((n, flat.size), dtype=dtype)
    xs = np.arange(1, n + 1, dtype=np.int64)[:, None]
    for b0 in range(0, flat.size, _BLOCK):
        b1 = min(b0 + _BLOCK, flat.size)
        acc = np.zeros((n, b1 - b0), dtype=np.int64)
        for _ in range(k - 1):  # Horner: a_{k-1}, ..., a_1
            acc += uniform_int_range(b1 - b0, lo, hi)
            acc *= xs
        acc += flat[b0:b1].astype(np.int64)
        out[:, b0:b1] = acc
    return out.reshape((n,) + s.shape)


def integer_reconstruct(shares: object, xs: object) -> np.ndarray:
    """C = Σ_i λ_i(0)·shares[i] in float64 for shares (m, ...) at share numbers xs.

    λ exact (Fractions), applied as (Σ n_i·y_i)/D, so integer shares reconstruct exactly.
    The caller floors rendered values (section 6.3).  With m > k shares this is the
    degree-(m-1) interpolation: use ``real_consistency_check`` to test the extra shares.
    """
    x = as_xs(xs)
    y = np.asarray(shares)
    if y.ndim < 1 or y.shape[0] != len(x):
        raise ValueError(f"shares must have shape ({len(x)}, ...) for xs = {x}, got {y.shape}")
    out: np.ndarray = apply_rational_rows((exact_lagrange_coefficients(x, 0),), y)[0]
    return out


def integer_split_with(secret: object, coeffs: np.ndarray, n: int) -> np.ndarray:
    """Shares (n, *secret.shape) int64, C + Σ_{i=1}^{k−1} a_i·p^i over the integers with
    given ``coeffs[i − 1] = a_i`` (shape ``(k − 1, *secret.shape)``); equals
    :func:`integer_split` given the same coefficients (same Horner order)."""
    n = operator.index(n)
    s = np.asarray(secret)
    if s.dtype.kind not in "iu":
        raise TypeError(f"secret must be an integer array, got dtype {s.dtype}")
    c = np.asarray(coeffs, dtype=np.int64).reshape(coeffs.shape[0], s.size)
    xs = np.arange(1, n + 1, dtype=np.int64)[:, None]
    acc = np.zeros((n, s.size), dtype=np.int64)
    for i in range(c.shape[0] - 1, -1, -1):  # Horner: a_{k-1}, ..., a_1
        acc += c[i]
        acc *= xs
    acc += s.reshape(-1).astype(np.int64)
    return acc.reshape((n,) + s.shape)
