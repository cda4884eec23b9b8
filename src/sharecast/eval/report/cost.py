"""Section 5 — cost (paper 7.2.1, 7.2.2): tables and the cost figure."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...schemes import NAMES, SCHEMES
from ..datasets import format_bytes
from ..overhead import formula_bits, overhead
from ..paper import OVERHEAD as PAPER_OVERHEAD
from ..paper import RECOVER_MACHINE, RECOVER_MS
from ..paper import B as PAPER_B
from ..results import FrameBytesOfView, RecoveryTiming, RenderTiming, Results
from . import prose
from .figures import BarPanel, Figures, cost_figure
from .markdown import figure, ms, ratio, seconds, table, times

#: how the report names the candidates of the render timing that are not schemes
RENDERER_LABEL = {
    "plain": "sharecast plain renderer R(V)",
    "vtk": "VTK vtkFixedPointVolumeRayCastMapper",
}


def figures(r: Results, images: Mapping[str, np.ndarray], out: Path) -> Figures:
    cost = r.cost
    panels = []
    rec = cost.recovery
    if rec is not None:
        panels.append(
            BarPanel(
                groups=[NAMES[s] for s in rec.schemes],
                series={
                    "sharecast, from k shares": [d.from_k.median_ms for d in rec.schemes.values()],
                    "sharecast, verified from n": [
                        d.verified_n.median_ms for d in rec.schemes.values()
                    ],
                    "paper (Core 2 Quad), from k": [RECOVER_MS[s] for s in rec.schemes],
                },
                ylabel="recovery time per frame (ms, log scale)",
                log=True,
                title=f"Recovery of a {rec.size[0]}×{rec.size[1]} image",
                fmt="{:.3g}",
            )
        )
    rend = cost.render
    if rend:
        names = ["plain", *SCHEMES] + (["vtk"] if any(t.vtk for t in rend.values()) else [])
        label = {"plain": "sharecast plain", "vtk": "VTK fixed-point", **NAMES}
        panels.append(
            BarPanel(
                groups=[t.short for t in rend.values()],
                series={
                    label[nm]: [
                        t.timings[nm].median_ms if nm in t.timings else None for t in rend.values()
                    ]
                    for nm in names
                },
                ylabel="render time per frame (ms)",
                title=f"Datacenter render, {r.config.size}² (one share)",
            )
        )
    cre = cost.creation
    if cre:
        panels.append(
            BarPanel(
                groups=[c.short for c in cre.values()],
                series={
                    NAMES[s]: [c.schemes[s].timing.median for c in cre.values()] for s in SCHEMES
                },
                ylabel="share creation, all n shares (s, log scale)",
                log=True,
                title="Owner: share creation per data set",
                fmt="{:.3g}",
            )
        )
    if not panels:
        return {}
    return {"cost": cost_figure(out / "fig5_cost.png", panels, dpi=r.config.dpi)}


def _recovery(rec: RecoveryTiming | None) -> list[str]:
    if rec is None:
        return []
    rows = []
    for s, d in rec.schemes.items():
        fk, fn = d.from_k, d.verified_n
        rows.append(
            [
                NAMES[s],
                f"{d.k} (shares 1..{d.k})",
                ms(fk.median_ms),
                f"{ms(fk.p10_ms)} – {ms(fk.p90_ms)}",
                ms(RECOVER_MS[s]),
                ratio(fk.median_ms / RECOVER_MS[s]),
                ms(fn.median_ms),
                d.n,
            ]
        )
    w, h = rec.size
    return [
        "### 5.1 Recovery time (paper 7.2.1)",
        "",
        f"`sharecast.schemes.recover` of the {w}×{h} image of {rec.label} ({rec.view}) "
        f"from the first k share images without verification (what the paper timed), and "
        f"from all n with verification; {rec.how}, one process, numpy and the compiled "
        f"engine on this machine. The paper's figures are from a {RECOVER_MACHINE}."
        + prose.noisy_timing_note(
            [t for d in rec.schemes.values() for t in (d.from_k, d.verified_n)]
        ),
        "",
        table(
            [
                "scheme",
                "k",
                "from k: median",
                "p10 – p90",
                "paper",
                "ours / paper",
                "verified from all n: median",
                "n",
            ],
            rows,
            align="llrrrrrr",
        ),
        "",
    ]


def _bytes(b: FrameBytesOfView | None) -> list[str]:
    if b is None:
        return []
    rows = []
    for s, d in b.schemes.items():
        f, v = d.fast, d.verify
        paper_bits = formula_bits(f.channels, PAPER_B[s], f.k)
        rows.append(
            [
                NAMES[s],
                f.b,
                f"{f.total_bytes:,}",
                f"{f.bits_per_pixel:.2f}",
                f"{f.formula_bits}",
                f"{f.extra_bytes:.0f}",
                times(f.overhead),
                f"{paper_bits} (b = {PAPER_B[s]})",
                times(overhead(paper_bits)),
                f"≈ {PAPER_OVERHEAD[s]:g}×",
                f"{v.total_bytes:,}",
                times(v.overhead),
            ]
        )
    w, h = b.size
    return [
        "### 5.2 Bytes per frame and data overhead (paper 7.2.2)",
        "",
        f"Measured: the share images of one {w}×{h} frame of {b.label} encoded in the wire "
        "format (`sharecast.schemes.files.encode_image`, the bytes the network sends), the "
        "opacity (8 bits) in one of them. Bits per pixel = 8·bytes / pixels, headers and "
        "digests included (*extra bytes* beyond the formula). Overhead = (bits − 32) / 32, "
        "the paper's definition (conventional rendering sends 32-bit RGBA). *Verify mode* = "
        "all n share images, each with its opacity (to compare them).",
        "",
        table(
            [
                "scheme",
                "b (bits)",
                "bytes, k images",
                "bits / pixel",
                "formula 3bk+8 / 4b+8",
                "extra bytes",
                "overhead",
                "paper bits / pixel",
                "paper's formula overhead",
                "paper says",
                "bytes, verify mode (n)",
                "overhead, verify",
            ],
            rows,
            align="lrrrrrrrrrrr",
        ),
        "",
    ]


def _creation(r: Results) -> list[str]:
    cre = r.cost.creation
    if not cre:
        return []
    rows = []
    how = ""
    brick = 32
    for c in cre.values():
        how = c.how
        for s, d in c.schemes.items():
            t = d.timing
            brick = d.sparse_brick or brick
            rows.append(
                [
                    c.label,
                    f"{c.voxels:,}",
                    NAMES[s],
                    seconds(t.median),
                    f"{1e6 * t.median / c.voxels:.2f} µs",
                    format_bytes(d.share_volume_bytes),
                    f"{d.bytes_per_voxel:.2f}",
                    format_bytes(d.n * d.share_volume_bytes),
                    "–" if d.sparse_bytes is None else format_bytes(d.sparse_bytes),
                    "–" if (b := d.bytes_per_nonzero_voxel) is None else f"{b:.2f}",
                ]
            )
    return [
        "### 5.3 Share creation (owner, offline)",
        "",
        f"`sharecast.schemes.share_volume` (all n = 5 shares, CSPRNG coefficients from "
        f"`os.urandom`) per data set; {how}. Share volume bytes = one datacenter's share "
        "volume in the wire format (`encode_volume`: values packed at their bit width, "
        "opacity as float32 unless every opacity is k/255). Sparse share file = what "
        f"`sharecast share` writes for one datacenter (streamed, {brick}³ bricks, only the "
        "bricks within one voxel of an opacity > 0, 8-bit opacity), and its bytes per "
        "voxel with opacity > 0 (public): what a datacenter stores and receives per "
        "non-empty voxel.",
        "",
        table(
            [
                "data set",
                "voxels",
                "scheme",
                "creation, all n (median)",
                "per voxel",
                "one share volume",
                "bytes / voxel",
                "all n share volumes",
                "sparse share file",
                "bytes / voxel with opacity > 0",
            ],
            rows,
            align="lrlrrrrrrr",
        ),
        "",
    ]


def _render_one(rt: RenderTiming) -> list[str]:
    rows = []
    for nm in ["plain", *SCHEMES, "vtk"]:
        if nm not in rt.timings:
            continue
        t = rt.timings[nm]
        rows.append(
            [
                RENDERER_LABEL.get(nm, NAMES.get(nm, nm)),
                ms(t.median_ms),
                f"{ms(t.p10_ms)} – {ms(t.p90_ms)}",
                ratio(t.ratio),
                ratio(rt.vtk.ratio[nm]) if rt.vtk else "—",
            ]
        )
    return [
        f"{rt.label}, {rt.view}; one share volume per scheme rendered by "
        f"`render_share` (SR-MPVR fixed point mod q, SR-MSSS three float channels, "
        f"SR-RSS one float channel), {rt.how}, {rt.threads} engine threads (VTK "
        f"the same).{prose.vtk_note(rt)}{prose.noisy_timing_note(rt.timings.values())}",
        "",
        table(["renderer", "median", "p10 – p90", "÷ plain", "÷ VTK"], rows, align="lrrrr"),
        "",
    ]


def write(r: Results, figs: Figures, out: Path) -> str:
    lines = ["## 5. Cost (paper 7.2.1, 7.2.2)", ""]
    lines += _recovery(r.cost.recovery) + _bytes(r.cost.bytes) + _creation(r)
    if r.cost.render:
        lines += ["### 5.4 Datacenter render time", ""]
        for rt in r.cost.render.values():
            lines += _render_one(rt)
    if "cost" in figs:
        lines += [
            figure(
                figs["cost"],
                out,
                "Left: recovery time per frame, sharecast and the paper. Middle: "
                "datacenter render time of one share image per scheme beside the "
                "plain renderer and VTK. Right: share creation time (all n shares) "
                "per data set.",
                number="Figure 5",
            ),
            "",
        ]
    return "\n".join(lines)
