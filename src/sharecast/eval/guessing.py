"""The guessing count T of the paper's eq. 20 for SR-MSSS, and what a share really reveals.

Paper §7.1.1: for a known share number x_i and one share F'(x_i) = C + Σ_{i=1}^{k−1} a_i x^i
(no modulus), "if we let the probability of knowing the secret pixel color C be 1/T", then

    k = 2:  T = ⌊F'/x⌋ + 1,
    k = 3:  T = Σ_{a=0}^{⌊F'/x²⌋} (⌊(F' − a x²)/x⌋ + 1)                          (eq. 20).

**What T counts.** T is the number of tuples (C, a_1, …, a_{k−1}) of non-negative integers
with C + Σ a_i x^i = F' — the representations of F' as a sum of parts 1, x, …, x^(k−1)
(for k = 3: a = a_2 = 0..⌊F'/x²⌋, then a_1 = 0..⌊(F' − a x²)/x⌋ and C is the rest). It
bounds neither C by 255 nor the a_i by the coefficient range, and it counts coefficient
tuples, not colours: many tuples share one C, and the tuples are not equally likely. So 1/T
is not the probability of guessing C. General k: T_k(F) = Σ_{a=0}^{⌊F/x^(k−1)⌋}
T_{k−1}(F − a x^(k−1)), T_1 = 1; for x = 1 it is the binomial C(F + k − 1, k − 1).

What the adversary can actually narrow C to (:func:`msss_guess_count`): with the coefficient
range public, C must satisfy C ≡ F' (mod x) — every share x reveals C mod x, log2(x) bits,
whatever k — and F' − C ∈ [lo·Σx^i, hi·Σx^i]; so at most ⌈256/x⌉ colours remain, and the
MAP guess of a uniform secret succeeds with probability

    P_succ = Σ_F max_c p(c) p_W(F − c),   W = Σ_{i=1}^{k−1} a_i x^i, a_i uniform on [lo, hi],

computed exactly from the counts of W. :func:`msss_guess_count_bruteforce` computes every
figure by enumeration instead, for small cases, to check the fast path.
"""

from __future__ import annotations

import itertools
import operator
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from .exact_leakage import msss_noise_counts

__all__ = [
    "GuessCount",
    "eq20_count",
    "eq20_count_bruteforce",
    "eq20_count_literal",
    "msss_guess_count",
    "msss_guess_count_bruteforce",
    "msss_guess_table",
]


@lru_cache(maxsize=4096)
def _t(f: int, x: int, k: int) -> int:
    if f < 0:
        return 0
    if k == 1:
        return 1
    if k == 2:
        return f // x + 1
    if k == 3:
        # eq. 20 in closed form: ⌊(F − a x²)/x⌋ = ⌊F/x⌋ − a x, so the sum over a = 0..A is
        # (A + 1)(⌊F/x⌋ + 1) − x·A(A + 1)/2
        a_max = f // (x * x)
        return (a_max + 1) * (f // x + 1) - x * a_max * (a_max + 1) // 2
    step = x ** (k - 1)
    return sum(_t(f - a * step, x, k - 1) for a in range(f // step + 1))


def eq20_count(share: int, x: int, k: int) -> int:
    """The paper's T (eq. 20, generalised to any k): the number of non-negative integer
    tuples (C, a_1, …, a_{k−1}) with C + Σ_{i=1}^{k−1} a_i x^i = share (exact, Python int)."""
    f, x, k = operator.index(share), operator.index(x), operator.index(k)
    if f < 0 or x < 1 or k < 1:
        raise ValueError(f"need share >= 0, x >= 1, k >= 1; got {share}, {x}, {k}")
    return _t(f, x, k)


def eq20_count_literal(share: int, x: int) -> int:
    """Eq. 20 for k = 3 summed term by term exactly as printed (a reference for the closed
    form in :func:`eq20_count`)."""
    f, x = operator.index(share), operator.index(x)
    return sum((f - a * x * x) // x + 1 for a in range(f // (x * x) + 1))


def eq20_count_bruteforce(share: int, x: int, k: int) -> int:
    """T by enumerating every (a_1, …, a_{k−1}) with Σ a_i x^i ≤ share (C is then fixed)."""
    f, x, k = operator.index(share), operator.index(x), operator.index(k)
    ranges = [range(f // x**i + 1) for i in range(1, k)]
    return sum(
        1
        for a in itertools.product(*ranges)
        if sum(ai * x ** (i + 1) for i, ai in enumerate(a)) <= f
    )


@dataclass(frozen=True)
class GuessCount:
    """Guessing figures for one SR-MSSS share number x (one colour channel).

    share_min, share_max: the reachable share values (secret 0..secret_max, a_i in range).
    t_min, t_max: the paper's T (eq. 20) at those shares (T grows with the share);
    t_median: T at the median share of a uniform secret.
    candidates_min / candidates_max: fewest / most colours consistent with a reachable
    share and the public coefficient range; candidates_mean: expected number.
    bayes_success: probability that the MAP guess from the share is right (prior below);
    prior_success: the best guess without the share (1/256 for a uniform secret).
    """

    k: int
    coef_range: tuple[int, int]
    x: int
    secret_max: int
    share_min: int
    share_max: int
    t_min: int
    t_max: int
    t_median: int
    candidates_min: int
    candidates_max: int
    candidates_mean: float
    bayes_success: float
    prior_success: float

    @property
    def paper_claim_holds(self) -> bool:
        """The paper's 7.1.1 claim 'T > 256' for every share."""
        return self.t_min > 256


def _check(
    k: int, coef_range: tuple[int, int], x: int, secret_max: int, prior: ArrayLike | None
) -> tuple[int, int, int, int, int, np.ndarray]:
    k, x, secret_max = operator.index(k), operator.index(x), operator.index(secret_max)
    lo, hi = (operator.index(v) for v in coef_range)
    if k < 2 or x < 1 or secret_max < 0 or not 0 <= lo <= hi:
        raise ValueError(
            f"need k >= 2, x >= 1, secret_max >= 0, 0 <= lo <= hi; got k={k}, "
            f"x={x}, secret_max={secret_max}, range={coef_range}"
        )
    p = np.ones(secret_max + 1) if prior is None else np.asarray(prior, dtype=np.float64)
    if p.shape != (secret_max + 1,) or np.any(p < 0) or p.sum() <= 0:
        raise ValueError(f"prior must be {secret_max + 1} non-negative weights")
    return k, lo, hi, x, secret_max, p / p.sum()


def _median_share(counts: np.ndarray, offset: int) -> int:
    """Smallest share F with 2·(count of shares ≤ F) ≥ total (integer counts: no ties lost)."""
    cdf = np.cumsum(counts)
    return offset + int(np.searchsorted(2 * cdf, cdf[-1]))


def msss_guess_count(
    k: int,
    coef_range: tuple[int, int],
    *,
    x: int,
    secret_max: int = 255,
    prior: ArrayLike | None = None,
) -> GuessCount:
    """T of eq. 20 over the shares of one channel, and the exact figures it stands for.

    ``prior``: weights of the secret values 0..secret_max (default uniform), e.g. the
    histogram of a real volume's channel, for ``bayes_success`` and ``candidates_mean``.
    """
    k, lo, hi, x, smax, p = _check(k, coef_range, x, secret_max, prior)
    w, off = msss_noise_counts(k, (lo, hi), x)
    pw = w / w.sum()
    n_f = w.size + smax
    best = np.zeros(n_f)
    ncand = np.zeros(n_f, dtype=np.int64)
    dist = np.zeros(n_f)
    uniform = np.zeros(n_f, dtype=np.int64)
    for c in range(smax + 1):  # share F = off + c + j with probability p(c)·p_W(j)
        row = p[c] * pw
        sl = slice(c, c + w.size)
        np.maximum(best[sl], row, out=best[sl])
        ncand[sl] += (pw > 0) & (p[c] > 0)
        dist[sl] += row
        uniform[sl] += w
    reach = ncand > 0
    s_min = off
    s_max = off + n_f - 1
    return GuessCount(
        k=k,
        coef_range=(lo, hi),
        x=x,
        secret_max=smax,
        share_min=s_min,
        share_max=s_max,
        t_min=eq20_count(s_min, x, k),
        t_max=eq20_count(s_max, x, k),
        t_median=eq20_count(_median_share(uniform, off), x, k),
        candidates_min=int(ncand[reach].min()),
        candidates_max=int(ncand[reach].max()),
        candidates_mean=float(np.dot(dist, ncand)),
        bayes_success=float(best.sum()),
        prior_success=float(p.max()),
    )


def msss_guess_count_bruteforce(
    k: int,
    coef_range: tuple[int, int],
    *,
    x: int,
    secret_max: int = 255,
    prior: ArrayLike | None = None,
) -> GuessCount:
    """:func:`msss_guess_count` by enumerating every (C, a_1, …, a_{k−1}) in range (and T by
    :func:`eq20_count_bruteforce`); exact rational arithmetic. Small cases only."""
    k, lo, hi, x, smax, _ = _check(k, coef_range, x, secret_max, prior)
    weights = (
        [Fraction(1)] * (smax + 1)
        if prior is None
        else [Fraction(float(v)) for v in np.asarray(prior, dtype=np.float64)]
    )
    tot_w = sum(weights)
    joint: dict[int, Counter[int]] = {}
    n_tuples = (hi - lo + 1) ** (k - 1)
    for c in range(smax + 1):
        for a in itertools.product(range(lo, hi + 1), repeat=k - 1):
            f = c + sum(ai * x ** (i + 1) for i, ai in enumerate(a))
            joint.setdefault(f, Counter())[c] += 1
    best = Fraction(0)
    cand: list[int] = []
    mean = Fraction(0)
    uniform_mass: Counter[int] = Counter()
    for f, cnt in joint.items():
        uniform_mass[f] = sum(cnt.values())
        mass = {c: weights[c] * Fraction(n, n_tuples) / tot_w for c, n in cnt.items()}
        nc = sum(1 for c in cnt if weights[c] > 0)
        if nc == 0:
            continue
        best += max(mass.values())
        cand.append(nc)
        mean += sum(mass.values()) * nc
    shares = sorted(joint)
    acc, total, median = 0, sum(uniform_mass.values()), shares[-1]
    for f in shares:
        acc += uniform_mass[f]
        if 2 * acc >= total:
            median = f
            break
    return GuessCount(
        k=k,
        coef_range=(lo, hi),
        x=x,
        secret_max=smax,
        share_min=shares[0],
        share_max=shares[-1],
        t_min=eq20_count_bruteforce(shares[0], x, k),
        t_max=eq20_count_bruteforce(shares[-1], x, k),
        t_median=eq20_count_bruteforce(median, x, k),
        candidates_min=min(cand),
        candidates_max=max(cand),
        candidates_mean=float(mean),
        bayes_success=float(best),
        prior_success=float(max(weights) / tot_w),
    )


DEFAULT_RANGES: tuple[tuple[int, int], ...] = (
    (0, 255),
    (1, 256),
    (257, 1024),
    (257, 4096),
    (1025, 4096),
)


def msss_guess_table(
    ks: Sequence[int] = (2, 3),
    coef_ranges: Sequence[tuple[int, int]] = DEFAULT_RANGES,
    xs: Sequence[int] = (1, 2, 3, 4, 5),
    *,
    secret_max: int = 255,
    prior: ArrayLike | None = None,
) -> list[GuessCount]:
    """:func:`msss_guess_count` for every (k, range, x): the T table of issue 5 item 6."""
    return [
        msss_guess_count(k, r, x=x, secret_max=secret_max, prior=prior)
        for k in ks
        for r in coef_ranges
        for x in xs
    ]
