"""Error-correcting reconstruction of GF(q) Shamir shares (beyond the paper, DESIGN §1).

m shares of a degree-(k-1) polynomial at distinct x form a Reed–Solomon codeword of length m
and dimension k (minimum distance m - k + 1).  Per secret value:

* e = floor((m - k) / 2) wrong shares can be corrected: a polynomial of degree < k that agrees
  with at least m - e shares is unique (two of them would agree on >= m - 2e >= k points).
* up to m - k wrong shares are always *detected*: the m - (m-k) >= k honest shares fix the
  true polynomial, so the m shares cannot all be consistent.

Decoder (subset voting, one compiled pass over all values, ``csrc/numeric/shamir.cpp``): for
each value, interpolate from a k-subset of the shares (Lagrange coefficients cached, Shoup
products), predict the other m - k shares and count disagreements; the first subset with <=
e disagreements is accepted and its disagreeing shares are marked wrong. Values are handled
in blocks; the subset that explained most of the previous block is tried first, so a share
image that is wrong everywhere costs extra subsets in the first block only. No accepted
subset: the value is ``uncorrectable`` (more than e errors, detected).

What the result guarantees, with E the true number of wrong shares at a value:
E <= e: the value is correct and exactly the wrong shares are marked.  e < E <= m - k: the
value is never reported consistent; it is either ``uncorrectable`` or (if the wrong shares
were chosen to fit another polynomial, which random errors almost never do) ``corrected`` to a
wrong value.  Corrections are only as trustworthy as the assumption E <= e.

Values known to be wrong (``invalid``: e.g. outside [0, q), which no share of GF(q) holds)
are decoded as the value 0 — any value is just another wrong value, so the statements above
hold unchanged — and then always counted as wrong shares: marked in ``wrong_mask``, and the
value is ``uncorrectable`` when they and the decoder's own finds exceed the radius.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..engine.numeric import _numeric, need
from ..field import shoup_precompute
from ._lagrange import _check_prime, as_xs, lagrange_coefficients_at
from ._shamir import _as_int_array, lincomb_kernel

__all__ = ["RobustDecodeResult", "shamir_robust_decode"]


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields explicitly
class RobustDecodeResult:
    """Outcome of ``shamir_robust_decode``.

    values: int64 (...) decoded secrets (where ``uncorrectable``: the plain reconstruction from
        the first k shares, not to be trusted).
    wrong_mask: bool (m, ...) share i was found wrong at that value (and corrected around),
        or is marked ``invalid`` there (m > k; with m = k nothing is marked).
    uncorrectable: bool (...) more than ``max_correctable`` wrong shares detected.
    xs: share numbers of the m rows, k: threshold.
    verified: True iff there was redundancy to check (m > k); ``reason`` says why not.
    radius: the correction radius t the decoder used (``correct``, at most ⌊(m − k)/2⌋).
    """

    values: np.ndarray
    wrong_mask: np.ndarray
    uncorrectable: np.ndarray
    xs: tuple[int, ...]
    k: int
    verified: bool
    reason: str
    radius: int = -1

    @property
    def max_correctable(self) -> int:
        """e = floor((m - k) / 2)."""
        return (len(self.xs) - self.k) // 2

    @property
    def detects_beyond(self) -> int:
        """s = m − k − 2t: wrong shares detected on top of the t corrected (2t + s ≤ m − k)."""
        return len(self.xs) - self.k - 2 * max(0, self.radius)

    @property
    def max_detectable(self) -> int:
        """m - k: this many wrong shares per value are always detected."""
        return len(self.xs) - self.k

    @property
    def wrong_counts(self) -> np.ndarray:
        """int64 (m,): number of values at which each share was found wrong."""
        out: np.ndarray = self.wrong_mask.reshape(len(self.xs), -1).sum(axis=1).astype(np.int64)
        return out

    @property
    def corrected(self) -> np.ndarray:
        """bool (...): values where at least one share was wrong and was corrected (not
        uncorrectable: an invalid share is marked wrong there too, but nothing was
        corrected)."""
        return np.asarray(self.wrong_mask.any(axis=0) & ~self.uncorrectable)

    @property
    def suspect_shares(self) -> tuple[int, ...]:
        """Share numbers (x) found wrong at one value or more."""
        return tuple(x for x, c in zip(self.xs, self.wrong_counts, strict=True) if c > 0)

    @property
    def clean(self) -> bool:
        """Checked (m > k) and every share consistent at every value."""
        return self.verified and not self.wrong_mask.any() and not self.uncorrectable.any()


_BLOCK = 2048  # values per block (the kernel's kDecodeBlock): m·B int64 shares stay in cache


def _decode_kernel(
    ys: np.ndarray,
    subsets: np.ndarray,
    others: np.ndarray,
    pc: np.ndarray,
    pp: np.ndarray,
    zc: np.ndarray,
    zp: np.ndarray,
    e: Any,
    q: Any,
    values: np.ndarray,
    wrong: np.ndarray,
    uncorr: np.ndarray,
) -> int:
    """Subset-voting decoder.  ys (m, N); subsets (S, k); others (S, m-k);
    pc/pp (S, m-k, k): Lagrange coefficients (and Shoup constants) predicting share others[s, o]
    from the shares subsets[s]; zc/zp (S, k): coefficients at 0.  Returns #values out of range.

    Blocks of values are processed share-row by share-row (inner loops stream contiguous
    memory and vectorise); values not yet explained are compacted and passed to the next
    subset.  The subset that explained most values of the previous block is tried first."""
    m, n = need(ys, np.int64, 2, "ys").shape
    ns, k = need(subsets, np.int64, 2, "subsets").shape
    shapes = {
        "others": (need(others, np.int64, 2, "others").shape, (ns, m - k)),
        "pc": (need(pc, np.int64, 3, "pc").shape, (ns, m - k, k)),
        "pp": (need(pp, np.uint64, 3, "pp").shape, (ns, m - k, k)),
        "zc": (need(zc, np.int64, 2, "zc").shape, (ns, k)),
        "zp": (need(zp, np.uint64, 2, "zp").shape, (ns, k)),
        "values": (need(values, np.int64, 1, "values", writeable=True).shape, (n,)),
        "wrong": (need(wrong, np.bool_, 2, "wrong", writeable=True).shape, (m, n)),
        "uncorr": (need(uncorr, np.bool_, 1, "uncorr", writeable=True).shape, (n,)),
    }
    for name, (got, want) in shapes.items():
        if got != want:
            raise ValueError(f"{name} has shape {got}, expected {want}")
    return _numeric.robust_decode(
        ys, subsets, others, pc, pp, zc, zp, int(e), int(q), values, wrong, uncorr
    )


@lru_cache(maxsize=64)
def _tables(
    xs: tuple[int, ...], k: int, q: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Subset tables for the decoder (cached per (xs, k, q); treat as read-only)."""
    m = len(xs)
    subs = list(itertools.combinations(range(m), k))
    oth = [[i for i in range(m) if i not in s] for s in subs]
    ns, no = len(subs), m - k
    pc = np.zeros((ns, no, k), dtype=np.int64)
    pp = np.zeros((ns, no, k), dtype=np.uint64)
    zc = np.zeros((ns, k), dtype=np.int64)
    zp = np.zeros((ns, k), dtype=np.uint64)
    for si, (s, o) in enumerate(zip(subs, oth, strict=True)):
        sx = tuple(xs[i] for i in s)
        for oi, other in enumerate(o):
            lam = lagrange_coefficients_at(sx, xs[other], q)
            pc[si, oi] = lam
            pp[si, oi] = [shoup_precompute(c, q) for c in lam]
        lam0 = lagrange_coefficients_at(sx, 0, q)
        zc[si] = lam0
        zp[si] = [shoup_precompute(c, q) for c in lam0]
    sub_arr = np.array(subs, dtype=np.int64).reshape(ns, k)
    oth_arr = np.array(oth, dtype=np.int64).reshape(ns, no)
    return sub_arr, oth_arr, pc, pp, zc, zp


def shamir_robust_decode(
    shares: object,
    xs: object,
    k: int,
    q: int,
    *,
    correct: int | None = None,
    invalid: np.ndarray | None = None,
) -> RobustDecodeResult:
    """Reconstruct GF(q) Shamir secrets from m >= k shares (m, ...) at share numbers xs,
    correcting up to t wrong shares per value and naming them.

    ``correct``: the radius t (default and at most ⌊(m − k)/2⌋); ``correct=0`` only
    detects.  A value is accepted when some k-subset's polynomial disagrees with at most t
    of the m shares; t wrong shares are corrected and m − k − 2t more still detected.
    Against c colluding shares an accepted value is right whenever c + t ≤ m − k (the
    coalition policy of :mod:`sharecast.schemes._guarantee`).
    m = k: nothing can be checked; the plain reconstruction is returned with verified False.
    ``invalid``: bool, broadcastable to the shares' shape: values known to be wrong (module
    docstring), counted as wrong shares (m = k: ``uncorrectable``).  Share values outside
    [0, q) that ``invalid`` does not mark raise ValueError (a malformed share).
    """
    q = _check_prime(int(q))
    x = as_xs(xs)
    m = len(x)
    k = int(k)
    if not 1 <= k <= m:
        raise ValueError(f"need 1 <= k <= number of shares ({m}), got k={k}")
    if correct is not None and (isinstance(correct, bool) or int(correct) < 0):
        raise ValueError(f"correct must be >= 0, got {correct!r}")
    e = (m - k) // 2 if correct is None else min(int(correct), (m - k) // 2)
    y = _as_int_array(shares, "shares")
    if y.ndim < 1 or y.shape[0] != m:
        raise ValueError(f"shares must have shape ({m}, ...) for xs = {x}, got {y.shape}")
    shape = y.shape[1:]
    y2 = y.reshape(m, -1)
    inv = None
    if invalid is not None:
        inv = np.broadcast_to(np.asarray(invalid, dtype=bool), y.shape).reshape(m, -1)
        if inv.any():
            y2 = np.where(inv, np.int64(0), y2)  # decoded as a wrong value (module docstring)
        else:
            inv = None
    values = np.empty(y2.shape[1], dtype=np.int64)
    wrong = np.zeros(y2.shape, dtype=bool)
    uncorr = np.zeros(y2.shape[1], dtype=bool)
    if m == k:
        lam = lagrange_coefficients_at(x, 0, q)
        bad = lincomb_kernel(
            y2,
            np.array(lam, dtype=np.int64),
            np.array([shoup_precompute(c, q) for c in lam], dtype=np.uint64),
            np.int64(q),
            values,
        )
        reason = (
            f"only k = {k} shares: no redundancy, a wrong share cannot be detected "
            f"(need more than k shares, section 7.1.2)"
        )
        verified = False
    else:
        bad = _decode_kernel(y2, *_tables(x, k, q), np.int64(e), np.int64(q), values, wrong, uncorr)
        reason = (
            f"{m} shares, k = {k}: corrects {e} and detects {m - k - e} wrong share(s) per value"
        )
        verified = True
    if bad:
        raise ValueError(f"{bad} share value(s) outside [0, q): not shares of GF({q})")
    if inv is not None:
        wrong |= inv
        if m == k:
            uncorr |= inv.any(axis=0)
            wrong[:] = False  # nothing was corrected around: the value is detected
        else:
            uncorr |= wrong.sum(axis=0) > e
    return RobustDecodeResult(
        values=values.reshape(shape),
        wrong_mask=wrong.reshape((m,) + shape),
        uncorrectable=uncorr.reshape(shape),
        xs=x,
        k=k,
        verified=verified,
        reason=reason,
        radius=e if m > k else 0,
    )
