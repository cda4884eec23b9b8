"""The headline table (top of the report) and section 7 — the paper's Table 2, measured,
with a paragraph on every place where a measurement disagrees with the paper
(:func:`sharecast.eval.report.prose.disagreements`)."""

from __future__ import annotations

from collections.abc import Callable

from ...schemes import NAMES, SCHEMES
from ..paper import OVERHEAD as PAPER_OVERHEAD
from ..paper import RECOVER_MS, TABLE2
from ..results import Results
from . import prose
from .markdown import ms, pct, psnr, ratio, table, times

DEFAULTS_TEXT = (
    "Default parameters: SR-MPVR (3, 5), d = 4, f = 6; SR-MSSS (3, 5), float64 share "
    "images; SR-RSS (3, 4, 5), g = 2."
)


def headline(r: Results) -> str:
    cost = r.cost
    rec = cost.recovery
    byt = cost.bytes
    qual = r.pictures.get(r.head)
    rend = cost.render.get(r.head) or next(iter(cost.render.values()), None)
    summary = r.security.numbers.summary if r.security else {}
    rows: list[list[str]] = []

    def row(label: str, fn: Callable[[str], str]) -> None:
        rows.append([label] + [fn(s) for s in SCHEMES])

    if rec is not None:
        row(
            f"recovery of {rec.size[0]}×{rec.size[1]} from k shares (median)",
            lambda s: ms(rec.schemes[s].from_k.median_ms),
        )
        row("  paper (Core 2 Quad)", lambda s: ms(RECOVER_MS[s]))
        row(
            "recovery, verified from all n (median)",
            lambda s: ms(rec.schemes[s].verified_n.median_ms),
        )
    if byt is not None:
        row(
            "bytes per frame (k share images, measured)",
            lambda s: (
                f"{byt.schemes[s].fast.total_bytes:,} B "
                f"({byt.schemes[s].fast.bits_per_pixel:.1f} bits/pixel)"
            ),
        )
        row(
            "data overhead (bits − 32) / 32, measured",
            lambda s: times(byt.schemes[s].fast.overhead),
        )
        row("  paper", lambda s: f"≈ {PAPER_OVERHEAD[s]:g}×")
    if qual is not None:
        row("PSNR at the default parameters (first k)", lambda s: psnr(qual.schemes[s].from_k))
        row(
            "  max error / exact pixels",
            lambda s: (
                f"{qual.schemes[s].from_k.max_error} / {pct(qual.schemes[s].from_k.exact_pixels)}"
            ),
        )
    if len(r.pictures) > 1:
        row(
            f"  lowest PSNR over the {len(r.pictures)} data sets",
            lambda s: prose.psnr_text(prose.lowest_psnr(r, s)),
        )
    if rend is not None:
        row("datacenter render ÷ plain renderer", lambda s: ratio(rend.timings[s].ratio))
        vtk = rend.vtk
        if vtk is not None:
            row("datacenter render ÷ VTK CPU ray caster", lambda s: ratio(vtk.ratio[s]))
        else:
            missing = rend.vtk_missing or "VTK not installed"
            row("datacenter render ÷ VTK CPU ray caster", lambda s: missing)
    if summary:
        row("one share's leakage (section 6)", lambda s: summary.get(s, "—"))
    where = []
    if qual is not None:
        where.append(f"images and quality: {qual.label}, {qual.view}")
    if rend is not None:
        where.append(f"render times: {rend.label}, {rend.how}, {rend.threads} threads")
    if rec is not None:
        where.append(f"recovery: {rec.how}")
    lines = [
        "## Headline",
        "",
        f"{DEFAULTS_TEXT} Measured on this machine in this run; " + "; ".join(where) + ".",
        "",
        table(["", *(NAMES[s] for s in SCHEMES)], rows, align="lrrr"),
        "",
    ]
    return "\n".join(lines)


def _measured(r: Results, key: str, s: str) -> str:
    """Table 2's measured cell of row ``key`` for scheme ``s``."""
    cost = r.cost
    if key == "security":
        return r.security.numbers.summary.get(s, "see section 6") if r.security else "see section 6"
    if key == "overhead":
        if cost.bytes is None or s not in cost.bytes.schemes:
            return "—"
        f = cost.bytes.schemes[s].fast
        return f"{times(f.overhead)} (b = {f.b})"
    if key == "cost":
        parts = []
        if cost.recovery is not None and s in cost.recovery.schemes:
            parts.append(f"recovery {ms(cost.recovery.schemes[s].from_k.median_ms)}")
        for rt in cost.render.values():
            parts.append(f"render {ratio(rt.timings[s].ratio)} plain ({rt.label.split(' (')[0]})")
        return ", ".join(parts) or "—"
    return prose.worst_quality(r, s)


def write(r: Results) -> str:
    rows = []
    for key, label in (
        ("security", "Security"),
        ("overhead", "Data overhead"),
        ("cost", "Computation cost"),
        ("quality", "Image quality"),
    ):
        rows.append([f"{label} (paper)", *(TABLE2[key][s] for s in SCHEMES)])
        rows.append([f"{label} (measured)", *(_measured(r, key, s) for s in SCHEMES)])
    lines = [
        "## 7. Table 2, measured",
        "",
        "The paper's qualitative rows beside sharecast's measured figures (sections 2–6 "
        "say how each was measured).",
        "",
        table(["", *(NAMES[s] for s in SCHEMES)], rows, align="llll"),
        "",
        "### Where the measurements disagree with the paper",
        "",
    ]
    lines += [f"* {p}" for p in prose.disagreements(r)]
    lines.append("")
    return "\n".join(lines)
