"""Section 2 — pictures (paper Figs. 4–8) and the image quality at the default parameters."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...schemes import NAMES, SCHEMES
from ..results import PicturesOfDataset, Results
from .figures import Figures
from .markdown import figure, pct, psnr, table
from .panels import Panel, picture_grid

#: how each scheme's share image is shown (``sharecast.schemes.preview.share_preview``)
SHARE_NOTE = {
    "mpvr": "values as 255·C'/q",
    "msss": "values scaled to the maximum",
    "rss": "one channel, grey",
}


def _row(images: Mapping[str, np.ndarray], d: PicturesOfDataset, s: str) -> list[Panel]:
    sq = d.schemes[s]
    q = sq.from_k
    name = d.name
    return [
        Panel(images[f"plain/{name}"], "secret image R(V) (plain)", "conventional renderer"),
        Panel(images[f"share/{name}/{s}"], "share image of datacenter 1", SHARE_NOTE.get(s, "")),
        Panel(
            images[f"recovered/{name}/{s}"],
            f"recovered from shares 1..{sq.k}",
            f"PSNR {psnr(q)}, max error {q.max_error}",
        ),
        Panel(
            images[f"diff/{name}/{s}"],
            "|recovered − plain|",
            f"{q.differing_values} values differ; exact pixels {pct(q.exact_pixels)}",
            kind="diff",
        ),
    ]


def figures(r: Results, images: Mapping[str, np.ndarray], out: Path) -> Figures:
    figs: Figures = {}
    dpi = r.config.dpi
    head = r.pictures.get(r.head)
    if head is not None:
        figs["head_schemes"] = picture_grid(
            out / "fig2a_head_schemes.png",
            [_row(images, head, s) for s in SCHEMES],
            row_labels=[NAMES[s] for s in SCHEMES],
            title=f"{head.label}: the three schemes (paper Figs. 4–6)",
            dpi=dpi,
        )
    others = [d for name, d in r.pictures.items() if name != r.head]
    if others:
        figs["mpvr_datasets"] = picture_grid(
            out / "fig2b_mpvr_datasets.png",
            [_row(images, d, "mpvr") for d in others],
            row_labels=[d.label for d in others],
            title="SR-MPVR on the other data sets (paper Fig. 7)",
            dpi=dpi,
        )
    v = r.views
    if v is not None:
        azs = v.azimuths
        rows = [
            [Panel(images[f"views/plain/{a:g}"], f"azimuth {a:g}°", "plain") for a in azs],
            [
                Panel(images[f"views/share/{a:g}"], f"azimuth {a:g}°", "SR-MPVR share image 1")
                for a in azs
            ],
        ]
        figs["head_views"] = picture_grid(
            out / "fig2c_head_views.png",
            rows,
            row_labels=["plain (for reference)", "SR-MPVR share 1"],
            title=f"{v.dataset}: SR-MPVR share images from several viewpoints (paper Fig. 8)",
            panel_in=2.2,
            dpi=dpi,
        )
    return figs


def quality_table(r: Results) -> str:
    rows = []
    for d in r.pictures.values():
        for s in SCHEMES:
            sq = d.schemes[s]
            qk, qn = sq.from_k, sq.from_n
            rows.append(
                [
                    d.label,
                    NAMES[s],
                    psnr(qk),
                    qk.max_error,
                    pct(qk.exact_pixels),
                    psnr(qn),
                    qn.max_error,
                    "yes" if sq.verified else "NO",
                ]
            )
    return table(
        [
            "data set",
            "scheme",
            "PSNR, first k",
            "max error",
            "exact pixels",
            "PSNR, all n (verified)",
            "max error",
            "verified",
        ],
        rows,
        align="llrrrrrc",
    )


def write(r: Results, figs: Figures, out: Path) -> str:
    size = r.config.size
    lines = ["## 2. Pictures (paper Figs. 4–8) and image quality at the default parameters", ""]
    views = "; ".join(f"{d.label}: {d.view}" for d in r.pictures.values())
    lines += [
        f"Default parameters: SR-MPVR (3, 5), d = 4, f = 6; SR-MSSS (3, 5), float64 share "
        f"images; SR-RSS (3, 4, 5), g = 2. Images {size}×{size}, over black. Views — {views}. "
        "PSNR over all pixels and channels (∞ exactly when the images are identical); exact "
        "pixels = pixels whose three channels equal the plain render, over the pixels the "
        "rays hit; max error in levels of 255. *First k* = shares 1..k without verification; "
        "*all n* = every share, verified (the colour still comes from k of them; the others "
        "are checked against it, and a share found wrong is left out where it can be named).",
        "",
        quality_table(r),
        "",
    ]
    numbered = [
        (
            "head_schemes",
            "Figure 2a",
            "On the head, for each scheme: the plain image, "
            "the share image datacenter 1 returns (no colour information: SR-MPVR is "
            "uniform noise wherever a ray hit the volume, SR-MSSS and SR-RSS show the "
            "shape but not the colours), the image recovered from the first k shares and "
            "the difference to the plain image.",
        ),
        ("mpvr_datasets", "Figure 2b", "SR-MPVR on the other data sets, same layout."),
        (
            "head_views",
            "Figure 2c",
            "SR-MPVR share image 1 of the head from several "
            "azimuths (plain images above for orientation): the shape, which is public, "
            "is the only thing a share image shows.",
        ),
    ]
    for key, num, cap in numbered:
        if key in figs:
            lines += [figure(figs[key], out, cap, number=num), ""]
    return "\n".join(lines)
