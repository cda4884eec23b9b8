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

Correcting (radius t, needs m >= r + 2t): the real-valued analogue of Reed–Solomon subset
voting (``_robust``).  At an inconsistent value, a subset S of r shares whose polynomial
predicts all but at most t of the other shares within tolerance is accepted; its
disagreeing shares are marked wrong and the coefficients come from S.  Subsets are tried in
order and the first accepted one wins; no accepted subset: the value stays inconsistent
(detected).  ``correct=None`` keeps the single-share attribution of earlier versions
(t = 1 when m >= r + 2, else 0).  Attribution assumes at most t wrong shares: errors on
c shares that fit another polynomial on r + t of the points (c + t > m − r) make honest
shares the suspects (as for GF(q)); the coalition-safe radius of
:mod:`sharecast.schemes._guarantee` keeps c + t <= m − r for c <= k − 1.
With m = r + 1 (e.g. (3, 4, 5) SR-RSS) nothing can be attributed: tampering is detected.
With m = r nothing can be checked.
"""

from __future__ import annotations

import itertools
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
        or, where the value was corrected, from the accepted r-subset.
    inconsistent: bool (...) some residual of the first-r fit exceeds its tolerance.
    suspect: int64 (...) row index of the one share corrected around at that value, -1 where
        consistent, uncorrectable, or more than one share was corrected.
    max_ratio: float64 (...) max over predicted shares of |residual| / tolerance (first-r fit).
    wrong_mask: bool (m, ...) share i was found wrong at that value and corrected around.
    radius: the correction radius t used.
    """

    coefficients: np.ndarray
    inconsistent: np.ndarray
    suspect: np.ndarray
    max_ratio: np.ndarray
    xs: tuple[int, ...]
    r: int
    verified: bool
    reason: str
    wrong_mask: np.ndarray | None = None
    radius: int = 0

    @property
    def can_name(self) -> bool:
        """Whether a wrong share can be attributed at all (m >= r + 2)."""
        return len(self.xs) >= self.r + 2

    @property
    def corrected(self) -> np.ndarray:
        """bool (...): inconsistent values explained by at most t wrong shares (corrected)."""
        if self.wrong_mask is None:
            return np.zeros(self.inconsistent.shape, dtype=bool)
        return np.asarray(self.wrong_mask.any(axis=0))

    @property
    def suspect_counts(self) -> np.ndarray:
        """int64 (m,): number of values at which each share was found wrong."""
        if self.wrong_mask is None:
            return np.zeros(len(self.xs), dtype=np.int64)
        out: np.ndarray = self.wrong_mask.reshape(len(self.xs), -1).sum(axis=1).astype(np.int64)
        return out

    @property
    def ambiguous(self) -> np.ndarray:
        """bool (...): inconsistent and not corrected (more than t wrong shares: detected)."""
        out: np.ndarray = self.inconsistent & ~self.corrected
        return out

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
    shares: object,
    xs: object,
    r: int,
    *,
    precision: float | np.ndarray,
    correct: int | None = None,
) -> ResidualCheckResult:
    """Check m >= r real-valued shares (m, ...) at xs against a polynomial with r coefficients.

    ``precision``: bound δ on each share value's absolute error (>= 0), a scalar or an array
    broadcastable to the shares' shape (m, ...).  ``correct``: the correction radius t
    (at most ⌊(m − r)/2⌋; ``None``: 1 when m >= r + 2, else 0; 0: detect only).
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
    if correct is not None and (isinstance(correct, bool) or int(correct) < 0):
        raise ValueError(f"correct must be >= 0, got {correct!r}")
    t = (1 if m >= r + 2 else 0) if correct is None else min(int(correct), (m - r) // 2)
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
    wrong = np.zeros(y.shape, dtype=bool)
    if t >= 1 and bad.any():
        cols = np.flatnonzero(bad)
        yb, pb = y[:, cols], prec[:, cols]
        done = np.zeros(cols.size, dtype=bool)
        for sub in itertools.combinations(range(m), r):
            pend = np.flatnonzero(~done)
            if pend.size == 0:
                break
            others = [j for j in range(m) if j not in sub]
            dis = _ratios(yb[:, pend], pb[:, pend], x, list(sub), others) > 1.0
            acc = dis.sum(axis=0) <= t
            if not acc.any():
                continue
            idx = pend[acc]
            for o_i, o in enumerate(others):
                wrong[o, cols[idx]] = dis[o_i, acc]
            coeffs[:, cols[idx]] = real_interpolating_coefficients(
                yb[list(sub)][:, idx], tuple(x[j] for j in sub)
            )
            done[idx] = True
        one = wrong.sum(axis=0) == 1
        suspect[one] = wrong[:, one].argmax(axis=0)
    reason = f"{m} shares, r = {r}: detects inconsistency" + (
        f"; corrects and names up to {t} wrong share(s)"
        if t >= 1
        else (
            "; cannot name the wrong share (needs r + 2 shares)"
            if m < r + 2
            else "; detection only (correction radius 0)"
        )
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
        wrong.reshape((m,) + shape),
        t,
    )
