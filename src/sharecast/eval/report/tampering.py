"""Section 3 — tampering (paper Fig. 9): one, two and all share images altered, and none;
the paper's k-subset comparison beside sharecast's verified recovery from all n."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...schemes import NAMES, SCHEMES
from ..results import Results
from . import prose
from .figures import Figures
from .markdown import figure, table
from .panels import Panel, picture_grid

CASE_TEXT = {
    "none": "no share tampered",
    "one": "share 1 tampered",
    "two": "shares 1 and 2 tampered",
    "all": "all shares shifted consistently",
}


def figures(r: Results, images: Mapping[str, np.ndarray], out: Path) -> Figures:
    t = r.tampering
    figs: Figures = {}
    if t is None:
        return figs
    for s, cases in t.schemes.items():
        top, bottom = [], []
        for case, d in cases.items():
            sub = ", ".join(str(x) for x in d.first_subset)
            det = "subsets disagree" if d.detected_by_subsets else "subsets agree"
            top.append(
                Panel(
                    images[f"tamper/{s}/{case}/subset"],
                    CASE_TEXT[case],
                    f"shares {{{sub}}}; {d.distinct_images} distinct images\n"
                    f"from {d.subsets} subsets: {det}",
                )
            )
            bottom.append(
                Panel(
                    images[f"tamper/{s}/{case}/sharecast"],
                    CASE_TEXT[case],
                    f"{d.sharecast.verdict}; max error {d.sharecast_quality.max_error} vs plain",
                )
            )
        n = next(iter(cases.values())).subsets
        figs[f"tamper/{s}"] = picture_grid(
            out / f"fig3_tamper_{s}.png",
            [top, bottom],
            row_labels=["paper: compare k-subsets", "sharecast: recover(all n)"],
            title=f"{NAMES[s]} on {t.dataset}: tampered share images ({n} k-subsets)",
            dpi=r.config.dpi,
        )
    return figs


def write(r: Results, figs: Figures, out: Path) -> str:
    t = r.tampering
    if t is None:
        return "## 3. Tampering (paper Fig. 9)\n\nNot measured.\n"
    r0, r1, c0, c1 = t.region
    lines = [
        "## 3. Tampering (paper Fig. 9)",
        "",
        f"On {t.dataset}, {t.view}. *Tampered* = the share values in the central "
        f"rectangle (rows {r0}–{r1 - 1}, columns {c0}–{c1 - 1}) replaced by uniformly random "
        "values of the share's range (`sharecast.eval.tamper.randomize`). *All shifted* = every "
        f"datacenter adds the shares of the colour offset round(δ·A) inside the rectangle, "
        f"δ = {t.delta} and A the public pixel opacity (a tint that follows the "
        "tissue), with no random part (the homomorphic attack of paper 7.1.2, "
        "`consistent_shift`). The paper's client recovers from every k-subset "
        "and compares the images; sharecast's client calls `recover(all n, verify=True)` "
        "(SR-MPVR: Reed–Solomon decoding, corrects ⌊(n−k)/2⌋ = 1 wrong share per value and "
        "names it; SR-MSSS: residual checks, names a single wrong share with n ≥ k + 2; "
        "SR-RSS (3, 4, 5): one spare share, detects only). Max error = max |recovered − "
        "plain| over all pixels and channels.",
        "",
    ]
    note = prose.subset_false_alarms(t)
    if note:
        lines += [note, ""]
    rows = []
    for s, cases in t.schemes.items():
        for case, d in cases.items():
            rows.append(
                [
                    NAMES[s],
                    CASE_TEXT[case],
                    f"{d.distinct_images} of {d.subsets}",
                    "yes" if d.detected_by_subsets else "no",
                    d.first_subset_quality.max_error,
                    d.sharecast.verdict,
                    d.sharecast_quality.max_error,
                ]
            )
    lines += [
        table(
            [
                "scheme",
                "case",
                "distinct images over k-subsets",
                "subsets disagree",
                "max error, shares {1..k}",
                "sharecast verdict (all n)",
                "sharecast max error",
            ],
            rows,
            align="lllcrlr",
        ),
        "",
    ]
    for i, s in enumerate(s for s in SCHEMES if f"tamper/{s}" in figs):
        lines += [
            figure(
                figs[f"tamper/{s}"],
                out,
                f"{NAMES[s]}: top row, the image the paper's client recovers from the "
                "first k shares, with the number of distinct images over all "
                "k-subsets; bottom row, sharecast's verified recovery from all n and "
                "its verdict.",
                number=f"Figure 3{'abc'[i]}",
            ),
            "",
        ]
    return "\n".join(lines)
