"""Consistency checks for real-valued share images (SR-MSSS, SR-RSS; paper section 7.1.2).

Shares y_i at x_i of a polynomial with r coefficients (r = k for SR-MSSS, r = t + l for
SR-RSS) are consistent iff the polynomial through any r of them predicts the others.
Rendered shares are only approximately polynomial, so "predicts" means within a tolerance:
if every share carries an absolute error of at most ``precision`` (δ_i), the prediction of
share o from the subset S, ŷ_o = Σ_{i∈S} λ_i(x_o)·y_i, satisfies

    |y_o - ŷ_o| <= δ_o + Σ_{i∈S} |λ_i(x_o)|·δ_i =: tol_o

(plus 1e-12 relative slack for float64 rounding).  A residual above tol_o proves that some
share is wrong by more than its stated precision.  δ is what the caller knows about its share
images: 0.5·10^-g for SR-RSS shares rounded to g decimals, plus the renderer's own float error
bound (about c·2^-24·max|C_p| for float32 compositing of c samples).

Naming the wrong share (needs m >= r + 2): leave share i out, fit from r of the rest and test
the remaining m - 1 - r; if exactly one i makes all residuals small, share i is the suspect.
Attribution assumes a single wrong share: two errors that happen to fit a polynomial on r + 1
of the points make an honest share the unique suspect (as for GF(q), see ``_robust``).
With m = r + 1 (e.g. (3, 4, 5) SR-RSS) every leave-one-out fit is trivially consistent:
tampering is detected but cannot be attributed.  With m = r nothing can be checked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._lagrange import apply_rational_rows, as_xs, exact_lagrange_coefficients
from ._ramp import real_interpolating_coefficients

__all__ = ["ResidualCheckResult", "real_consistency_check"]

_REL_SLACK = 1e-12


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields explicitly
class ResidualCheckResult:
    """Outcome of ``real_consistency_check``.

    coefficients: float64 (r, ...) polynomial coefficients (a_0 first) from the first r shares,
        or, where a unique suspect was found, from r shares without it.
    inconsistent: bool (...) some residual of the first-r fit exceeds its tolerance.
    suspect: int64 (...) row index of the share whose removal alone restores consistency,
        -1 where consistent or where no single share explains it.
    max_ratio: float64 (...) max over predicted shares of |residual| / tolerance (first-r fit).
    """

    coefficients: np.ndarray
    inconsistent: np.ndarray
    suspect: np.ndarray
    max_ratio: np.ndarray
    xs: tuple[int, ...]
    r: int
    verified: bool
    reason: str

    @property
    def can_name(self) -> bool:
        """Whether a wrong share can be attributed at all (m >= r + 2)."""
        return len(self.xs) >= self.r + 2

    @property
    def suspect_counts(self) -> np.ndarray:
        """int64 (m,): number of values at which each share is the unique suspect."""
        s = self.suspect.reshape(-1)
        return np.bincount(s[s >= 0], minlength=len(self.xs)).astype(np.int64)

    @property
    def ambiguous(self) -> np.ndarray:
        """bool (...): inconsistent, but no single share explains it."""
        return self.inconsistent & (self.suspect < 0)

    @property
    def clean(self) -> bool:
        """Checked (m > r) and consistent everywhere."""
        return self.verified and not self.inconsistent.any()


def _ratios(
    y: np.ndarray, prec: np.ndarray, xs: tuple[int, ...], sub: list[int], targets: list[int]
) -> np.ndarray:
    """(len(targets), P) |y_o - ŷ_o| / tol_o for the fit through the rows ``sub``."""
    sx = tuple(xs[i] for i in sub)
    out = np.empty((len(targets),) + y.shape[1:], dtype=np.float64)
    for n_o, o in enumerate(targets):
        lam = exact_lagrange_coefficients(sx, xs[o])
        pred = apply_rational_rows((lam,), y[sub])[0]
        tol = prec[o].copy()
        scale = np.abs(y[o])
        for c, i in zip(lam, sub, strict=True):
            tol += abs(float(c)) * prec[i]
            scale += abs(float(c)) * np.abs(y[i])
        tol += _REL_SLACK * scale
        res = np.abs(y[o] - pred)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[n_o] = np.where(res == 0, 0.0, res / tol)
    return out


def real_consistency_check(
    shares: object, xs: object, r: int, *, precision: float | np.ndarray
) -> ResidualCheckResult:
    """Check m >= r real-valued shares (m, ...) at xs against a polynomial with r coefficients.

    ``precision``: bound δ on each share value's absolute error (>= 0), a scalar or an array
    broadcastable to the shares' shape (m, ...).
    """
    x = as_xs(xs)
    m = len(x)
    r = int(r)
    if not 1 <= r <= m:
        raise ValueError(f"need 1 <= r <= number of shares ({m}), got r={r}")
    y = np.asarray(shares, dtype=np.float64)
    if y.ndim < 1 or y.shape[0] != m:
        raise ValueError(f"shares must have shape ({m}, ...) for xs = {x}, got {y.shape}")
    if not np.isfinite(y).all():
        raise ValueError("shares contain NaN or infinity")
    prec = np.broadcast_to(np.asarray(precision, dtype=np.float64), y.shape)
    if (prec < 0).any() or not np.isfinite(prec).all():
        raise ValueError("precision must be finite and >= 0")
    shape = y.shape[1:]
    y = y.reshape(m, -1)
    prec = prec.reshape(m, -1)
    coeffs = real_interpolating_coefficients(y[:r], x[:r])
    suspect = np.full(y.shape[1], -1, dtype=np.int64)
    if m == r:
        return ResidualCheckResult(
            coeffs.reshape((r,) + shape),
            np.zeros(shape, dtype=bool),
            suspect.reshape(shape),
            np.zeros(shape),
            x,
            r,
            False,
            f"only r = {r} shares: no redundancy, nothing can be checked",
        )
    ratio = _ratios(y, prec, x, list(range(r)), list(range(r, m))).max(axis=0)
    bad = ratio > 1.0
    if m >= r + 2 and bad.any():
        yb = y[:, bad]
        pb = prec[:, bad]
        ok = np.zeros((m, yb.shape[1]), dtype=bool)
        for i in range(m):
            rest = [j for j in range(m) if j != i]
            ok[i] = _ratios(yb, pb, x, rest[:r], rest[r:]).max(axis=0) <= 1.0
        unique = ok.sum(axis=0) == 1
        sus_b = np.where(unique, ok.argmax(axis=0), -1)
        suspect[bad] = sus_b
        cb = coeffs[:, bad]
        for i in range(m):
            sel = sus_b == i
            if sel.any():
                rest = [j for j in range(m) if j != i][:r]
                cb[:, sel] = real_interpolating_coefficients(
                    yb[rest][:, sel], tuple(x[j] for j in rest)
                )
        coeffs[:, bad] = cb
    reason = f"{m} shares, r = {r}: detects inconsistency" + (
        "; names a single wrong share"
        if m >= r + 2
        else "; cannot name the wrong share (needs r + 2 shares)"
    )
    return ResidualCheckResult(
        coeffs.reshape((r,) + shape),
        bad.reshape(shape),
        suspect.reshape(shape),
        ratio.reshape(shape),
        x,
        r,
        True,
        reason,
    )
