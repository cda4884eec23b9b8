"""Section 1 — the data sets (paper Table 1): dims, bits per voxel, size, beside the paper's."""

from __future__ import annotations

from ..datasets import format_bytes
from ..paper import TABLE1, THEOREM1_SAMPLES
from ..results import Results
from .markdown import table


def write(r: Results) -> str:
    rows = []
    notes = []
    head = r.datasets.get(r.head)
    for d in r.datasets.values():
        paper = TABLE1[d.name]
        if d.fallback:
            notes.append(f"* **{d.paper_name}**: the Shepp–Logan phantom stands in ({d.fallback}).")
        rows.append(
            [
                d.paper_name,
                f"{'×'.join(str(v) for v in paper.dims)}, {paper.bits} bit, {paper.size}",
                d.label,
                "×".join(str(v) for v in d.dims),
                d.bits_per_voxel,
                format_bytes(d.bytes),
                " ".join(f"{s:g}" for s in d.spacing),
                f"{d.value_range[0]:g}–{d.value_range[1]:g}",
                d.preset,
                f"{100 * d.opaque_voxels:.1f} %",
                d.max_samples_per_ray,
            ]
        )
    t = table(
        [
            "paper",
            "paper: dims, bits, size",
            "here",
            "dims (x×y×z)",
            "bits/voxel",
            "size",
            "spacing",
            "values",
            "classification",
            "voxels with opacity > 0",
            "samples per ray ≤",
        ],
        rows,
        align="llllrrlllrr",
    )
    lines = [
        "## 1. Data sets (paper Table 1)",
        "",
        "The paper's four volumes and what stands for each here (files in `../shared/data`, "
        "read by `sharecast.volume.load_volume`; size = dims × bytes per voxel as stored; "
        "classification = the transfer function of `sharecast.classify.classify`, Phong-shaded "
        "with the default light). The paper's *Foot* is not available: bonsai has its size "
        "(256³, 8 bit). The UNC CT head stands for *Head* (113 slices of 16 bit, values "
        "0–3272, against the paper's 124 slices of 8 bit). *Samples per ray* bounds the rays "
        "of any view at the default step (the smallest spacing): ⌊diagonal / step⌋ + 1, "
        f"against Theorem 1's {THEOREM1_SAMPLES} for d = 4, f = 6"
        + (f" (the head: {head.max_samples_per_ray})" if head else "")
        + ".",
        "",
        t,
        "",
    ]
    if notes:
        lines += [
            "**Fallbacks** (numbers for these rows are the phantom's, not the data set's):",
            "",
            *notes,
            "",
        ]
    return "\n".join(lines)
