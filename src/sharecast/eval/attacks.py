"""The paper's SR-RSS attack by an adversary holding two datacenters (§7.1.1, §6.4.1).

Two shares of F'(x) = a_0 + R x + G x² + B x³ (eq. 19) at x_i < x_j give, without any
randomness left (a_0 cancels),

    E = (F'(x_j) − F'(x_i)) / (x_j − x_i) = R + s G + t B,   s = x_i + x_j,
                                                              t = x_i² + x_i x_j + x_j²,

one share of a deterministic (3, 3) sharing of (R, G, B): the paper's "(3, 4, 5) → (3, 3, 5)".
The known range of a_0 adds a bounded constraint: with L_i = R x_i + G x_i² + B x_i³ =
x_i E − x_i x_j (G + s B), a_0 = F'(x_i) − L_i ∈ [lo, hi] gives

    u = G + s B ∈ [⌈(lo − F'(x_i) + x_i E)/(x_i x_j)⌉, ⌊(hi − F'(x_i) + x_i E)/(x_i x_j)⌋].

The colours consistent with both are the lattice points of [0, 255]³ on the plane E inside
that slab, found per voxel by :func:`rss_candidates` (B = 0..255, then an interval of G).
Black (E = 0) and white (E = 255(1 + s + t)) are recovered with certainty (§6.4.1: the
(3, 3) scheme "cannot hide black and white"), near-extreme colours nearly so.

Spatial coherence (§6.4.1: "the share values of neighbouring voxels"): neighbouring voxels
with the same E very likely have the same colour, but each drew its own a_0, so the
adversary intersects their u intervals. :func:`rss_two_share_attack` does it over the
26-connected components of equal E (an empty intersection — two colours after all — falls
back to the voxel's own interval). When u is pinned, the candidates lie on the line
(R, G, B) + m·(x_i x_j, −s, 1): at most ⌊255/max(x_i x_j, s)⌋ + 1 colours — two shares can
never do better than that without a prior on colours.

The adversary's guess is the candidate nearest (Euclidean) to the centroid of the candidate
set, or, given a ``palette`` (colours it believes the volume uses, with weights), the most
weighted consistent palette colour.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..engine.numeric import _numeric, need

__all__ = ["RSSAttack", "rss_candidates", "rss_two_share_attack", "equal_value_components"]


def _candidates_kernel(
    e_arr: np.ndarray,
    ulo_arr: np.ndarray,
    uhi_arr: np.ndarray,
    s: int,
    t: int,
    count: np.ndarray,
    guess: np.ndarray,
    cmin: np.ndarray,
    cmax: np.ndarray,
) -> None:
    """Per voxel: number of (R, G, B) ∈ [0,255]³ with R + sG + tB = E and ulo ≤ G + sB ≤ uhi,
    the candidate nearest the centroid, and each channel's min and max over the candidates.

    For B = 0, 1, … while E − tB ≥ 0: G runs over [max(0, ⌈(E − tB − 255)/s⌉, ulo − sB),
    min(255, ⌊(E − tB)/s⌋, uhi − sB)], R = E − tB − sG. The nearest candidate to the
    centroid (r̄, ḡ, b̄) rounds the vertex of the parabola in G per B,
    G = ⌊(ḡ + s(E − tB − r̄)) / (1 + s²) + 0.5⌋ clamped, first minimum of the squared
    distance kept. Compiled: ``csrc/numeric/eval.cpp``."""
    n = need(e_arr, np.int64, 1, "e").size
    for name, a in (("u_lo", ulo_arr), ("u_hi", uhi_arr)):
        if need(a, np.int64, 1, name).size != n:
            raise ValueError(f"{name} must have e's size")
    if need(count, np.int64, 1, "count", writeable=True).size != n:
        raise ValueError("count must have e's size")
    for name, a in (("guess", guess), ("cmin", cmin), ("cmax", cmax)):
        if need(a, np.int64, 2, name, writeable=True).shape != (n, 3):
            raise ValueError(f"{name} must have shape ({n}, 3)")
    _numeric.rss_candidates(e_arr, ulo_arr, uhi_arr, int(s), int(t), count, guess, cmin, cmax)


def rss_candidates(
    e: ArrayLike, u_lo: ArrayLike, u_hi: ArrayLike, *, xs: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Candidate colours for arrays E, u_lo, u_hi (same shape) of a share pair ``xs``.

    Returns (count int64, guess uint8 (..., 3) nearest the candidates' centroid, channel
    minima and maxima int16 (..., 3); −1/256 where there is no candidate).
    """
    xi, xj = xs
    s, t = xi + xj, xi * xi + xi * xj + xj * xj
    ea = np.ascontiguousarray(e, dtype=np.int64).reshape(-1)
    lo = np.ascontiguousarray(u_lo, dtype=np.int64).reshape(-1)
    hi = np.ascontiguousarray(u_hi, dtype=np.int64).reshape(-1)
    if not (ea.shape == lo.shape == hi.shape):
        raise ValueError("e, u_lo and u_hi must have the same shape")
    n = ea.size
    count = np.zeros(n, dtype=np.int64)
    guess = np.zeros((n, 3), dtype=np.int64)
    cmin = np.full((n, 3), 256, dtype=np.int64)
    cmax = np.full((n, 3), -1, dtype=np.int64)
    _candidates_kernel(ea, lo, hi, s, t, count, guess, cmin, cmax)
    shape = np.shape(e)
    s3 = shape + (3,)
    return (
        count.reshape(shape),
        guess.astype(np.uint8).reshape(s3),
        cmin.astype(np.int16).reshape(s3),
        cmax.astype(np.int16).reshape(s3),
    )


def _components_kernel(vals: np.ndarray, parent: np.ndarray) -> None:
    """Union–find over the 13 "forward" neighbours of 26 of every voxel with an equal value
    (the root kept is the smaller index, paths compressed); then parent[i] = root of i.
    ``vals`` 3-D int64 or float64, ``parent`` = arange(vals.size) on entry. Compiled:
    ``csrc/numeric/eval.cpp``."""
    if vals.dtype != np.float64:
        need(vals, np.int64, 3, "vals")
    need(vals, vals.dtype, 3, "vals")
    need(parent, np.int64, 1, "parent", writeable=True)
    if parent.size != vals.size:
        raise ValueError("parent must have one entry per voxel")
    _numeric.components(vals, parent)


def equal_value_components(values: np.ndarray) -> np.ndarray:
    """Labels (int64, same shape) of the 26-connected components of equal value of a 3-D
    array; a label is the smallest flat index in its component."""
    v = np.ascontiguousarray(values)
    if v.ndim != 3:
        raise ValueError(f"need a 3-D array, got shape {v.shape}")
    if v.dtype.kind in "biu":
        v = v.astype(np.int64)  # the same equalities (every integer dtype fits int64 exactly)
    elif v.dtype.kind == "f":
        v = v.astype(np.float64)  # float32 → float64 is exact: the same equalities
    else:
        raise TypeError(f"values must be integers or floats, got dtype {v.dtype}")
    parent = np.arange(v.size, dtype=np.int64)
    _components_kernel(v, parent)
    return parent.reshape(v.shape)


@dataclass(frozen=True)
class RSSAttack:
    """Outcome of the two-datacenter attack on an SR-RSS (3, 4, 5) sharing.

    Fractions are over the attacked voxels (``n_voxels``, e.g. those with opacity > 0).
    exact: the guess equals the colour; within: {tolerance: fraction with every channel
    within ±tolerance}; certain: a single candidate colour (recovered with certainty);
    channel_certain: (R, G, B) fractions where every candidate has the true channel value;
    truth_consistent: the true colour is among the candidates (1 without coherence; below
    1 where equal-E neighbours had different colours); median_candidates and
    mean_log2_candidates: what is left to guess (24 bits before, log2 of the count after);
    guess: the adversary's guessed colours (nz, ny, nx, 3) uint8.
    """

    xs: tuple[int, int]
    coherence: bool
    n_voxels: int
    exact: float
    within: dict[int, float]
    certain: float
    channel_certain: tuple[float, float, float]
    truth_consistent: float
    median_candidates: float
    mean_log2_candidates: float
    guess: np.ndarray


def _u_interval(
    fi: np.ndarray, e: np.ndarray, xi: int, xj: int, a0: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    xij = xi * xj
    base = xi * e - fi
    return -((-(a0[0] + base)) // xij), (a0[1] + base) // xij


def _palette_guess(
    guess: np.ndarray,
    e: np.ndarray,
    ulo: np.ndarray,
    uhi: np.ndarray,
    palette: ArrayLike,
    weights: ArrayLike | None,
    s: tuple[int, int],
) -> np.ndarray:
    """Replace the guess by the heaviest palette colour consistent with (E, u interval)."""
    pal = np.asarray(palette, dtype=np.int64).reshape(-1, 3)
    w = np.ones(pal.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (pal.shape[0],):
        raise ValueError("palette_weights must have one weight per palette colour")
    t = s[1]
    pe = pal[:, 0] + s[0] * pal[:, 1] + t * pal[:, 2]
    pu = pal[:, 1] + s[0] * pal[:, 2]
    order = np.lexsort((-w, pe))
    pe, pu, pal = pe[order], pu[order], pal[order]
    start = np.searchsorted(pe, e, side="left")
    end = np.searchsorted(pe, e, side="right")
    found = np.zeros(e.shape, dtype=bool)
    out = guess.copy()
    for off in range(int((end - start).max(initial=0))):
        idx = start + off
        ok = (~found) & (idx < end)
        idc = np.minimum(idx, pe.size - 1)
        ok &= (pu[idc] >= ulo) & (pu[idc] <= uhi)
        out[ok] = pal[idc[ok]]
        found |= ok
    return out


def rss_two_share_attack(
    share_i: np.ndarray,
    share_j: np.ndarray,
    *,
    xs: tuple[int, int],
    rgb: np.ndarray,
    a0_range: tuple[int, int] = (0, 26010),
    coherence: bool = True,
    mask: ArrayLike | None = None,
    tolerances: tuple[int, ...] = (1, 2, 5, 10),
    palette: ArrayLike | None = None,
    palette_weights: ArrayLike | None = None,
) -> RSSAttack:
    """Carry out the two-datacenter attack on share volumes (nz, ny, nx) or (…, 1) of SR-RSS
    (3, 4, 5) at share numbers ``xs`` and score it against the true colours ``rgb``.

    ``a0_range``: the public range of a_0; ``coherence``: intersect the a_0 constraints
    over components of equal E (over every voxel); ``mask``: the voxels to enumerate and
    score (default all; the returned guess is 0 elsewhere); ``palette``: optional (M, 3)
    colours the adversary believes in (see module docstring).
    """
    xi, xj = (int(v) for v in xs)
    if not 1 <= xi < xj:
        raise ValueError(f"need share numbers 1 <= x_i < x_j, got {xs}")
    fi = np.asarray(share_i).astype(np.int64)
    fj = np.asarray(share_j).astype(np.int64)
    if fi.ndim == 4:
        fi, fj = fi[..., 0], fj[..., 0]
    truth = np.asarray(rgb)
    if fi.shape != fj.shape or fi.ndim != 3 or truth.shape != fi.shape + (3,):
        raise ValueError(
            f"share shapes {fi.shape}, {fj.shape} and rgb {truth.shape} must be "
            "(nz, ny, nx) and (nz, ny, nx, 3)"
        )
    diff = fj - fi
    if np.any(diff % (xj - xi)):
        raise ValueError(
            "the two shares are not of one eq. 19 polynomial at these xs "
            "(F'(x_j) − F'(x_i) is not divisible by x_j − x_i)"
        )
    e = diff // (xj - xi)
    ulo, uhi = _u_interval(fi, e, xi, xj, a0_range)
    if coherence:
        lab = equal_value_components(e).reshape(-1)
        glo = np.full(lab.size, np.iinfo(np.int64).min)
        ghi = np.full(lab.size, np.iinfo(np.int64).max)
        np.maximum.at(glo, lab, ulo.reshape(-1))
        np.minimum.at(ghi, lab, uhi.reshape(-1))
        clo, chi = glo[lab], ghi[lab]
        empty = clo > chi
        ulo = np.where(empty, ulo.reshape(-1), clo).reshape(e.shape)
        uhi = np.where(empty, uhi.reshape(-1), chi).reshape(e.shape)
    sel = np.ones(e.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if sel.shape != e.shape:
        raise ValueError(f"mask shape {sel.shape} != {e.shape}")
    e_s, ulo_s, uhi_s = e[sel], ulo[sel], uhi[sel]  # only the scored voxels are enumerated
    cnt, gs_u8, cmin, cmax = rss_candidates(e_s, ulo_s, uhi_s, xs=(xi, xj))
    s_t = (xi + xj, xi * xi + xi * xj + xj * xj)
    if palette is not None:
        gs_u8 = _palette_guess(gs_u8, e_s, ulo_s, uhi_s, palette, palette_weights, s_t)
    guess = np.zeros(e.shape + (3,), dtype=np.uint8)
    guess[sel] = gs_u8
    tr = truth[sel].astype(np.int64)
    gs = gs_u8.astype(np.int64)
    err = np.abs(gs - tr).max(axis=1) if tr.size else np.zeros(0, np.int64)
    t_u = tr[:, 1] + s_t[0] * tr[:, 2]
    consistent = (cnt > 0) & (t_u >= ulo_s) & (t_u <= uhi_s)
    chan = tuple(
        float(np.mean(consistent & (cmin[:, c] == tr[:, c]) & (cmax[:, c] == tr[:, c])))
        for c in range(3)
    )
    n = int(sel.sum())
    return RSSAttack(
        xs=(xi, xj),
        coherence=coherence,
        n_voxels=n,
        exact=float(np.mean(err == 0)),
        within={int(k): float(np.mean(err <= k)) for k in tolerances},
        certain=float(np.mean(consistent & (cnt == 1))),
        channel_certain=chan,  # type: ignore
        truth_consistent=float(np.mean(consistent)),
        median_candidates=float(np.median(cnt)) if cnt.size else 0.0,
        mean_log2_candidates=float(np.mean(np.log2(np.maximum(cnt, 1)))),
        guess=guess,
    )
