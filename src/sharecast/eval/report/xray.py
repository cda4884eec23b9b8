"""Section 8 — the fully hidden mode (secret-shared X-ray ray sums) on the CT head and the
bonsai: pictures, error against the proven bound, uniformity of one share, bits per pixel,
render time against the plain ray sum and the SR-MPVR share render."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..results import Results
from ..xray import xray_figure, xray_table
from . import prose
from .figures import Figures
from .markdown import figure


def figures(r: Results, images: Mapping[str, np.ndarray], out: Path) -> Figures:
    if not r.xray:
        return {}
    return {"xray": xray_figure(r.xray, out / "fig8_xray.png", dpi=r.config.dpi)}


def write(r: Results, figs: Figures, out: Path) -> str:
    lines = ["## 8. Fully hidden mode: secret-shared X-ray (ray sums)", ""]
    if not r.xray:
        why = r.xray_missing or "not configured"
        lines += [f"Not measured: {why}.", ""]
        return "\n".join(lines)
    lines += [
        "The `xray` scheme shares the attenuation μ itself and returns ray sums ∫μ ds: no "
        "public opacity, so a datacenter sees only uniform noise. Each data set is shared "
        "once, one view rendered from every share and recovered from k; the error is against "
        "the plain float ray sum, the bound is the one the scheme proves for this view; χ² "
        "over 64 bins of one share volume; bits per pixel from the encoded bytes of the k "
        "share images a client needs; render times are medians of alternating runs "
        f"({r.config.xray_runs} each).",
        "",
    ]
    lines += [prose.xray_verdict(m) for m in r.xray]
    lines += ["", xray_table(r.xray), ""]
    if r.xray_missing:
        lines += [f"Not measured: {r.xray_missing}.", ""]
    if "xray" in figs:
        cap = (
            "Per data set: the plain ray sum, one share image (uniform noise over the box's "
            "projection), the recovered ray sum, its transmission exp(−∫μ ds) and |error|."
        )
        lines += [figure(figs["xray"], out, cap, number="Figure 8"), ""]
    return "\n".join(lines)
