"""Section 6 — security (paper 7.1): tables and the figure of what datacenters see."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...schemes import NAMES, SCHEMES
from ..paper import T_CLAIM
from ..results import Results, SecurityNumbers
from .figures import Figures
from .markdown import figure, pct, table
from .panels import Panel, picture_grid

#: the adversaries of the two-datacenter SR-RSS attack, in words
MODE_TEXT = {
    "blind": "blind",
    "coherent": "equal-E coherence",
    "palette": "coherence + colour palette known (upper bound)",
}


def pair_text(pair: tuple[int, int]) -> str:
    return f"{pair[0]} + {pair[1]}"


def figures(r: Results, images: Mapping[str, np.ndarray], out: Path) -> Figures:
    sec = r.security
    if sec is None:
        return {}
    row1 = [
        Panel(images["security/plain"], "secret image (plain)", "what the client sees"),
        Panel(
            images["security/opacity"],
            "opacity image of any share image",
            "identical in SR-MPVR, SR-MSSS, SR-RSS"
            if sec.opacity_images_identical
            else "DIFFERS between schemes",
        ),
    ]
    row2 = []
    for (xi, xj), modes in sec.numbers.rss_attack.items():
        a = modes.coherent
        row2.append(
            Panel(
                images[f"security/attack/{xi},{xj}"],
                f"SR-RSS datacenters {pair_text((xi, xj))} collude",
                f"guessed colours rendered: {pct(a.exact, 1)} of voxels exact,\n"
                f"{pct(a.within.get(10, 0.0), 1)} within ±10",
            )
        )
    path = picture_grid(
        out / "fig6_security.png",
        [row1, row2],
        row_labels=["one datacenter", "two datacenters"],
        title=f"{sec.dataset}: what the datacenters see",
        dpi=r.config.dpi,
    )
    return {"security": path}


def _joined(values: list[float], fmt: str) -> str:
    return " / ".join(format(v, fmt) for v in values)


def leak_table(num: SecurityNumbers) -> str:
    rows = []
    for s in SCHEMES:
        for x, chans in num.leakage.get(s, {}).items():
            res = [c.residue_excess_bits for c in chans]
            rows.append(
                [
                    NAMES[s],
                    x,
                    _joined([c.excess_bits for c in chans], "+.4f"),
                    _joined([c.z for c in chans], ".1f"),
                    " / ".join(f"{v:.3f}" for v in res if v is not None) or "—",
                    _joined([c.exact_bits for c in chans], ".3f"),
                    _joined([100 * c.guess_success for c in chans], ".2f"),
                    _joined([100 * c.prior_success for c in chans], ".2f"),
                ]
            )
    return table(
        [
            "scheme",
            "share x",
            "MI − baseline, R / G / B (bits)",
            "z",
            "MI of (share bin, share mod x) − baseline",
            "exact MI (bits)",
            "best guess right (%)",
            "prior guess (%)",
        ],
        rows,
        align="lrrrrrrr",
    )


def t_table(num: SecurityNumbers) -> str:
    by: dict[tuple[int, tuple[int, int]], dict[int, str]] = {}
    claim: dict[tuple[int, tuple[int, int]], bool] = {}
    for g in num.t_table:
        key = (g.k, g.coef_range)
        by.setdefault(key, {})[g.x] = (
            f"T {g.t_min:,}–{g.t_max:,}; {g.candidates_min}–{g.candidates_max} colours; "
            f"{100 * g.bayes_success:.2f} %"
        )
        claim[key] = claim.get(key, True) and g.t_min > T_CLAIM
    xs = sorted({g.x for g in num.t_table})
    rows = [
        [
            k,
            f"[{rng[0]}, {rng[1]}]",
            *(per.get(x, "—") for x in xs),
            "yes" if claim[k, rng] else "no",
        ]
        for (k, rng), per in by.items()
    ]
    return table(
        ["k", "a_i range", *(f"x = {x}" for x in xs), f"T > {T_CLAIM} for every share"],
        rows,
        align="rl" + "l" * len(xs) + "c",
    )


def attack_table(num: SecurityNumbers) -> str:
    rows = []
    for pair, modes in num.rss_attack.items():
        for mode, a in (
            ("blind", modes.blind),
            ("coherent", modes.coherent),
            ("palette", modes.palette),
        ):
            rows.append(
                [
                    pair_text(pair),
                    MODE_TEXT[mode],
                    f"{a.voxels:,}",
                    pct(a.exact, 1),
                    pct(a.within.get(1, 0.0), 1),
                    pct(a.within.get(5, 0.0), 1),
                    pct(a.within.get(10, 0.0), 1),
                    pct(a.certain, 1),
                    f"{a.median_candidates:g}",
                    f"{a.mean_log2_candidates:.1f}",
                ]
            )
    return table(
        [
            "datacenters",
            "adversary",
            "voxels",
            "exact colour",
            "±1",
            "±5",
            "±10",
            "certain (1 candidate)",
            "median candidates",
            "mean log2 candidates (bits)",
        ],
        rows,
        align="llrrrrrrrr",
    )


def write(r: Results, figs: Figures, out: Path) -> str:
    head = ["## 6. Security (paper 7.1)", ""]
    sec = r.security
    if sec is None:
        return "\n".join(head + ["Not measured in this run.", ""])
    num = sec.numbers
    chk = sec.checks
    uni = "; ".join(
        f"share {x}: χ² = {u.stat:.1f}, p = {u.p:.3g}" for x, u in num.uniformity.items()
    )
    rss_whole = ", ".join(
        f"share {x}: {v:.3f} bit" for x, v in num.rss_whole_colour_exact_bits.items()
    )
    op = num.opacity
    lines = head + [
        f"Measured on {sec.dataset} with each scheme's default parameters "
        "(`sharecast.eval.security.measure_security`): fresh share volumes from the CSPRNG; "
        f"leakage over {num.measured_voxels:,} voxels drawn at random among those with "
        f"opacity > 0 (of {num.voxels:,}), share values in {num.bins} quantile bins, "
        f"{num.permutations} permutations for the baseline (the same estimate on pairs with "
        "the share column shuffled: what independence gives on this sample).",
        "",
        "### 6.1 SR-MPVR: one share is uniform on [0, q)",
        "",
        f"χ² test of the share values in 64 equal bins of [0, q), every voxel: {uni}. A share "
        "of SR-MPVR is uniform whatever the colours (perfect secrecy, paper 7.1.1): its "
        "measured MI is at the baseline below.",
        "",
        "### 6.2 Leakage of one share of each scheme",
        "",
        "Mutual information between a colour channel and datacenter x's share value "
        "(Miller–Madow estimate minus the permutation baseline; z = (estimate − baseline) / "
        "baseline std), the exact MI for this volume's colour distribution "
        "(`exact_leakage`), and the success of the best guess of the channel from the share "
        "(MAP learned on half the voxels, scored on the other half) against the best guess "
        "without it. For SR-MSSS the share also reveals C mod x exactly (the residue column, "
        f"log2 x bits at most). SR-RSS, whole colour (R, G, B together): {rss_whole}.",
        "",
        leak_table(num),
        "",
        "### 6.3 The guessing count T of eq. 20 (SR-MSSS)",
        "",
        "Per (k, coefficient range, share number x): the paper's T at the smallest and largest "
        "reachable share, the number of colours actually consistent with a share and the "
        "public range (every share reveals C mod x), and the probability that the best guess "
        "from one share is right for a uniform colour (1/256 = 0.39 % without it). The paper "
        f"claims T > {T_CLAIM} for a_i > {T_CLAIM} and x < 5; T counts coefficient tuples, not "
        "colours, so a large T does not mean a hard guess (`sharecast.eval.guessing`).",
        "",
        t_table(num),
        "",
        f"Checked here by brute force: eq. 20 in closed form against the printed sum and an "
        f"enumeration of all (a_1, …, a_(k−1)) for every share below {chk.eq20_shares_below}, "
        f"k = 2, 3, x = 1..5 ({chk.eq20_cases} cases, "
        f"{len(chk.eq20_mismatches)} mismatches); the candidates and guess success against "
        f"a full enumeration of (C, a_1, …) in {chk.guess_cases} small cases "
        f"(k, range, max colour = {', '.join(str(c) for c in chk.guess_setups)}; "
        f"{len(chk.guess_mismatches)} mismatches).",
        "",
        "### 6.4 Two datacenters against SR-RSS: (3, 4, 5) → (3, 3, 5)",
        "",
        "Two colluding datacenters subtract their shares, which removes a_0 and leaves "
        "E = R + (x_i + x_j)·G + (x_i² + x_i·x_j + x_j²)·B and a range for the rest "
        "(`rss_two_share_attack`); *blind* enumerates the colours consistent with both shares, "
        "*equal-E coherence* intersects the a_0 constraints of voxels with the same E, "
        "*palette* also knows the colours in use (an upper bound on the attack). Fractions "
        "are over the voxels with opacity > 0.",
        "",
        attack_table(num),
        "",
        "### 6.5 What one datacenter sees of the shape",
        "",
        f"Opacity is copied into every share (paper section 6): a single datacenter holds the "
        f"whole opacity volume — {pct(op.nonzero_fraction, 1)} of the voxels non-zero, "
        f"{pct(op.opaque_fraction, 1)} at least 0.5 — and renders the exact opacity image "
        f"of every view. The opacity images of the three schemes' share images at "
        f"{sec.view} are {'identical' if sec.opacity_images_identical else 'NOT identical'}"
        f" and {'equal' if sec.opacity_equals_plain else 'NOT equal'} to round(255·A) of "
        "the plain render: the shape is public in every scheme, only the colour is hidden.",
        "",
    ]
    if "security" in figs:
        lines += [
            figure(
                figs["security"],
                out,
                "Top: the plain image and the opacity image every datacenter "
                "computes (the shape). Bottom: the colours two colluding SR-RSS "
                "datacenters guess (equal-E coherence), rendered with the public "
                "opacity.",
                number="Figure 6",
            ),
            "",
        ]
    return "\n".join(lines)
