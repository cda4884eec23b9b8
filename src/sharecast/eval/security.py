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
* :func:`measure_security` — all of the above on one classified volume, as typed numbers
  for the report (:class:`~sharecast.eval.results.SecurityNumbers`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..classify import RGBAVolume
from ..render import Camera, Geometry, PreparedOpacity, composite, orbit
from ..schemes import MPVRParams, MSSSParams, RSSParams, SchemeParams, ShareVolume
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
from .results import (
    AttackModes,
    AttackResult,
    LeakageRow,
    OpacityStats,
    SecurityNumbers,
    Uniformity,
)
from .stats import chi2_sf, chi_square_uniform, gammainc, gammaincc

__all__ = [
    "ChannelLeakage",
    "GuessCount",
    "GuessSuccess",
    "MutualInformation",
    "OpacityView",
    "RSSAttack",
    "SecurityMeasurement",
    "auto_bins",
    "best_guess_success",
    "chi2_sf",
    "chi_square_uniform",
    "discretize",
    "eq20_count",
    "equal_value_components",
    "gammainc",
    "gammaincc",
    "joint_codes",
    "measure_security",
    "msss_guess_count",
    "msss_guess_count_bruteforce",
    "msss_guess_table",
    "msss_share_mi_exact",
    "mutual_information",
    "opacity_view",
    "rss_candidates",
    "rss_share_mi_exact",
    "rss_two_share_attack",
    "single_share_leakage",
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


def opacity_view(
    volume: ShareVolume | RGBAVolume,
    *,
    camera: Camera | None = None,
    size: tuple[int, int] = (128, 128),
    step: float | None = None,
) -> OpacityView:
    """The opacity a single datacenter holds of any share volume (or RGBA volume): voxel
    statistics and the rendered accumulated-opacity image, A = Σ_i O_i (DESIGN §1). Identical
    for SR-MPVR, SR-MSSS and SR-RSS: the shape is not hidden by any of them."""
    alpha = np.asarray(volume.alpha)
    if alpha.ndim != 3:
        raise ValueError(f"need an (nz, ny, nx) opacity volume, got shape {alpha.shape}")
    geom = Geometry.of(volume)
    cam = camera or orbit(
        geom.shape,
        geom.spacing,
        geom.origin,
        azimuth=30.0,
        elevation=20.0,
        width=size[0],
        height=size[1],
    )
    prep = PreparedOpacity.build(alpha, geom)
    ones = np.ones(alpha.shape + (1,), dtype=np.uint8)
    _, acc = composite(ones, prep, cam, step=step)
    return OpacityView(
        float(np.mean(alpha > 0)), float(np.mean(alpha >= 0.5)), float(alpha.mean()), acc, cam
    )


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


def single_share_leakage(
    rgb: np.ndarray,
    shares: list[ShareVolume],
    *,
    x: int,
    bins: int = 64,
    permutations: int = 20,
    mask: ArrayLike | None = None,
    channels: Sequence[int] = (0, 1, 2),
) -> list[ChannelLeakage]:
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
        share = sv.values[..., c if p.channels == 3 else 0]
        mi = mutual_information(secret, share, bins=bins, permutations=permutations, mask=sel)
        feats = share
        fbins: int | str = bins
        mi_res = None
        if isinstance(p, MSSSParams) and x > 1:
            codes, _ = joint_codes(
                discretize(share[sel], bins), discretize(share[sel] % x, "exact")
            )
            feats = np.zeros(share.shape, dtype=np.int64)
            feats[sel] = codes
            fbins = "exact"
            mi_res = mutual_information(
                secret, feats, bins="exact", permutations=permutations, mask=sel
            )
        guess = best_guess_success(secret, feats, bins=fbins, mask=sel)
        counts = np.bincount(secret[sel].reshape(-1), minlength=256)
        if isinstance(p, MSSSParams):
            exact = msss_share_mi_exact(counts, p.k, (p.coef_min, p.coef_max), x)
        elif isinstance(p, RSSParams):
            exact = rss_share_mi_exact(
                col[sel].reshape(-1, 3), x, channel=c, t=p.t, coef_range=(p.coef_min, p.coef_max)
            )
        else:  # SR-MPVR: the share is uniform mod q whatever the colour
            exact = 0.0
        out.append(ChannelLeakage(p.scheme, x, int(c), mi, mi_res, float(exact), guess))
    return out


@dataclass(frozen=True)
class SecurityMeasurement:
    """Everything :func:`measure_security` found on one classified volume.

    numbers: the typed figures (:class:`~sharecast.eval.results.SecurityNumbers`); opacity:
    the single datacenter's view of the shape; attack_guess: the colours the two-datacenter
    adversary guessed, (nz, ny, nx, 3) uint8 per share pair (x_i, x_j) (render them with
    the volume's opacity to see what it sees).
    """

    numbers: SecurityNumbers
    opacity: OpacityView
    attack_guess: dict[tuple[int, int], np.ndarray]


def _leak_row(leak: ChannelLeakage) -> LeakageRow:
    res = leak.mi_residue
    return LeakageRow(
        channel="RGB"[leak.channel],
        mi_bits=leak.mi.bits,
        baseline_bits=leak.mi.baseline_mean,
        baseline_std=leak.mi.baseline_std,
        z=leak.mi.z,
        exact_bits=leak.exact_bits,
        secret_entropy_bits=leak.mi.secret_entropy_bits,
        guess_success=leak.guess.success,
        prior_success=leak.guess.prior_success,
        mi_residue_bits=None if res is None else res.bits,
        residue_baseline_bits=None if res is None else res.baseline_mean,
    )


def _attack_row(a: RSSAttack) -> AttackResult:
    return AttackResult(
        exact=a.exact,
        within=dict(a.within),
        certain=a.certain,
        channel_certain=a.channel_certain,
        truth_consistent=a.truth_consistent,
        median_candidates=a.median_candidates,
        mean_log2_candidates=a.mean_log2_candidates,
        voxels=a.n_voxels,
    )


def auto_bins(n: int, secret_values: int, *, per_cell: int = 8, lo: int = 4, hi: int = 64) -> int:
    """Share bins for n samples of a secret with ``secret_values`` distinct values: about
    ``per_cell`` samples per joint cell, so the plug-in bias (≈ cells/(2N ln 2) before the
    Miller–Madow correction) stays small: clip(n / (per_cell·V), lo, hi)."""
    return int(np.clip(n // max(1, per_cell * secret_values), lo, hi))


def measure_security(
    rgba: RGBAVolume,
    *,
    xs: tuple[int, ...] = (1, 5),
    bins: int | None = None,
    permutations: int = 20,
    region: str = "visible",
    max_voxels: int = 1 << 20,
    attack_pairs: tuple[tuple[int, int], ...] = ((1, 2), (4, 5)),
    camera: Camera | None = None,
    t_table: bool = True,
) -> SecurityMeasurement:
    """The security section of the report (paper §7.1) measured on one classified volume.

    With the default parameters of each scheme ((3, 5) SR-MPVR and SR-MSSS, (3, 4, 5)
    SR-RSS): the chi-square uniformity of SR-MPVR shares x ∈ ``xs`` (all voxels); the
    per-channel leakage of share x (:func:`single_share_leakage`) over ``region``
    ("visible": opacity > 0, or "all"), on at most ``max_voxels`` voxels drawn at random,
    with ``bins`` share bins (default :func:`auto_bins` of the region and its colours);
    the exact whole-colour leak of one SR-RSS share; the eq. 20 table (``t_table``); the
    two-datacenter SR-RSS attack for ``attack_pairs`` — blind, with equal-E coherence, and
    with the palette of colours in use (an adversary who knows the colour table: an upper
    bound); and the opacity view. ``numbers.summary`` holds one line per scheme.
    """
    from ..schemes import default_params, share_volume
    from .leakage import random_permutation

    if region not in ("visible", "all"):
        raise ValueError(f"region must be 'visible' or 'all', got {region!r}")
    rgb = rgba.rgb
    shape = rgba.alpha.shape
    sel = rgba.alpha > 0 if region == "visible" else np.ones(shape, dtype=bool)
    if int(sel.sum()) < 16:
        raise ValueError(f"only {int(sel.sum())} voxels in region {region!r}")
    if sel.sum() > max_voxels:
        idx = np.flatnonzero(sel)
        keep = idx[random_permutation(idx.size)[:max_voxels]]
        sel = np.zeros(shape, dtype=bool)
        sel.reshape(-1)[keep] = True
    if bins is None:
        nvals = max(len(np.unique(rgb[..., c][sel])) for c in range(3))
        bins = auto_bins(int(sel.sum()), nvals)
    shares = {s: share_volume(rgba, default_params(s)) for s in ("mpvr", "msss", "rss")}
    mp = shares["mpvr"][0].params
    assert isinstance(mp, MPVRParams)
    q = mp.q
    uniformity = {
        x: Uniformity(*chi_square_uniform(shares["mpvr"][x - 1].values, q, bins=64)) for x in xs
    }
    leakage = {
        s: {
            x: tuple(
                _leak_row(r)
                for r in single_share_leakage(
                    rgb, shares[s], x=x, bins=bins, permutations=permutations, mask=sel
                )
            )
            for x in xs
        }
        for s in shares
    }
    rp = shares["rss"][0].params
    assert isinstance(rp, RSSParams)
    whole = {
        x: rss_share_mi_exact(
            rgb[sel].reshape(-1, 3), x, channel=None, t=rp.t, coef_range=(rp.coef_min, rp.coef_max)
        )
        for x in xs
    }
    vis = rgba.alpha > 0
    palette, weights = np.unique(rgb[vis].reshape(-1, 3), axis=0, return_counts=True)
    attacks: dict[tuple[int, int], AttackModes] = {}
    guesses: dict[tuple[int, int], np.ndarray] = {}
    for xi, xj in attack_pairs:
        si, sj = shares["rss"][xi - 1].values, shares["rss"][xj - 1].values
        blind = rss_two_share_attack(si, sj, xs=(xi, xj), rgb=rgb, mask=vis, coherence=False)
        coherent = rss_two_share_attack(si, sj, xs=(xi, xj), rgb=rgb, mask=vis, coherence=True)
        pal = rss_two_share_attack(
            si,
            sj,
            xs=(xi, xj),
            rgb=rgb,
            mask=vis,
            coherence=True,
            palette=palette,
            palette_weights=weights,
        )
        attacks[(xi, xj)] = AttackModes(_attack_row(blind), _attack_row(coherent), _attack_row(pal))
        guesses[(xi, xj)] = coherent.guess
    view = opacity_view(shares["mpvr"][0], camera=camera)
    num = SecurityNumbers(
        voxels=int(rgba.alpha.size),
        visible_fraction=float(np.mean(rgba.alpha > 0)),
        region=region,
        measured_voxels=int(sel.sum()),
        bins=bins,
        permutations=permutations,
        uniformity=uniformity,
        leakage=leakage,
        rss_whole_colour_exact_bits=whole,
        t_table=tuple(msss_guess_table()) if t_table else (),
        rss_attack=attacks,
        opacity=OpacityStats(view.nonzero_fraction, view.opaque_fraction, view.mean_opacity),
        summary=summary_lines(uniformity, leakage, whole, attacks, max(xs)),
    )
    return SecurityMeasurement(num, view, guesses)


def summary_lines(
    uniformity: Mapping[int, Uniformity],
    leakage: Mapping[str, Mapping[int, Sequence[LeakageRow]]],
    whole: Mapping[int, float],
    attacks: Mapping[tuple[int, int], AttackModes],
    xm: int,
) -> dict[str, str]:
    """One line per scheme on what one share (and two SR-RSS shares) reveal."""
    p_min = min(u.p for u in uniformity.values())
    mp = max(r.excess_bits for r in leakage["mpvr"][xm])
    ms = max(
        r.excess_bits if r.residue_excess_bits is None else r.residue_excess_bits
        for r in leakage["msss"][xm]
    )
    ms_ex = max(r.exact_bits for r in leakage["msss"][xm])
    out = {
        "mpvr": f"share uniform on [0, q) (χ² p ≥ {p_min:.2g}); MI {mp:+.4f} bit vs baseline",
        "msss": f"one share: {ms:.2f} bit/channel above baseline, {ms_ex:.2f} exact "
        f"(x = {xm}: C mod x readable)",
        "rss": f"one share: {whole[xm]:.2f} bit of the colour (x = {xm})",
    }
    if attacks:
        att = max(attacks.values(), key=lambda a: a.palette.exact)
        out["rss"] += (
            f"; two shares: {att.palette.exact:.0%} exact with the palette, "
            f"{att.coherent.exact:.1%} blind"
        )
    return out
