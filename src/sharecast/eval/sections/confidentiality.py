"""Section 6 — security (paper 7.1), measured with :mod:`sharecast.eval.security`.

On the head: SR-MPVR share uniformity (χ²), the leakage of one share of each scheme
(mutual information against a permutation baseline, the exact value, the best guess), the
paper's T of eq. 20 for SR-MSSS (checked against brute-force counts here, on small cases),
the two-datacenter SR-RSS attack ((3, 4, 5) → (3, 3, 5)) and what one datacenter sees of
the opacity — the same for every scheme.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...classify import RGBAVolume
from ...render import over_background, render
from ...schemes import NAMES, SCHEMES
from ..context import Context
from ..datasets import Dataset
from ..markdown import figure, pct, table
from ..panels import Panel, picture_grid

#: brute-force checks: eq. 20 for every share value below this, k = 2, 3, x = 1..5
EQ20_SHARES = 120
#: (k, coefficient range, secret_max) of the brute-force check of the guessing figures
GUESS_CASES = ((2, (0, 15), 15), (2, (3, 9), 15), (3, (0, 5), 7), (3, (2, 6), 7))


def steps() -> int:
    return 2


def brute_force_checks() -> dict:
    """eq. 20 (closed form) against its printed sum and an enumeration, and the exact
    guessing figures against full enumeration, on small cases."""
    from ..guessing import eq20_count_bruteforce, eq20_count_literal
    from ..security import (
        eq20_count,
        msss_guess_count,
        msss_guess_count_bruteforce,
    )

    n_eq, bad_eq = 0, []
    for k in (2, 3):
        for x in range(1, 6):
            for f in range(EQ20_SHARES):
                t = eq20_count(f, x, k)
                ok = t == eq20_count_bruteforce(f, x, k)
                if k == 3:
                    ok = ok and t == eq20_count_literal(f, x)
                n_eq += 1
                if not ok:
                    bad_eq.append([k, x, f])
    n_g, bad_g = 0, []
    for k, rng, smax in GUESS_CASES:
        for x in range(1, 6):
            a = dataclasses.asdict(msss_guess_count(k, rng, x=x, secret_max=smax))
            b = dataclasses.asdict(msss_guess_count_bruteforce(k, rng, x=x, secret_max=smax))
            n_g += 1
            same = all(
                abs(a[key] - b[key]) <= 1e-12 if isinstance(a[key], float) else a[key] == b[key]
                for key in a
            )
            if not same:
                bad_g.append([k, list(rng), x])
    return {
        "eq20_cases": n_eq,
        "eq20_mismatches": bad_eq,
        "guess_cases": n_g,
        "guess_mismatches": bad_g,
        "eq20_shares_below": EQ20_SHARES,
        "guess_setups": [[k, list(r), s] for k, r, s in GUESS_CASES],
    }


def measure(ctx: Context, ds: Dataset) -> None:
    from ..security import measure_security

    cfg = ctx.config
    out = ctx.section("security")
    out["dataset"] = ds.label
    cam = ds.camera(cfg.size)
    with ctx.rep.step(
        f"{ds.name}: security — leakage of one share, eq. 20 table, two-datacenter SR-RSS attack"
    ):
        m = measure_security(
            ds.rgba,
            camera=cam,
            max_voxels=cfg.security_voxels,
            permutations=cfg.security_permutations,
        )
    out["numbers"] = m.numbers
    out["summary"] = m.numbers.get("summary", {})
    out["view"] = ds.view_text(cfg.size)
    with ctx.rep.step(
        f"{ds.name}: security — brute-force checks, opacity view, attack images",
        total=2 + len(m.attack_guess),
    ) as tick:
        out["checks"] = brute_force_checks()
        tick()
        # what one datacenter sees: the opacity of its share image, in every scheme
        ops = {s: ctx.share_images[s][0].opacity for s in SCHEMES if s in ctx.share_images}
        first = next(iter(ops.values()))
        plain = ds.plain(cam)
        plain_op = np.clip(np.floor(plain.alpha * 255.0 + 0.5), 0, 255).astype(np.uint8)
        out["opacity_images_identical"] = bool(all(np.array_equal(o, first) for o in ops.values()))
        out["opacity_equals_plain"] = bool(np.array_equal(first, plain_op))
        ctx.images["security/opacity"] = np.repeat(first[..., None], 3, axis=-1)
        ctx.images["security/plain"] = over_background(plain.rgb, plain.alpha, "black")
        tick()
        for key, guess in m.attack_guess.items():
            vol = RGBAVolume(
                np.ascontiguousarray(guess), ds.rgba.alpha, ds.rgba.spacing, ds.rgba.origin
            )
            img = render(vol, cam, prepared=ds.prepared)
            ctx.images[f"security/attack/{key}"] = over_background(img.rgb, img.alpha, "black")
            tick()


def figures(ctx: Context) -> None:
    sec = ctx.section("security")
    if "numbers" not in sec:
        return
    att = sec["numbers"].get("rss_attack", {})
    row1 = [
        Panel(ctx.images["security/plain"], "secret image (plain)", "what the client sees"),
        Panel(
            ctx.images["security/opacity"],
            "opacity image of any share image",
            "identical in SR-MPVR, SR-MSSS, SR-RSS"
            if sec["opacity_images_identical"]
            else "DIFFERS between schemes",
        ),
    ]
    row2 = []
    for key in att:
        a = att[key]["coherent"]
        row2.append(
            Panel(
                ctx.images[f"security/attack/{key}"],
                f"SR-RSS datacenters {key.replace(',', ' + ')} collude",
                f"guessed colours rendered: {pct(a['exact'], 1)} of voxels exact,\n"
                f"{pct(a['within'].get('10', 0.0), 1)} within ±10",
            )
        )
    ctx.figures["security"] = picture_grid(
        ctx.figure_path("fig6_security.png"),
        [row1, row2],
        row_labels=["one datacenter", "two datacenters"],
        title=f"{sec['dataset']}: what the datacenters see",
        dpi=ctx.config.dpi,
    )


def _leak_table(num: dict) -> str:
    rows = []
    for s in SCHEMES:
        for x, chans in num["leakage"].get(s, {}).items():

            def fmt(key, scale=1.0, digits=4, chans=chans):
                return " / ".join(f"{scale * c[key]:.{digits}f}" for c in chans)

            above = " / ".join(f"{c['mi_bits'] - c['baseline_bits']:+.4f}" for c in chans)
            z = " / ".join(f"{c['z']:.1f}" for c in chans)
            res = ""
            if "mi_residue_bits" in chans[0]:
                res = " / ".join(
                    f"{c['mi_residue_bits'] - c['residue_baseline_bits']:.3f}" for c in chans
                )
            rows.append(
                [
                    NAMES[s],
                    x,
                    above,
                    z,
                    res or "—",
                    fmt("exact_bits", digits=3),
                    fmt("guess_success", 100, 2),
                    fmt("prior_success", 100, 2),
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


def _t_table(num: dict) -> str:
    by: dict = {}
    for g in num.get("t_table", []):
        by.setdefault((g["k"], tuple(g["coef_range"])), {})[g["x"]] = g
    xs = sorted({g["x"] for g in num.get("t_table", [])})
    rows = []
    for (k, rng), per in by.items():
        cells = []
        for x in xs:
            g = per.get(x)
            cells.append(
                "—"
                if g is None
                else f"T {g['t_min']:,}–{g['t_max']:,}; {g['candidates_min']}–"
                f"{g['candidates_max']} colours; {100 * g['bayes_success']:.2f} %"
            )
        claim = all(per[x]["t_min"] > 256 for x in per)
        rows.append([k, f"[{rng[0]}, {rng[1]}]", *cells, "yes" if claim else "no"])
    return table(
        ["k", "a_i range", *(f"x = {x}" for x in xs), "T > 256 for every share"],
        rows,
        align="rl" + "l" * len(xs) + "c",
    )


def _attack_table(num: dict) -> str:
    rows = []
    mode_text = {
        "blind": "blind",
        "coherent": "equal-E coherence",
        "palette": "coherence + colour palette known (upper bound)",
    }
    for key, modes in num.get("rss_attack", {}).items():
        for mode, a in modes.items():
            w = a["within"]
            rows.append(
                [
                    key.replace(",", " + "),
                    mode_text.get(mode, mode),
                    f"{a['voxels']:,}",
                    pct(a["exact"], 1),
                    pct(w.get("1", 0.0), 1),
                    pct(w.get("5", 0.0), 1),
                    pct(w.get("10", 0.0), 1),
                    pct(a["certain"], 1),
                    f"{a['median_candidates']:g}",
                    f"{a['mean_log2_candidates']:.1f}",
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


def write(ctx: Context) -> str:
    sec = ctx.section("security")
    head = ["## 6. Security (paper 7.1)", ""]
    if "numbers" not in sec:
        return "\n".join(head + ["Not measured in this run.", ""])
    num = sec["numbers"]
    chk = sec["checks"]
    uni = "; ".join(
        f"share {x}: χ² = {u['stat']:.1f}, p = {u['p']:.3g}" for x, u in num["uniformity"].items()
    )
    rss_whole = ", ".join(
        f"share {x}: {v:.3f} bit" for x, v in num["rss_whole_colour_exact_bits"].items()
    )
    op = num["opacity"]
    lines = head + [
        f"Measured on {sec['dataset']} with each scheme's default parameters "
        "(`sharecast.eval.security.measure_security`): fresh share volumes from the CSPRNG; "
        f"leakage over {num['measured_voxels']:,} voxels drawn at random among those with "
        f"opacity > 0 (of {num['voxels']:,}), share values in {num['bins']} quantile bins, "
        f"{num['permutations']} permutations for the baseline (the same estimate on pairs with "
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
        _leak_table(num),
        "",
        "### 6.3 The guessing count T of eq. 20 (SR-MSSS)",
        "",
        "Per (k, coefficient range, share number x): the paper's T at the smallest and largest "
        "reachable share, the number of colours actually consistent with a share and the "
        "public range (every share reveals C mod x), and the probability that the best guess "
        "from one share is right for a uniform colour (1/256 = 0.39 % without it). The paper "
        "claims T > 256 for a_i > 256 and x < 5; T counts coefficient tuples, not colours, so "
        "a large T does not mean a hard guess (`sharecast.eval.guessing`).",
        "",
        _t_table(num),
        "",
        f"Checked here by brute force: eq. 20 in closed form against the printed sum and an "
        f"enumeration of all (a_1, …, a_(k−1)) for every share below {chk['eq20_shares_below']}, "
        f"k = 2, 3, x = 1..5 ({chk['eq20_cases']} cases, "
        f"{len(chk['eq20_mismatches'])} mismatches); the candidates and guess success against "
        f"a full enumeration of (C, a_1, …) in {chk['guess_cases']} small cases "
        f"(k, range, max colour = {', '.join(str(tuple(c)) for c in chk['guess_setups'])}; "
        f"{len(chk['guess_mismatches'])} mismatches).",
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
        _attack_table(num),
        "",
        "### 6.5 What one datacenter sees of the shape",
        "",
        f"Opacity is copied into every share (paper section 6): a single datacenter holds the "
        f"whole opacity volume — {pct(op['nonzero_fraction'], 1)} of the voxels non-zero, "
        f"{pct(op['opaque_fraction'], 1)} at least 0.5 — and renders the exact opacity image "
        f"of every view. The opacity images of the three schemes' share images at "
        f"{sec['view']} are {'identical' if sec['opacity_images_identical'] else 'NOT identical'}"
        f" and {'equal' if sec['opacity_equals_plain'] else 'NOT equal'} to round(255·A) of "
        "the plain render: the shape is public in every scheme, only the colour is hidden.",
        "",
    ]
    if "security" in ctx.figures:
        lines += [
            figure(
                ctx.figures["security"],
                ctx.out,
                "Top: the plain image and the opacity image every datacenter "
                "computes (the shape). Bottom: the colours two colluding SR-RSS "
                "datacenters guess (equal-E coherence), rendered with the public "
                "opacity.",
                number="Figure 6",
            ),
            "",
        ]
    return "\n".join(lines)
