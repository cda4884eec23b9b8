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
bound (:func:`sharecast.schemes.msss.share_precision` for float64 compositing).

**Fail closed.**  Every comparison is written so that NaN or infinity means "disagree": a
residual counts as agreeing only if ``|y_o − ŷ_o| <= tol_o`` holds with both sides finite
(never ``residual > tol``, which a NaN from an overflowing prediction makes False), and a
fit whose coefficients are not finite is never accepted.  ``invalid`` (bool (m, ...)) marks
values the caller already knows to be wrong (outside the range honest shares can take, or
not finite): they never enter a fit and always count as disagreeing, exactly like a
tampered value.  Without ``invalid``, non-finite shares are refused (ValueError).

Correcting (radius t, needs m >= r + 2t): the real-valued analogue of Reed–Solomon subset
voting (``_robust``), made strict because agreement within a tolerance is not transitive
(a share moved by less than its tolerance agrees with some fits and not with others, which
let a first-accepted-subset rule blame an honest share, issue 22).  At an inconsistent
value, a set W of 1..t shares is named wrong only if, with K the other m − |W| shares,

    (1) every r-subset S ⊆ K predicts every share of K within tolerance (K is consistent),
    (2) every r-subset S ⊆ K predicts every share of W outside its tolerance, and
    (3) no share of K is invalid,

and W is the only such set.  The coefficients come from the first r shares of K; no such
W, or more than one: the value stays inconsistent (detected).  Why this never names an
honest share while c + t <= m − r: K then holds at least m − t − c >= r honest shares,
and the fit through r honest shares predicts every honest share within tolerance (the
tolerance is sound for honest shares), so an honest share in W fails (2).
``correct=None`` keeps the single-share attribution of earlier versions (t = 1 when
m >= r + 2, else 0).  Attribution assumes at most t wrong shares: errors on
c shares that fit another polynomial on r + t of the points (c + t > m − r) make honest
shares the suspects (as for GF(q)); the coalition-safe radius of
:mod:`sharecast.schemes._guarantee` keeps c + t <= m − r for c <= k − 1.
With m = r + 1 (e.g. (3, 4, 5) SR-RSS) nothing can be attributed: tampering is detected.
With m = r nothing can be checked.

**How far an accepted value can be off** (``bound_rows``).  Agreement within a tolerance is
not equality: shares moved by less than their tolerance are not detected, and they move the
decoded coefficients.  Let F_S be the accepted fit, P the polynomial of the honest shares
(|y_j − P(x_j)| <= δ_j for honest j) and D = F_S − P (degree < r).  At an honest share j,
|D(x_j)| <= |y_j − F_S(x_j)| + δ_j =: ε_j (the residual is 0 for j ∈ S).  While the
coalition has at most m − r − t members, at least r honest shares agree with F_S; for any
r of them, H, coefficient i of D is Σ_{j∈H} V_H^{−1}[i][j]·D(x_j), so

    |coefficient_i(F_S) − coefficient_i(P)| <= max_H Σ_{j∈H} |V_H^{−1}[i][j]|·ε_j,

the maximum over the r-subsets H of the shares that agree (honest ones are among them).
``shift_bound`` is this bound (plus the float slack), per requested coefficient row; it is
computed from what was received, so it holds whatever the coalition sent.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._lagrange import (
    apply_rational_rows,
    as_xs,
    exact_lagrange_coefficients,
    exact_vandermonde_inverse,
)
from ._ramp import real_interpolating_coefficients

__all__ = ["ResidualCheckResult", "real_consistency_check"]

_REL_SLACK = 1e-12
#: inconsistent values corrected per block (bounds the subset-agreement tables' memory)
_CHUNK = 1 << 16


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields explicitly
class ResidualCheckResult:
    """Outcome of ``real_consistency_check``.

    coefficients: float64 (r, ...) polynomial coefficients (a_0 first) from the first r shares,
        or, where the value was corrected, from the accepted r-subset (invalid shares are
        read as 0: where ``inconsistent`` and not corrected they are not to be trusted).
    inconsistent: bool (...) some residual of the first-r fit exceeds its tolerance, is not
        finite, or a share is invalid there.
    suspect: int64 (...) row index of the one share corrected around at that value, -1 where
        consistent, uncorrectable, or more than one share was corrected.
    max_ratio: float64 (...) max over predicted shares of |residual| / tolerance (first-r fit;
        inf where not finite or invalid).
    wrong_mask: bool (m, ...) share i was found wrong at that value and corrected around.
    radius: the correction radius t used.
    shift_bound: float64 (len(bound_rows), ...) how far each requested coefficient of an
        accepted value can be from the honest one (module docstring; inf where ambiguous),
        or None when no rows were requested (:meth:`coefficient_bound` computes it for
        chosen values only).
    eps, agreeing: (m, P) the ε_j of the accepted fit and which shares agree with it (the
        inputs of the bound; None when nothing was checked).
    accepted: bool (P,) consistent or corrected.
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
    shift_bound: np.ndarray | None = None
    eps: np.ndarray | None = None
    agreeing: np.ndarray | None = None
    accepted: np.ndarray | None = None

    def coefficient_bound(self, row: int, where: np.ndarray | None = None) -> np.ndarray:
        """``shift_bound`` of coefficient ``row`` (module docstring), at the values
        ``where`` (bool (...)) only: float64 (count,), or (...) for every value when
        ``where`` is None; inf where not accepted or nothing was checked."""
        sel = slice(None) if where is None else np.flatnonzero(np.asarray(where).reshape(-1))
        if self.eps is None or self.agreeing is None or self.accepted is None:
            n = self.inconsistent.size if where is None else int(np.asarray(where).sum())
            full = np.full(n, np.inf)
            return full.reshape(self.inconsistent.shape) if where is None else full
        out: np.ndarray = _shift_bound(
            self.eps[:, sel], self.agreeing[:, sel], self.xs, self.r, (row,)
        )[0]
        out[~self.accepted[sel]] = np.inf
        return out.reshape(self.inconsistent.shape) if where is None else out

    def coefficient_bound_cap(self, row: int) -> np.ndarray:
        """float64 (...): an upper bound of :meth:`coefficient_bound` that costs one pass,
        max_H Σ_j |V_H^{−1}[row][j]| · max_{agreeing j} ε_j (inf where not accepted)."""
        if self.eps is None or self.agreeing is None or self.accepted is None:
            return np.full(self.inconsistent.shape, np.inf)
        c = max(
            sum(abs(float(v)) for v in exact_vandermonde_inverse(h)[row])
            for h in itertools.combinations(self.xs, self.r)
        )
        e = np.where(self.agreeing, self.eps, 0.0).max(axis=0)
        out = np.where(self.accepted & np.isfinite(e), c * e * (1 + 1e-9), np.inf)
        return np.asarray(out).reshape(self.inconsistent.shape)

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


def _residuals(
    y: np.ndarray, prec: np.ndarray, xs: tuple[int, ...], sub: list[int], targets: list[int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(res, tol, slack)`` (len(targets), P): |y_o − ŷ_o| for the fit through the rows
    ``sub``, its tolerance tol_o, and the float slack part of tol_o."""
    sx = tuple(xs[i] for i in sub)
    shape = (len(targets),) + y.shape[1:]
    res, tol, slack = np.empty(shape), np.empty(shape), np.empty(shape)
    with np.errstate(over="ignore", invalid="ignore"):
        for n_o, o in enumerate(targets):
            lam = exact_lagrange_coefficients(sx, xs[o])
            pred = apply_rational_rows((lam,), y[sub])[0]
            t = prec[o].copy()
            scale = np.abs(y[o])
            for c, i in zip(lam, sub, strict=True):
                t += abs(float(c)) * prec[i]
                scale += abs(float(c)) * np.abs(y[i])
            slack[n_o] = _REL_SLACK * scale
            tol[n_o] = t + slack[n_o]
            res[n_o] = np.abs(y[o] - pred)
    return res, tol, slack


def _ratio(res: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """|residual| / tol, 0 where the residual is exactly 0, inf where either is not finite
    (so that ``ratio <= 1`` is the only test of agreement and fails on NaN)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        q: np.ndarray = res / tol
    q[res == 0] = 0.0
    q[~np.isfinite(tol)] = np.inf  # an overflowing tolerance proves nothing
    q[~(q <= np.inf)] = np.inf  # NaN (inf residual over inf tolerance, ...): disagree
    return q


def _agree(res: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """bool: the residual is finite and within its finite tolerance (NaN: disagree)."""
    out: np.ndarray = _ratio(res, tol) <= 1.0
    return out


def _coefficients(y: np.ndarray, xs: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of the fit through all rows of ``y`` and whether they are finite."""
    with np.errstate(over="ignore", invalid="ignore"):
        c = real_interpolating_coefficients(y, xs)
    return c, np.isfinite(c).all(axis=0)


def _shift_bound(
    eps: np.ndarray, agree: np.ndarray, xs: tuple[int, ...], r: int, rows: Sequence[int]
) -> np.ndarray:
    """max over r-subsets H of the agreeing rows of Σ_{j∈H} |V_H^{-1}[i][j]|·ε_j, per row i
    of ``rows`` (module docstring); inf where fewer than r rows agree."""
    m = eps.shape[0]
    out = np.full((len(rows),) + eps.shape[1:], -np.inf)
    for h in itertools.combinations(range(m), r):
        inv = exact_vandermonde_inverse(tuple(xs[j] for j in h))
        ok = agree[list(h)].all(axis=0)
        for n_i, i in enumerate(rows):
            s = np.zeros(eps.shape[1:])
            for c, j in zip(inv[i], h, strict=True):
                s += abs(float(c)) * eps[j]
            out[n_i] = np.where(ok, np.maximum(out[n_i], s), out[n_i])
    out[~np.isfinite(out) | np.isnan(out)] = np.inf
    return out


def real_consistency_check(
    shares: object,
    xs: object,
    r: int,
    *,
    precision: float | np.ndarray,
    correct: int | None = None,
    invalid: np.ndarray | None = None,
    bound_rows: Sequence[int] = (),
) -> ResidualCheckResult:
    """Check m >= r real-valued shares (m, ...) at xs against a polynomial with r coefficients.

    ``precision``: bound δ on each share value's absolute error (>= 0), a scalar or an array
    broadcastable to the shares' shape (m, ...).  ``correct``: the correction radius t
    (at most ⌊(m − r)/2⌋; ``None``: 1 when m >= r + 2, else 0; 0: detect only).
    ``invalid``: bool, broadcastable to (m, ...): values known to be wrong (never fitted
    through, always disagreeing); non-finite shares are then invalid too, without it they
    raise ValueError.  ``bound_rows``: coefficient rows whose ``shift_bound`` to compute.
    """
    x = as_xs(xs)
    m = len(x)
    r = int(r)
    if not 1 <= r <= m:
        raise ValueError(f"need 1 <= r <= number of shares ({m}), got r={r}")
    y = np.array(shares, dtype=np.float64)
    if y.ndim < 1 or y.shape[0] != m:
        raise ValueError(f"shares must have shape ({m}, ...) for xs = {x}, got {y.shape}")
    finite = np.isfinite(y)
    if invalid is None and not finite.all():
        raise ValueError("shares contain NaN or infinity")
    inv = ~finite
    if invalid is not None:
        inv |= np.broadcast_to(np.asarray(invalid, dtype=bool), y.shape)
    y[inv] = 0.0  # read as 0: never fitted through (below), so any value would do
    prec = np.broadcast_to(np.asarray(precision, dtype=np.float64), y.shape)
    if not (np.isfinite(prec).all() and (prec >= 0).all()):
        raise ValueError("precision must be finite and >= 0")
    rows = [int(i) for i in bound_rows]
    if any(not 0 <= i < r for i in rows):
        raise ValueError(f"bound_rows must be coefficient rows 0..{r - 1}, got {rows}")
    shape = y.shape[1:]
    if correct is not None and (isinstance(correct, bool) or int(correct) < 0):
        raise ValueError(f"correct must be >= 0, got {correct!r}")
    t = (1 if m >= r + 2 else 0) if correct is None else min(int(correct), (m - r) // 2)
    y = y.reshape(m, -1)
    prec = prec.reshape(m, -1)
    inv = inv.reshape(m, -1)
    coeffs, fin = _coefficients(y[:r], x[:r])
    suspect = np.full(y.shape[1], -1, dtype=np.int64)
    if m == r:
        bad0 = inv.any(axis=0) | ~fin
        return ResidualCheckResult(
            coeffs.reshape((r,) + shape),
            bad0.reshape(shape),
            suspect.reshape(shape),
            np.where(bad0, np.inf, 0.0).reshape(shape),
            x,
            r,
            False,
            f"only r = {r} shares: no redundancy, nothing can be checked",
            shift_bound=np.full((len(rows),) + shape, np.inf) if rows else None,
        )
    first, rest = list(range(r)), list(range(r, m))
    res0, tol0, slack0 = _residuals(y, prec, x, first, rest)
    ratio0 = _ratio(res0, tol0)
    ratio = ratio0.max(axis=0)
    bad = ~(ratio <= 1.0) | inv.any(axis=0) | ~fin
    ratio = np.where(bad & (ratio <= 1.0), np.inf, ratio)
    wrong = np.zeros(y.shape, dtype=bool)
    # ε_j = |residual_j| + δ_j (+ slack) of the accepted fit, for the shift bound
    eps = prec.copy()
    eps[rest] += res0 + slack0
    agree = ~inv
    agree[rest] &= ratio0 <= 1.0
    accepted = ~bad
    if t >= 1 and bad.any():
        pending = np.flatnonzero(bad)
        subsets = list(itertools.combinations(range(m), r))
        candidates = [w for size in range(1, t + 1) for w in itertools.combinations(range(m), size)]
        for c0 in range(0, pending.size, _CHUNK):
            cols = pending[c0 : c0 + _CHUNK]
            yb, pb, ib = y[:, cols], prec[:, cols], inv[:, cols]
            # ag[s][o]: share o agrees with the fit through subset s (True on s itself, which
            # must hold no invalid share and give finite coefficients)
            ag = []
            for sub in subsets:
                others = [j for j in range(m) if j not in sub]
                res, tol, _ = _residuals(yb, pb, x, list(sub), others)
                a = np.ones((m, cols.size), dtype=bool)
                a[others] = _agree(res, tol) & ~ib[others]
                _, cfin = _coefficients(yb[list(sub)], tuple(x[j] for j in sub))
                a[list(sub)] = ~ib[list(sub)] & cfin
                ag.append(a)
            count = np.zeros(cols.size, dtype=np.int64)
            choice = np.full(cols.size, -1, dtype=np.int64)
            for n_w, w in enumerate(candidates):
                keep = [j for j in range(m) if j not in w]
                ok = ~ib[keep].any(axis=0)
                for sub, a in zip(subsets, ag, strict=True):
                    if set(sub) <= set(keep):
                        ok &= a[keep].all(axis=0) & ~a[list(w)].any(axis=0)
                count += ok
                choice = np.where(ok, n_w, choice)
            for n_w, w in enumerate(candidates):
                idx = np.flatnonzero((count == 1) & (choice == n_w))
                if idx.size == 0:
                    continue
                fit = [j for j in range(m) if j not in w][:r]
                w_rest = np.array([j for j in range(m) if j not in fit], dtype=np.int64)
                bad_rows = np.array(w, dtype=np.int64)
                where = cols[idx]
                res, _, slack = _residuals(yb[:, idx], pb[:, idx], x, fit, [int(j) for j in w_rest])
                cf, _ = _coefficients(yb[fit][:, idx], tuple(x[j] for j in fit))
                wrong[np.ix_(bad_rows, where)] = True
                coeffs[:, where] = cf
                eps[:, where] = prec[:, where]
                eps[np.ix_(w_rest, where)] += res + slack
                agree[:, where] = True
                agree[np.ix_(bad_rows, where)] = False
                accepted[where] = True
        one = wrong.sum(axis=0) == 1
        suspect[one] = wrong[:, one].argmax(axis=0)
    bound = None
    if rows:
        bound = _shift_bound(eps, agree, x, r, rows)
        bound[:, ~accepted] = np.inf
        bound = bound.reshape((len(rows),) + shape)
    with np.errstate(invalid="ignore"):
        eps = np.where(agree, eps, np.inf)  # a disagreeing share's ε is never used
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
        bound,
        eps,
        agree,
        accepted,
    )
