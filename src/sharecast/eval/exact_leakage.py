"""Exact mutual information between a secret colour channel and one integer share.

Both integer schemes make a share the secret part plus independent noise from the random
coefficients, S = L(colour) + W, so with p(s | c) = Σ_l p(l | c)·p_W(s − l)

    I(C; S) = H(S) − H(S | C) = H(S) − Σ_c p(c) H(S | C = c)          (bits),

computed here exactly from integer counts (no sampling), for any colour distribution — the
uniform one of the textbook analysis, or the empirical one of a real classified volume. With
``edges`` the share is first put in the bins [e_j, e_{j+1}), giving I(C; bin(S)): the value
the estimator of :mod:`.leakage` should find with the same bins.

* SR-MSSS (paper §6.3), share x of one channel: L = C, W = Σ_{i=1}^{k−1} a_i x^i,
  a_i uniform on [lo, hi]. Then H(S | C) = H(W) for every c.
* SR-RSS (eq. 19 with t random coefficients; (3, 4, 5) is t = 1): L = R x^t + G x^(t+1) +
  B x^(t+2), W = Σ_{j<t} a_j x^j, a_j uniform on [lo, hi]; the secret is one of R, G, B,
  the other two channels vary with it as the colour distribution says.
"""

from __future__ import annotations

import operator

import numpy as np
from numpy.typing import ArrayLike

from .leakage import entropy_bits

__all__ = [
    "box_convolve",
    "msss_noise_counts",
    "msss_share_mi_exact",
    "rss_noise_counts",
    "rss_share_mi_exact",
]


def box_convolve(counts: np.ndarray, lo: int, hi: int, stride: int = 1) -> np.ndarray:
    """out[s] = Σ_{a=lo}^{hi} counts[s − a·stride]: the counts of L + a·stride for a uniform
    on {lo..hi} (one unit per a), in O(len) by cumulative sums along residues mod stride.

    Integer input stays int64 (exact; OverflowError if the total could exceed 2^62); the
    result has length len(counts) + hi·stride.
    """
    lo, hi, stride = operator.index(lo), operator.index(hi), operator.index(stride)
    if not (0 <= lo <= hi) or stride < 1:
        raise ValueError(f"need 0 <= lo <= hi and stride >= 1, got {lo}, {hi}, {stride}")
    c = np.asarray(counts)
    integer = c.dtype.kind in "iu"
    if integer:
        if float(c.sum()) * (hi - lo + 1) > 2.0**62:
            raise OverflowError("counts would overflow int64")
        c = c.astype(np.int64)
    else:
        c = c.astype(np.float64)
    n_out = c.size + hi * stride
    rows = -(-(n_out + stride) // stride)
    buf = np.zeros(rows * stride, dtype=c.dtype)
    buf[stride : stride + c.size] = c  # shifted by one period so index −1 row is zeros
    cum = np.cumsum(buf.reshape(rows, stride), axis=0).reshape(-1)
    s = np.arange(n_out)
    upper = s - lo * stride + stride  # C[s − lo·stride] in shifted coordinates
    lower = s - (hi + 1) * stride + stride  # C[s − (hi+1)·stride]
    out = cum[np.clip(upper, 0, None)] * (upper >= 0)
    out = out - cum[np.clip(lower, 0, None)] * (lower >= 0)
    res: np.ndarray = out
    return res


def _scaled_delta(value: int) -> np.ndarray:
    d = np.zeros(value + 1, dtype=np.int64)
    d[value] = 1
    return d


def msss_noise_counts(k: int, coef_range: tuple[int, int], x: int) -> tuple[np.ndarray, int]:
    """Counts of W = Σ_{i=1}^{k−1} a_i x^i over the (hi − lo + 1)^(k−1) coefficient tuples,
    as (counts, offset): counts[j] tuples give W = offset + j, offset = lo·Σ x^i."""
    lo, hi = (operator.index(v) for v in coef_range)
    k, x = operator.index(k), operator.index(x)
    if k < 2 or x < 1 or not 0 <= lo <= hi:
        raise ValueError(f"need k >= 2, x >= 1, 0 <= lo <= hi; got k={k}, x={x}, {coef_range}")
    w = np.ones(1, dtype=np.int64)
    for i in range(1, k):
        w = box_convolve(w, 0, hi - lo, x**i)
    return w, lo * sum(x**i for i in range(1, k))


def rss_noise_counts(t: int, coef_range: tuple[int, int], x: int) -> tuple[np.ndarray, int]:
    """Counts of W = Σ_{j<t} a_j x^j (SR-RSS random part), as (counts, offset)."""
    lo, hi = (operator.index(v) for v in coef_range)
    t, x = operator.index(t), operator.index(x)
    if t < 1 or x < 1 or not 0 <= lo <= hi:
        raise ValueError(f"need t >= 1, x >= 1, 0 <= lo <= hi; got t={t}, x={x}, {coef_range}")
    return _add_rss_noise(np.ones(1, dtype=np.int64), t, (lo, hi), x), lo * sum(
        x**j for j in range(t)
    )


def _add_rss_noise(counts: np.ndarray, t: int, coef_range: tuple[int, int], x: int) -> np.ndarray:
    """counts ⊛ (counts of Σ_{j<t} (a_j − lo) x^j): one strided box per random coefficient."""
    lo, hi = coef_range
    out = counts
    for j in range(t):
        out = box_convolve(out, 0, hi - lo, x**j)
    return out


def _binned(counts: np.ndarray, offset: int, edges: np.ndarray | None) -> np.ndarray:
    """Counts over share values offset + j, summed into [e_j, e_{j+1}) when edges are given."""
    if edges is None:
        return counts
    e = np.asarray(edges, dtype=np.int64)
    cum = np.concatenate([[0], np.cumsum(counts)])
    idx = np.clip(e - offset, 0, counts.size)
    inside = cum[idx[-1]] - cum[idx[0]]
    if inside != cum[-1]:
        raise ValueError("the bin edges do not cover every possible share value")
    return np.diff(cum[idx])


def _mi_from_conditionals(
    weights: np.ndarray, conds: list[tuple[np.ndarray, int]], edges: np.ndarray | None
) -> float:
    """I = H(S) − Σ_c w_c H(S | c) for conditional share counts (counts, offset) per c."""
    w = np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    lo = min(off for _, off in conds)
    hi = max(off + c.size for c, off in conds)
    total = np.zeros(hi - lo, dtype=np.float64)
    h_cond = 0.0
    cache: dict[int, float] = {}  # without bins a shifted copy has the same entropy
    for wc, (cnt, off) in zip(w, conds, strict=True):
        if wc == 0:
            continue
        if edges is None:
            if id(cnt) not in cache:
                cache[id(cnt)] = entropy_bits(cnt)
            h_cond += wc * cache[id(cnt)]
        else:
            h_cond += wc * entropy_bits(_binned(cnt, off, edges))
        total[off - lo : off - lo + cnt.size] += wc * cnt / cnt.sum()
    h_s = entropy_bits(_binned(total, lo, edges))
    return max(0.0, h_s - h_cond)


def _prior(secret_counts: ArrayLike) -> np.ndarray:
    p = np.asarray(secret_counts, dtype=np.float64).reshape(-1)
    if p.size == 0 or np.any(p < 0) or p.sum() <= 0:
        raise ValueError("secret_counts must be non-negative with a positive sum")
    return p


def msss_share_mi_exact(
    secret_counts: ArrayLike,
    k: int,
    coef_range: tuple[int, int],
    x: int,
    *,
    edges: np.ndarray | None = None,
) -> float:
    """Exact I(C; S_x) in bits for SR-MSSS share x of one channel whose values 0..V−1 occur
    with weights ``secret_counts`` (e.g. np.bincount of a channel, or np.ones(256))."""
    p = _prior(secret_counts)
    w, off = msss_noise_counts(k, coef_range, x)
    conds = [(w, off + c) for c in range(p.size)]
    return _mi_from_conditionals(p, conds, edges)


def rss_share_mi_exact(
    colours: ArrayLike,
    x: int,
    *,
    channel: int | None,
    t: int = 1,
    coef_range: tuple[int, int] = (0, 26010),
    edges: np.ndarray | None = None,
) -> float:
    """Exact I(channel; S_x) in bits for SR-RSS share x = F'(x) (eq. 19, t random terms).

    ``colours``: (N, 3) integer colours whose empirical distribution is the colour law (one
    row per voxel of a real volume), or None for R, G, B independent and uniform on 0..255.
    ``channel``: 0, 1, 2 for R, G, B, or None for the whole colour: I((R, G, B); S_x) =
    H(S) − H(W), since S given the colour is W shifted.
    """
    if channel not in (0, 1, 2, None):
        raise ValueError(f"channel must be 0, 1, 2 or None, got {channel}")
    x = operator.index(x)
    lo, hi = (operator.index(v) for v in coef_range)
    if not 0 <= lo <= hi:
        raise ValueError(f"coefficient range must satisfy 0 <= lo <= hi, got {coef_range}")
    off = lo * sum(x**j for j in range(t))
    powers = [x ** (t + j) for j in range(3)]
    if channel is None:
        if colours is None:
            hist = np.ones(1, dtype=np.int64)
            for pw in powers:
                hist = box_convolve(hist, 0, 255, pw)
        else:
            col = np.asarray(colours).astype(np.int64)
            hist = np.bincount(col @ np.asarray(powers, dtype=np.int64))
        noise = _add_rss_noise(np.ones(1, dtype=np.int64), t, (lo, hi), x)
        s_counts = _add_rss_noise(hist, t, (lo, hi), x)
        if edges is None:
            return max(0.0, entropy_bits(s_counts) - entropy_bits(noise))
        ls = np.flatnonzero(hist)
        cum = np.concatenate([[0], np.cumsum(noise)])
        e = np.asarray(edges, dtype=np.int64)
        # counts of bin j given L = l: CDF_W(e_{j+1} − l) − CDF_W(e_j − l), all l at once
        idx = np.clip(e[None, :] - off - ls[:, None], 0, noise.size)
        per_l = np.diff(cum[idx], axis=1).astype(np.float64)
        if not np.all(per_l.sum(axis=1) == noise.sum()):
            raise ValueError("the bin edges do not cover every possible share value")
        pl = hist[ls].astype(np.float64)
        pl /= pl.sum()
        h_cond = float(np.dot(pl, [entropy_bits(r) for r in per_l]))
        return max(0.0, entropy_bits(pl @ (per_l / noise.sum())) - h_cond)
    if colours is None:
        # L given the channel value v: v·x^(t+channel) + two independent uniform terms
        base = np.ones(1, dtype=np.int64)
        for j in range(3):
            if j != channel:
                base = box_convolve(base, 0, 255, powers[j])
        cond_w = _add_rss_noise(base, t, (lo, hi), x)
        conds = [(cond_w, off + v * powers[channel]) for v in range(256)]
        return _mi_from_conditionals(np.ones(256), conds, edges)
    col = np.asarray(colours)
    if col.ndim != 2 or col.shape[1] != 3 or col.dtype.kind not in "iu":
        raise ValueError(f"colours must be an integer (N, 3) array, got {col.shape} {col.dtype}")
    col = col.astype(np.int64)
    lvals = col @ np.asarray(powers, dtype=np.int64)
    sec = col[:, channel]
    weights, conds = [], []
    for v in np.unique(sec):
        lv = lvals[sec == v]
        lmin = int(lv.min())
        hist = np.bincount(lv - lmin).astype(np.int64)
        conds.append((_add_rss_noise(hist, t, (lo, hi), x), off + lmin))
        weights.append(lv.size)
    return _mi_from_conditionals(np.asarray(weights, dtype=np.float64), conds, edges)
