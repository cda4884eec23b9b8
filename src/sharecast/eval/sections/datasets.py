"""Section 1 — the data sets (paper Table 1): dims, bits per voxel, size, beside the paper's."""

from __future__ import annotations

from ...render import max_samples_per_ray
from ..context import Context
from ..datasets import Dataset, bits_per_voxel, format_bytes
from ..markdown import table


def measure(ctx: Context, ds: Dataset) -> None:
    vol, rgba = ds.volume, ds.rgba
    nz, ny, nx = vol.shape
    ctx.section("datasets")[ds.name] = {
        "label": ds.label,
        "paper_name": ds.spec.paper_name,
        "file": str(ds.path or ""),
        "fallback": ds.fallback,
        "dims": [nx, ny, nz],
        "dtype": str(vol.data.dtype),
        "bits_per_voxel": bits_per_voxel(vol),
        "bytes": int(vol.data.nbytes),
        "value_range": [float(vol.data.min()), float(vol.data.max())],
        "spacing": list(vol.spacing),
        "preset": ds.preset_name,
        "opaque_voxels": float((rgba.alpha > 0).mean()),
        "rgba_bytes": int(rgba.rgb.nbytes + rgba.alpha.nbytes),
        "paper_dims": list(ds.spec.paper_dims),
        "paper_bits": ds.spec.paper_bits,
        "paper_size": ds.spec.paper_size,
        "note": ds.spec.note,
        "step": ds.geometry.default_step(),
        "max_samples_per_ray": max_samples_per_ray(ds.geometry, ds.geometry.default_step()),
    }


def write(ctx: Context) -> str:
    rows = []
    notes = []
    head = ctx.section("datasets").get(ctx.head, {})
    for d in ctx.section("datasets").values():
        dims = "×".join(str(v) for v in d["dims"])
        pdims = "×".join(str(v) for v in d["paper_dims"])
        here = d["label"]
        if d["fallback"]:
            notes.append(
                f"* **{d['paper_name']}**: the Shepp–Logan phantom stands in ({d['fallback']})."
            )
        rows.append(
            [
                d["paper_name"],
                f"{pdims}, {d['paper_bits']} bit, {d['paper_size']}",
                here,
                dims,
                d["bits_per_voxel"],
                format_bytes(d["bytes"]),
                " ".join(f"{s:g}" for s in d["spacing"]),
                f"{d['value_range'][0]:g}–{d['value_range'][1]:g}",
                d["preset"],
                f"{100 * d['opaque_voxels']:.1f} %",
                d["max_samples_per_ray"],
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
        "against Theorem 1's 7000 for d = 4, f = 6"
        + (f" (the head: {head['max_samples_per_ray']})" if head else "")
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
