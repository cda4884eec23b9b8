"""Ramp secret sharing over the integers (SR-RSS, paper section 6.4).

General form: t random coefficients and l secrets in one polynomial of degree t + l - 1,
    F(x) = r_0 + r_1 x + ... + r_{t-1} x^(t-1) + S_0 x^t + ... + S_{l-1} x^(t+l-1),
shares F(p) for p = 1..n.  Any t + l shares determine every coefficient (Vandermonde solve,
exact rational inverse cached per x-set); fewer than t + l leave the secrets partly hidden
(a ramp scheme: secrecy degrades gradually, section 7.1.1).

SR-RSS is t = 1, l = 3 (eq. 19): F'(x) = a_0 + R x + G x^2 + B x^3, one 16-bit share for all
three channels.  The paper's (3, k+3, n) generalisation is t = k random coefficients.
16 bits: with x <= n and R, G, B <= 255, F'(n) <= a_0 + 255·(n + n^2 + n^3), so
a_0 <= 65535 - 255·(n + n^2 + n^3): 26010 for n = 5 (errata: the paper's 26011 overflows),
44115 for n = 4.
"""

from __future__ import annotations

import operator

import numpy as np

from ..field import uniform_int_range
from ._lagrange import apply_rational_rows, as_xs, exact_vandermonde_inverse

__all__ = [
    "ramp_split_with",
    "UINT16_MAX",
    "ramp_share_bound",
    "ramp_default_coeff_range",
    "ramp_split",
    "ramp_reconstruct",
    "real_interpolating_coefficients",
    "rss_a0_max",
    "rss_split",
    "rss_reconstruct",
]

UINT16_MAX = 65535
_BLOCK = 1 << 21


def ramp_share_bound(t: int, l: int, n: int, coeff_hi: int, secret_max: int = 255) -> int:
    """max_x F(x) over x <= n: coeff_hi·Σ_{j<t} n^j + secret_max·Σ_{j<l} n^(t+j)."""
    return int(
        coeff_hi * sum(n**j for j in range(t)) + secret_max * sum(n ** (t + j) for j in range(l))
    )


def ramp_default_coeff_range(t: int, l: int, n: int, secret_max: int = 255) -> tuple[int, int]:
    """(0, a_max) with a_max the largest value for which every share fits 16 bits.

    ValueError if a_max < secret_max (the random part could not even mask one channel):
    pass ``coeff_range`` explicitly and accept shares wider than 16 bits.
    """
    secret_part = secret_max * sum(n ** (t + j) for j in range(l))
    a_max = (UINT16_MAX - secret_part) // sum(n**j for j in range(t))
    if a_max < secret_max:
        raise ValueError(
            f"(t={t}, l={l}, n={n}) shares cannot fit 16 bits with a useful random range "
            f"(a_max = {a_max}); use fewer shares (-n), or pass coeff_range= in Python"
        )
    return 0, a_max


def _check_tln(t: int, l: int, n: int) -> tuple[int, int, int]:
    t, l, n = operator.index(t), operator.index(l), operator.index(n)
    if t < 1 or l < 1 or n < t + l:
        raise ValueError(f"need t >= 1, l >= 1 and n >= t + l, got t={t}, l={l}, n={n}")
    return t, l, n


def ramp_split(
    secrets: object,
    t: int,
    n: int,
    *,
    coeff_range: tuple[int, int] | None = None,
    secret_max: int = 255,
) -> np.ndarray:
    """Shares (n, ...) int64 of l secrets (secrets has shape (l, ...)) at x = 1..n.

    Random coefficients r_0..r_{t-1} uniform on ``coeff_range`` (inclusive, from
    os.urandom; default ``ramp_default_coeff_range``).  Secrets must lie in [0, secret_max].
    """
    s = np.asarray(secrets)
    if s.ndim < 1 or s.dtype.kind not in "iu":
        raise TypeError("secrets must be an integer array of shape (l, ...)")
    l = s.shape[0]
    t, l, n = _check_tln(t, l, n)
    if s.size and (int(s.min()) < 0 or int(s.max()) > secret_max):
        raise ValueError(f"secrets must lie in [0, {secret_max}]")
    lo, hi = (
        ramp_default_coeff_range(t, l, n, secret_max)
        if coeff_range is None
        else (operator.index(coeff_range[0]), operator.index(coeff_range[1]))
    )
    if not 0 <= lo <= hi:
        raise ValueError(f"coeff_range must satisfy 0 <= lo <= hi, got {(lo, hi)}")
    if ramp_share_bound(t, l, n, hi, secret_max) > 2**63 - 1:
        raise ValueError("share values would not fit int64")
    flat = s.reshape(l, -1)
    m = flat.shape[1]
    out = np.empty((n, m), dtype=np.int64)
    xs = np.arange(1, n + 1, dtype=np.int64)[:, None]
    for b0 in range(0, m, _BLOCK):
        b1 = min(b0 + _BLOCK, m)
        acc = np.zeros((n, b1 - b0), dtype=np.int64)
        for j in range(l - 1, -1, -1):  # S_{l-1} .. S_0
            acc *= xs
            acc += flat[j, b0:b1].astype(np.int64)
        for _ in range(t):  # r_{t-1} .. r_0
            acc *= xs
            acc += uniform_int_range(b1 - b0, lo, hi)
        out[:, b0:b1] = acc
    return out.reshape((n,) + s.shape[1:])


def real_interpolating_coefficients(shares: object, xs: object) -> np.ndarray:
    """All m coefficients (m, ...) float64 of the degree-(m-1) polynomial through the m
    shares at xs: exact rational V^-1 applied with common denominators."""
    x = as_xs(xs)
    y = np.asarray(shares)
    if y.ndim < 1 or y.shape[0] != len(x):
        raise ValueError(f"shares must have shape ({len(x)}, ...) for xs = {x}, got {y.shape}")
    return apply_rational_rows(exact_vandermonde_inverse(x), y)


def ramp_reconstruct(shares: object, xs: object, t: int) -> np.ndarray:
    """The l = m - t secrets (l, ...) from exactly m = t + l shares (m, ...) at xs."""
    x = as_xs(xs)
    t = operator.index(t)
    if not 1 <= t < len(x):
        raise ValueError(f"need 1 <= t < number of shares ({len(x)}), got t={t}")
    rows = exact_vandermonde_inverse(x)[t:]
    y = np.asarray(shares)
    if y.ndim < 1 or y.shape[0] != len(x):
        raise ValueError(f"shares must have shape ({len(x)}, ...) for xs = {x}, got {y.shape}")
    return apply_rational_rows(rows, y)


def rss_a0_max(n: int = 5) -> int:
    """65535 - 255·(n + n^2 + n^3): the largest a_0 keeping SR-RSS shares in 16 bits."""
    n = operator.index(n)
    if n not in (4, 5):
        raise ValueError(f"SR-RSS needs n = 4 or 5 (k = 4, 16-bit shares), got n={n}")
    return UINT16_MAX - 255 * (n + n * n + n**3)


def rss_split(rgb: object, n: int = 5) -> np.ndarray:
    """SR-RSS shares (n, ...) uint16 of rgb (..., 3) uint8: F'(p) = a_0 + R p + G p^2 + B p^3,
    a_0 uniform on [0, rss_a0_max(n)] (26010 for n = 5)."""
    c = np.asarray(rgb)
    if c.ndim < 1 or c.shape[-1] != 3:
        raise ValueError(f"rgb must have shape (..., 3), got {c.shape}")
    if c.dtype != np.uint8:
        raise TypeError(f"rgb must be uint8, got {c.dtype}")
    a0 = rss_a0_max(n)
    shares = ramp_split(np.moveaxis(c, -1, 0), 1, n, coeff_range=(0, a0), secret_max=255)
    return shares.astype(np.uint16)


def rss_reconstruct(
    shares: object, xs: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(K, R, G, B) float64 from 4 SR-RSS shares (4, ...) at share numbers xs (any 4 of 1..5).

    Solves the 4×4 Vandermonde system (section 6.4.3); the caller drops K and floors R, G, B.
    """
    x = as_xs(xs)
    if len(x) != 4:
        raise ValueError(f"SR-RSS reconstruction needs exactly 4 shares, got {len(x)}")
    coeffs = real_interpolating_coefficients(shares, x)
    return coeffs[0], coeffs[1], coeffs[2], coeffs[3]


def ramp_split_with(secrets: object, coeffs: np.ndarray, n: int) -> np.ndarray:
    """Shares (n, ...) int64 of l secrets ``(l, ...)`` with given random coefficients
    ``coeffs[i] = r_i`` (shape ``(t, ...)``): F(x) = Σ_i r_i x^i + Σ_j S_j x^(t+j); equals
    :func:`ramp_split` given the same coefficients (same Horner order)."""
    s = np.asarray(secrets)
    l = s.shape[0]
    flat = s.reshape(l, -1)
    m = flat.shape[1]
    c = np.asarray(coeffs, dtype=np.int64).reshape(coeffs.shape[0], m)
    xs = np.arange(1, operator.index(n) + 1, dtype=np.int64)[:, None]
    acc = np.zeros((xs.shape[0], m), dtype=np.int64)
    for j in range(l - 1, -1, -1):  # S_{l-1} .. S_0
        acc *= xs
        acc += flat[j].astype(np.int64)
    for i in range(c.shape[0] - 1, -1, -1):  # r_{t-1} .. r_0
        acc *= xs
        acc += c[i]
    return acc.reshape((xs.shape[0],) + s.shape[1:])
