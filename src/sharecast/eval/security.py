"""Security measurements (paper §7.1): what k − 1 or fewer datacenters learn, measured.

Everything the report's security section needs, as pure functions (no I/O):

* :func:`chi_square_uniform` — an SR-MPVR share volume is uniform on [0, q) (:mod:`.stats`).
* :func:`mutual_information`, :func:`best_guess_success` — estimated leakage of one share
  about a colour channel, with a permutation baseline (:mod:`.leakage`), beside the exact
  values of :mod:`.exact_leakage` (:func:`msss_share_mi_exact`, :func:`rss_share_mi_exact`).
* :func:`eq20_count`, :func:`msss_guess_count`, :func:`msss_guess_table` — the paper's T
  (eq. 20) and what it stands for (:mod:`.guessing`).
* :func:`rss_two_share_attack` — the (3, 4, 5) → (3, 3, 5) attack with two datacenters
  (:mod:`.attacks`).
* :func:`opacity_view` — what every datacenter sees of the shape, the same in all schemes.
* :func:`single_share_leakage` — the per-scheme, per-channel leakage table of one share.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..render import Camera, Geometry, PreparedOpacity, composite, orbit
from ..schemes import SchemeParams, ShareVolume
from .attacks import RSSAttack, equal_value_components, rss_candidates, rss_two_share_attack
from .exact_leakage import msss_share_mi_exact, rss_share_mi_exact
from .guessing import (
    GuessCount,
    eq20_count,
    msss_guess_count,
    msss_guess_count_bruteforce,
    msss_guess_table,
)
from .leakage import (
    GuessSuccess,
    MutualInformation,
    best_guess_success,
    discretize,
    joint_codes,
    mutual_information,
)
from .stats import chi2_sf, chi_square_uniform, gammainc, gammaincc

__all__ = [
    "ChannelLeakage", "GuessCount", "GuessSuccess", "MutualInformation", "OpacityView",
    "RSSAttack", "best_guess_success", "chi2_sf", "chi_square_uniform", "discretize",
    "eq20_count", "equal_value_components", "gammainc", "gammaincc", "joint_codes",
    "msss_guess_count", "msss_guess_count_bruteforce", "msss_guess_table",
    "msss_share_mi_exact", "mutual_information", "opacity_view", "rss_candidates",
    "rss_share_mi_exact", "rss_two_share_attack", "single_share_leakage",
]


@dataclass(frozen=True)
class OpacityView:
    """What one datacenter sees of the shape (opacity is copied into every share).

    nonzero_fraction: voxels with A_v > 0; opaque_fraction: voxels with A_v ≥ 0.5;
    image: accumulated opacity A = Σ O_i = 1 − T per pixel (H, W) float64 for ``camera``,
    rendered with the datacenter's own traversal and a constant colour channel.
    """

    nonzero_fraction: float
    opaque_fraction: float
    mean_opacity: float
    image: np.ndarray
    camera: Camera


def opacity_view(volume, *, camera: Camera | None = None, size: tuple[int, int] = (128, 128),
                 step: float | None = None) -> OpacityView:
    """The opacity a single datacenter holds of any share volume (or RGBA volume): voxel
    statistics and the rendered accumulated-opacity image, A = Σ_i O_i (DESIGN §1). Identical
    for SR-MPVR, SR-MSSS and SR-RSS: the shape is not hidden by any of them."""
    alpha = np.asarray(volume.alpha)
    if alpha.ndim != 3:
        raise ValueError(f"need an (nz, ny, nx) opacity volume, got shape {alpha.shape}")
    geom = Geometry.of(volume)
    cam = camera or orbit(geom.shape, geom.spacing, geom.origin, azimuth=30.0, elevation=20.0,
                          width=size[0], height=size[1])
    prep = PreparedOpacity.build(alpha, geom)
    ones = np.ones(alpha.shape + (1,), dtype=np.uint8)
    _, acc = composite(ones, prep, cam, step=step)
    return OpacityView(float(np.mean(alpha > 0)), float(np.mean(alpha >= 0.5)),
                       float(alpha.mean()), acc, cam)


@dataclass(frozen=True)
class ChannelLeakage:
    """Leakage of share x of one scheme about one colour channel.

    mi: the estimate from the share value in ``bins`` quantile bins; mi_residue: for SR-MSSS
    the estimate from (bin, share mod x) — the residue carries C mod x exactly; exact_bits:
    the exact I(C; S_x) for this volume's colour distribution (0 for SR-MPVR: the share is
    uniform whatever the secret); guess: held-out MAP guess success from the same features.
    """

    scheme: str
    x: int
    channel: int
    mi: MutualInformation
    mi_residue: MutualInformation | None
    exact_bits: float
    guess: GuessSuccess


def single_share_leakage(rgb: np.ndarray, shares: list[ShareVolume], *, x: int,
                         bins: int = 64, permutations: int = 20, mask=None,
                         channels=(0, 1, 2)) -> list[ChannelLeakage]:
    """Per-channel leakage of datacenter x's share volume about the colours ``rgb``.

    ``shares``: the n share volumes of one sharing (only share x is looked at); ``mask``:
    voxels to use (default all; e.g. ``alpha > 0`` for the visible ones).
    """
    sv = next((s for s in shares if s.x == x), None)
    if sv is None:
        raise ValueError(f"no share with x = {x} among {[s.x for s in shares]}")
    p: SchemeParams = sv.params
    col = np.asarray(rgb)
    sel = np.ones(col.shape[:3], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    out = []
    for c in channels:
        secret = col[..., c]
        share = sv.values[..., 0 if p.scheme == "rss" else c]
        mi = mutual_information(secret, share, bins=bins, permutations=permutations, mask=sel)
        feats = share
        fbins: int | str = bins
        mi_res = None
        if p.scheme == "msss" and x > 1:
            codes, _ = joint_codes(discretize(share[sel], bins), discretize(share[sel] % x,
                                                                            "exact"))
            feats = np.zeros(share.shape, dtype=np.int64)
            feats[sel] = codes
            fbins = "exact"
            mi_res = mutual_information(secret, feats, bins="exact", permutations=permutations,
                                        mask=sel)
        guess = best_guess_success(secret, feats, bins=fbins, mask=sel)
        counts = np.bincount(secret[sel].reshape(-1), minlength=256)
        if p.scheme == "mpvr":
            exact = 0.0
        elif p.scheme == "msss":
            exact = msss_share_mi_exact(counts, p.k, (p.coef_min, p.coef_max), x)
        else:
            exact = rss_share_mi_exact(col[sel].reshape(-1, 3), x, channel=c, t=p.t,
                                       coef_range=(p.coef_min, p.coef_max))
        out.append(ChannelLeakage(p.scheme, x, int(c), mi, mi_res, float(exact), guess))
    return out
