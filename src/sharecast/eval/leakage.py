"""Measured leakage of one share: mutual information and the success of the best guess.

Both work on paired samples (secret value, share value), one pair per voxel, e.g. the red
channel of a classified volume and datacenter p's share of it.

Mutual information (:func:`mutual_information`), in bits,

    I(C; S) = H(C) + H(S) − H(C, S),   H(X) = −Σ_x p(x) log2 p(x),

estimated by the plug-in (maximum-likelihood) entropies of the discretised samples with the
Miller–Madow correction H_MM = H_ML + (m − 1)/(2N ln 2) (m occupied cells, N samples), so

    Î = Î_ML + [(m_C − 1) + (m_S − 1) − (m_CS − 1)] / (2N ln 2).

Finite samples still give a positive estimate for independent C and S; the **permutation
baseline** is the same estimate on pairs whose share column has been shuffled (independent by
construction, same marginals), repeated ``permutations`` times: a leak is real when Î stands
well above that baseline (``z`` = (Î − mean) / std of the baseline). Discretising S never
creates information (data processing), so Î estimates a lower bound on I(C; S) for the
exact share; :mod:`.exact_leakage` gives the exact values to compare with.

Best guess (:func:`best_guess_success`): the MAP guess ĉ(s) = argmax_c n_train(c, s) learned
on a random half of the voxels, scored on the other half, against the prior's best guess
argmax_c n_train(c) — an operational leakage figure in the units a user cares about.

Shuffles and splits use ``os.urandom`` (no numpy generator in the library).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..engine.numeric import _numeric, need

__all__ = [
    "GuessSuccess",
    "MutualInformation",
    "best_guess_success",
    "discretize",
    "entropy_bits",
    "joint_codes",
    "mutual_information",
    "random_permutation",
]

_LN2 = math.log(2.0)
_MAX_TABLE = 1 << 26


def _fisher_yates(out: np.ndarray, words: np.ndarray) -> bool:
    """Shuffle ``out`` (int64) in place: for i = n−1 … 1, j uniform on [0, i] by Lemire's
    multiply-and-reject on 32-bit ``words`` (m = w·(i+1), reject while m mod 2^32 <
    (2^32 − (i+1)) mod (i+1); j = ⌊m / 2^32⌋), exactly uniform; swap out[i], out[j]. Returns
    False if ``words`` ran out (caller redraws). Compiled: ``csrc/numeric/eval.cpp``."""
    need(out, np.int64, 1, "out", writeable=True)
    need(words, np.uint32, 1, "words")
    return _numeric.fisher_yates(out, words)


def random_permutation(n: int) -> np.ndarray:
    """A uniformly random permutation of range(n) (n < 2^32), Fisher–Yates driven by
    os.urandom."""
    if not 0 <= n < 2**32:
        raise ValueError(f"n must be in [0, 2^32), got {n}")
    while True:
        out = np.arange(n, dtype=np.int64)
        words = np.frombuffer(os.urandom(4 * (n + 64 + n // 256)), dtype=np.uint32)
        if _fisher_yates(out, words):
            return out


def discretize(values: ArrayLike, bins: int | str | np.ndarray = 64) -> tuple[np.ndarray, int]:
    """Codes 0..m−1 (int64, flattened) of ``values`` and the number m of cells.

    ``bins``: an int — equal-frequency (quantile) bins, or the distinct values themselves
    when there are at most that many; ``"exact"`` — one cell per distinct value; an array —
    explicit increasing edges, cell j = [e_j, e_{j+1}) (a value outside [e_0, e_last) is an
    error).
    """
    v = np.asarray(values).reshape(-1)
    if isinstance(bins, str):
        if bins != "exact":
            raise ValueError(f"bins must be an int, 'exact' or an array of edges, got {bins!r}")
        uniq, codes = np.unique(v, return_inverse=True)
        return codes.astype(np.int64), int(uniq.size)
    if isinstance(bins, (int, np.integer)):
        if bins < 1:
            raise ValueError(f"bins must be >= 1, got {bins}")
        uniq, codes = np.unique(v, return_inverse=True)
        if uniq.size <= bins:
            return codes.astype(np.int64), int(uniq.size)
        qs = np.quantile(v.astype(np.float64), np.linspace(0.0, 1.0, int(bins) + 1)[1:-1])
        inner = np.unique(qs)
        codes = np.searchsorted(inner, v.astype(np.float64), side="right")
        return codes.astype(np.int64), int(inner.size + 1)
    edges = np.asarray(bins)
    if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0):
        raise ValueError("bin edges must be a strictly increasing 1-D array of >= 2 values")
    if v.size and (v.min() < edges[0] or v.max() >= edges[-1]):
        raise ValueError(
            f"values in [{v.min()}, {v.max()}] fall outside the edges [{edges[0]}, {edges[-1]})"
        )
    codes = np.searchsorted(edges, v, side="right") - 1
    return codes.astype(np.int64), int(edges.size - 1)


def joint_codes(*columns: tuple[np.ndarray, int]) -> tuple[np.ndarray, int]:
    """Combine (codes, m) pairs from :func:`discretize` into one code per sample (row-major)."""
    if not columns:
        raise ValueError("need at least one column")
    codes, m = columns[0]
    out = codes.astype(np.int64).copy()
    total = m
    for c, mc in columns[1:]:
        if c.shape != codes.shape:
            raise ValueError("all columns must have the same number of samples")
        if total * mc > 2**62:
            raise ValueError("too many joint cells")
        out = out * mc + c
        total *= mc
    uniq, dense = np.unique(out, return_inverse=True)
    return dense.astype(np.int64), int(uniq.size)


def entropy_bits(counts: ArrayLike) -> float:
    """Plug-in entropy −Σ (n_i/N) log2(n_i/N) of a histogram (zeros ignored)."""
    c = np.asarray(counts, dtype=np.float64).reshape(-1)
    c = c[c > 0]
    n = c.sum()
    if n <= 0:
        return 0.0
    return float(math.log2(n) - np.dot(c, np.log2(c)) / n)


def _mi_terms(cs: np.ndarray, mc: int, ss: np.ndarray, ms: int) -> tuple[float, float]:
    """(plug-in MI, Miller–Madow MI) in bits of paired codes."""
    n = cs.size
    hc_counts = np.bincount(cs, minlength=mc)
    hs_counts = np.bincount(ss, minlength=ms)
    if mc * ms <= _MAX_TABLE:
        joint = np.bincount(cs * ms + ss, minlength=mc * ms)
    else:
        _, joint = np.unique(cs * ms + ss, return_counts=True)
    plug = entropy_bits(hc_counts) + entropy_bits(hs_counts) - entropy_bits(joint)
    occ_c = int(np.count_nonzero(hc_counts))
    occ_s = int(np.count_nonzero(hs_counts))
    occ_cs = int(np.count_nonzero(joint))
    corr = ((occ_c - 1) + (occ_s - 1) - (occ_cs - 1)) / (2.0 * n * _LN2)
    return plug, plug + corr


@dataclass(frozen=True)
class MutualInformation:
    """An estimate of I(secret; share) in bits with its permutation baseline.

    bits: Miller–Madow estimate; plugin_bits: uncorrected; baseline_*: the same estimator on
    shuffled pairs; secret_entropy_bits: plug-in H(C) (the most there is to leak); cells:
    (secret cells, share cells) used.
    """

    bits: float
    plugin_bits: float
    baseline_mean: float
    baseline_std: float
    baseline_max: float
    permutations: int
    n: int
    secret_entropy_bits: float
    cells: tuple[int, int]

    @property
    def excess_bits(self) -> float:
        """Estimate above the mean of the independent-pairs baseline."""
        return self.bits - self.baseline_mean

    @property
    def z(self) -> float:
        """(Î − baseline mean) / baseline std; inf when the baseline does not vary."""
        if self.baseline_std > 0:
            return self.excess_bits / self.baseline_std
        return math.inf if self.excess_bits > 0 else 0.0

    @property
    def fraction_of_secret(self) -> float:
        """Î / H(C): the share of the secret's entropy that leaks."""
        return self.bits / self.secret_entropy_bits if self.secret_entropy_bits > 0 else 0.0


def _pairs(
    secret: ArrayLike, share: ArrayLike, mask: ArrayLike | None
) -> tuple[np.ndarray, np.ndarray]:
    """Flat (secret, share) pairs, validated, restricted to ``mask`` if given."""
    c = np.asarray(secret)
    s = np.asarray(share)
    if c.shape != s.shape:
        raise ValueError(f"secret and share must have the same shape, got {c.shape}, {s.shape}")
    if c.dtype.kind not in "iub":
        raise TypeError(f"secret must be integer valued, got dtype {c.dtype}")
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != c.shape:
            raise ValueError(f"mask shape {m.shape} != {c.shape}")
        c, s = c[m], s[m]
    return c.reshape(-1), s.reshape(-1)


def mutual_information(
    secret: ArrayLike,
    share: ArrayLike,
    *,
    bins: int | str | np.ndarray = 64,
    permutations: int = 20,
    mask: ArrayLike | None = None,
) -> MutualInformation:
    """Plug-in I(C; S) with Miller–Madow correction and a permutation baseline (see module).

    ``secret``: integer values, one per voxel (a colour channel 0..255), each distinct value
    its own cell. ``share``: the same number of share values, discretised by ``bins``
    (:func:`discretize`). ``mask``: optional boolean selection of the voxels to use.
    """
    c, s = _pairs(secret, share, mask)
    if c.size < 2:
        raise ValueError("need at least two samples")
    if permutations < 0:
        raise ValueError("permutations must be >= 0")
    cs, mc = discretize(c, "exact")
    ss, ms = discretize(s, bins)
    plug, mm = _mi_terms(cs, mc, ss, ms)
    base = [_mi_terms(cs, mc, ss[random_permutation(ss.size)], ms)[1] for _ in range(permutations)]
    b = np.asarray(base, dtype=np.float64)
    return MutualInformation(
        bits=mm,
        plugin_bits=plug,
        baseline_mean=float(b.mean()) if b.size else 0.0,
        baseline_std=float(b.std(ddof=1)) if b.size > 1 else 0.0,
        baseline_max=float(b.max()) if b.size else 0.0,
        permutations=permutations,
        n=int(c.size),
        secret_entropy_bits=entropy_bits(np.bincount(cs, minlength=mc)),
        cells=(mc, ms),
    )


@dataclass(frozen=True)
class GuessSuccess:
    """Held-out success of the MAP guess from one share against the prior's best guess.

    success: fraction of test voxels with |ĉ(s) − c| ≤ tolerance; prior_success: the same
    for the single best guess without the share; n_train, n_test: voxels in each half.
    """

    success: float
    prior_success: float
    tolerance: int
    n_train: int
    n_test: int
    share_cells: int

    @property
    def advantage(self) -> float:
        """success − prior_success: what seeing the share is worth to the adversary."""
        return self.success - self.prior_success

    @property
    def stderr(self) -> float:
        """Binomial standard error of ``success``."""
        p = self.success
        return math.sqrt(max(p * (1 - p), 0.0) / self.n_test) if self.n_test else math.inf


def _window_scores(table: np.ndarray, tol: int) -> np.ndarray:
    """score[..., g] = Σ_{|c − g| ≤ tol} table[..., c] (box filter along the last axis)."""
    if tol == 0:
        return table
    v = table.shape[-1]
    cum = np.concatenate(
        [np.zeros(table.shape[:-1] + (1,), table.dtype), np.cumsum(table, axis=-1)], axis=-1
    )
    g = np.arange(v)
    hi = np.minimum(g + tol + 1, v)
    lo = np.maximum(g - tol, 0)
    out: np.ndarray = cum[..., hi] - cum[..., lo]
    return out


def best_guess_success(
    secret: ArrayLike,
    share: ArrayLike,
    *,
    bins: int | str | np.ndarray = 64,
    tolerance: int = 0,
    train_fraction: float = 0.5,
    mask: ArrayLike | None = None,
) -> GuessSuccess:
    """Success rate of the best single-share guess of the secret, cross-validated.

    The voxels are split at random into a training part (``train_fraction``) and a test
    part. From the training pairs the adversary takes, for every share cell s, the guess
    ĉ(s) = argmax_g Σ_{|c − g| ≤ tol} n(c, s) (the MAP guess; for tolerance 0 the most
    frequent secret with that share), and ĉ_0 = argmax_g Σ_{|c−g|≤tol} n(c) without the
    share (used too for share cells never seen in training). Both are scored on the test
    part. ``secret`` must hold non-negative integers (colour values); ties go to the
    smallest value.
    """
    c, s = _pairs(secret, share, mask)
    c = c.astype(np.int64)
    if c.size < 4:
        raise ValueError("need at least four samples")
    if int(c.min()) < 0:
        raise ValueError("secret values must be non-negative integers")
    if not 0.0 < train_fraction < 1.0:
        raise ValueError(f"train_fraction must be in (0, 1), got {train_fraction}")
    if tolerance < 0:
        raise ValueError("tolerance must be >= 0")
    v = int(c.max()) + 1
    ss, ms = discretize(s, bins)
    if ms * v > _MAX_TABLE:
        raise ValueError(
            f"{ms} share cells x {v} secret values is too large a table: use fewer bins"
        )
    perm = random_permutation(c.size)
    n_train = min(max(1, int(round(train_fraction * c.size))), c.size - 1)
    tr, te = perm[:n_train], perm[n_train:]
    table = np.bincount(ss[tr] * v + c[tr], minlength=ms * v).reshape(ms, v)
    scores = _window_scores(table, tolerance)
    prior_scores = _window_scores(table.sum(axis=0), tolerance)
    prior_guess = int(np.argmax(prior_scores))
    guess = np.argmax(scores, axis=1)
    guess[table.sum(axis=1) == 0] = prior_guess
    ct = c[te]
    ok = np.abs(guess[ss[te]] - ct) <= tolerance
    ok0 = np.abs(prior_guess - ct) <= tolerance
    return GuessSuccess(
        float(ok.mean()), float(ok0.mean()), int(tolerance), int(tr.size), int(te.size), ms
    )
