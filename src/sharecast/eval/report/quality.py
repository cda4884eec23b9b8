"""Section 4 — quality against overhead (paper Fig. 10) on every data set."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..results import QualitySweep, Results
from .figures import Figures, quality_overhead
from .markdown import figure, psnr, table, times


def figures(r: Results, images: Mapping[str, np.ndarray], out: Path) -> Figures:
    if not r.quality:
        return {}
    path = quality_overhead(
        out / "fig4_quality_overhead.png",
        {d.label: d for d in r.quality.values()},
        dpi=r.config.dpi,
    )
    return {"quality": path}


def _mpvr_table(d: QualitySweep) -> str:
    rows = []
    for p in d.mpvr_best:
        tried = [q for q in d.mpvr if abs(q.overhead - p.overhead) < 1e-9 and q.label != p.label]
        rows.append(
            [
                p.setting["d"] + p.setting["f"],
                p.frame.b,
                times(p.overhead),
                p.label,
                psnr(p.quality),
                p.quality.max_error,
                f"{100 * p.quality.exact_pixels:.2f} %",
                "yes" if p.theorem1 else "no",
                p.over_limit,
                ", ".join(f"{q.label}: {psnr(q.quality)}" for q in tried) or "—",
            ]
        )
    return table(
        [
            "SR-MPVR d + f",
            "b (bits)",
            "overhead",
            "best (d, f)",
            "PSNR",
            "max error",
            "exact pixels",
            "Theorem 1 covers the view",
            "values > (255+ε)·10^(d+f)",
            "other (d, f) at this overhead",
        ],
        rows,
        align="rrrlrrrcrl",
    )


def _other_table(d: QualitySweep) -> str:
    rows = []
    for name, pts in (("SR-RSS", d.rss), ("SR-MSSS", d.msss)):
        for p in pts:
            rows.append(
                [
                    name,
                    p.label,
                    p.frame.b,
                    times(p.overhead),
                    f"{psnr(p.quality)} / {p.quality.max_error}",
                    f"{100 * p.quality.exact_pixels:.2f} %",
                    f"{psnr(p.worst)} / {p.worst.max_error}",
                    f"{100 * p.worst.exact_pixels:.2f} %",
                ]
            )
    return table(
        [
            "scheme",
            "setting",
            "b (bits)",
            "overhead",
            "PSNR / max error, shares " + "{1..k}",
            "exact pixels",
            "PSNR / max error, worst k-subset",
            "exact pixels, worst",
        ],
        rows,
        align="llrrrrrr",
    )


def write(r: Results, figs: Figures, out: Path) -> str:
    cfg = r.config
    lines = [
        "## 4. Quality against overhead (paper Fig. 10)",
        "",
        f"Each data set at its main view, {cfg.sweep_size}×{cfg.sweep_size}. Overhead = "
        "(bits per pixel − 32) / 32 from the **measured** bytes of the k share images a client "
        "needs (the opacity in one of them), as the paper defines it. PSNR against the plain "
        "render (default τ = 5·10⁻⁷). SR-MPVR: every (d, f) with 1 ≤ d ≤ 6, 1 ≤ f ≤ 8 and d + f "
        "in the sweep; the curve is the best PSNR at each overhead (the paper's plot); the "
        "images are computed through (1, 1) sharing, which by the linearity of Shamir "
        "sharing mod q recovers the same image as any (k, n) — checked bit for bit against "
        "real (3, 5) shares below. SR-RSS: real (3, 4, 5) shares rendered and rounded at each "
        "g, recovered from shares {1, 2, 3, 4} (the paper's) and from every 4-subset (the "
        "worst shown too: the errata's amplification depends on the subset). SR-MSSS: real "
        "(3, 5) shares at float32 and float64, every 3-subset.",
        "",
    ]
    if "quality" in figs:
        lines += [
            figure(
                figs["quality"],
                out,
                "PSNR against data overhead per data set: SR-MPVR's best (d, f) at "
                "each overhead (labels d,f; grey: every pair), SR-RSS over g, SR-MSSS "
                "at float32 and float64.",
                number="Figure 4",
            ),
            "",
        ]
    for d in r.quality.values():
        checks = "; ".join(
            f"(d, f) = ({c.d}, {c.f}) with {c.shares} shares: "
            f"{'identical' if c.identical else 'DIFFERENT'}"
            for c in d.mpvr_checks
        )
        lines += [
            f"**{d.label}** — {d.view}",
            "",
            _mpvr_table(d),
            "",
            _other_table(d),
            "",
            f"Check of the (1, 1) shortcut — {checks}.",
            "",
        ]
    return "\n".join(lines)
