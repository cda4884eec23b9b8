"""Section 5 written out: tables and the cost figure from ``results["cost"]``."""

from __future__ import annotations

from ...schemes import NAMES, SCHEMES
from ..context import Context
from ..datasets import format_bytes
from ..figures import cost_figure
from ..markdown import figure, ms, ratio, seconds, table, times
from ..overhead import PAPER_B, PAPER_OVERHEAD, formula_bits, overhead


def figures(ctx: Context) -> None:
    cost = ctx.section("cost")
    panels = []
    rec = cost.get("recovery")
    if rec:
        panels.append(
            {
                "groups": [NAMES[s] for s in SCHEMES],
                "series": {
                    "sharecast, from k shares": [
                        rec["schemes"][s]["from_k"]["median_ms"] for s in SCHEMES
                    ],
                    "sharecast, verified from n": [
                        rec["schemes"][s]["verified_n"]["median_ms"] for s in SCHEMES
                    ],
                    "paper (Core 2 Quad), from k": [rec["schemes"][s]["paper_ms"] for s in SCHEMES],
                },
                "ylabel": "recovery time per frame (ms, log scale)",
                "log": True,
                "title": f"Recovery of a {rec['size'][0]}×{rec['size'][1]} image",
                "fmt": "{:.3g}",
            }
        )
    rend = cost.get("render", {})
    if rend:
        names = ["plain", *SCHEMES] + (["vtk"] if any(r.get("vtk") for r in rend.values()) else [])
        label = {"plain": "sharecast plain", "vtk": "VTK fixed-point", **NAMES}
        panels.append(
            {
                "groups": [r["short"] for r in rend.values()],
                "series": {
                    label[nm]: [
                        r["timings"][nm]["median_ms"] if nm in r["timings"] else None
                        for r in rend.values()
                    ]
                    for nm in names
                },
                "ylabel": "render time per frame (ms)",
                "title": f"Datacenter render, {ctx.config.size}² (one share)",
            }
        )
    cre = cost.get("creation", {})
    if cre:
        panels.append(
            {
                "groups": [c["short"] for c in cre.values()],
                "series": {
                    NAMES[s]: [
                        c["schemes"][s]["timing"]["median_ms"] / 1000.0 for c in cre.values()
                    ]
                    for s in SCHEMES
                },
                "ylabel": "share creation, all n shares (s, log scale)",
                "log": True,
                "title": "Owner: share creation per data set",
                "fmt": "{:.3g}",
            }
        )
    if panels:
        ctx.figures["cost"] = cost_figure(
            ctx.figure_path("fig5_cost.png"), panels, dpi=ctx.config.dpi
        )


def _recovery(ctx: Context) -> list[str]:
    rec = ctx.section("cost").get("recovery")
    if not rec:
        return []
    rows = []
    for s in SCHEMES:
        d = rec["schemes"][s]
        fk, fn = d["from_k"], d["verified_n"]
        rows.append(
            [
                NAMES[s],
                f"{d['k']} (shares 1..{d['k']})",
                ms(fk["median_ms"]),
                f"{ms(fk['p10_ms'])} – {ms(fk['p90_ms'])}",
                ms(d["paper_ms"]),
                ratio(fk["median_ms"] / d["paper_ms"]),
                ms(fn["median_ms"]),
                d["n"],
            ]
        )
    w, h = rec["size"]
    return [
        "### 5.1 Recovery time (paper 7.2.1)",
        "",
        f"`sharecast.schemes.recover` of the {w}×{h} image of {rec['label']} ({rec['view']}) "
        f"from the first k share images without verification (what the paper timed), and "
        f"from all n with verification; {rec['how']}, one process, numpy/numba on this "
        "machine. The paper's figures are from a Core 2 Quad 2.83 GHz.",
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


def _bytes(ctx: Context) -> list[str]:
    b = ctx.section("cost").get("bytes")
    if not b:
        return []
    rows = []
    for s in SCHEMES:
        d = b["schemes"][s]
        f, v = d["fast"], d["verify"]
        ch = 1 if s == "rss" else 3
        paper_bits = formula_bits(ch, PAPER_B[s], f["k"])
        rows.append(
            [
                NAMES[s],
                f["b"],
                f"{f['total_bytes']:,}",
                f"{f['bits_per_pixel']:.2f}",
                f"{f['formula_bits']}",
                f"{f['extra_bytes']:.0f}",
                times(f["overhead"]),
                f"{paper_bits} (b = {PAPER_B[s]})",
                times(overhead(paper_bits)),
                f"≈ {PAPER_OVERHEAD[s]:g}×",
                f"{v['total_bytes']:,}",
                times(v["overhead"]),
            ]
        )
    w, h = b["size"]
    return [
        "### 5.2 Bytes per frame and data overhead (paper 7.2.2)",
        "",
        f"Measured: the share images of one {w}×{h} frame of {b['label']} encoded in the wire "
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


def _creation(ctx: Context) -> list[str]:
    cre = ctx.section("cost").get("creation", {})
    if not cre:
        return []
    rows = []
    how = ""
    for c in cre.values():
        how = c["how"]
        for s in SCHEMES:
            d = c["schemes"][s]
            t = d["timing"]
            rows.append(
                [
                    c["label"],
                    f"{c['voxels']:,}",
                    NAMES[s],
                    seconds(t["median_ms"] / 1e3),
                    f"{1e6 * t['median_ms'] / 1e3 / c['voxels']:.2f} µs",
                    format_bytes(d["share_volume_bytes"]),
                    f"{d['bytes_per_voxel']:.2f}",
                    format_bytes(d["n"] * d["share_volume_bytes"]),
                ]
            )
    return [
        "### 5.3 Share creation (owner, offline)",
        "",
        f"`sharecast.schemes.share_volume` (all n = 5 shares, CSPRNG coefficients from "
        f"`os.urandom`) per data set; {how}. Share volume bytes = one datacenter's share "
        "volume in the wire format (`encode_volume`: values packed at their bit width, "
        "opacity as float32 unless every opacity is k/255).",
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
            ],
            rows,
            align="lrlrrrrr",
        ),
        "",
    ]


def _render(ctx: Context) -> list[str]:
    rend = ctx.section("cost").get("render", {})
    if not rend:
        return []
    lines = ["### 5.4 Datacenter render time", ""]
    for r in rend.values():
        t = r["timings"]
        rows = []
        for nm in ["plain", *SCHEMES, "vtk"]:
            if nm not in t:
                continue
            label = {
                "plain": "sharecast plain renderer R(V)",
                "vtk": "VTK vtkFixedPointVolumeRayCastMapper",
            }.get(nm, NAMES.get(nm, nm))
            vt = ratio(r["vtk"]["ratio"][nm]) if r.get("vtk") else "—"
            rows.append(
                [
                    label,
                    ms(t[nm]["median_ms"]),
                    f"{ms(t[nm]['p10_ms'])} – {ms(t[nm]['p90_ms'])}",
                    ratio(t[nm]["ratio"]),
                    vt,
                ]
            )
        vtk_note = ""
        if r.get("vtk"):
            v = r["vtk"]
            ic = v["image_check"]
            vtk_note = (
                f" VTK {v['version']} ({v['window']}, off-screen CPU ray casting of the "
                f"same pre-classified RGBA volume, same step, camera and size; its "
                f"image differs from sharecast's plain image by {ic['mean_abs_diff']:.2f} "
                f"levels on average, max {ic['max_abs_diff']}, "
                f"{100 * ic['pixels_off_by_more_than_16']:.2f} % of pixels by more than "
                "16 — VTK stops rays at T < 255/32768, sharecast at 5·10⁻⁷)."
            )
        else:
            vtk_note = f" {r.get('vtk_missing', 'VTK not installed')}: no VTK comparison."
        spread = max(t[nm]["p90_ms"] / t[nm]["p10_ms"] for nm in t if t[nm]["p10_ms"] > 0)
        if spread > 2.0:
            vtk_note += (
                f" **Noisy:** p90/p10 reaches {spread:.1f} here — the shared machine "
                "was busy; the ratios of the alternated medians are the robust figures, "
                "the absolute times are not."
            )
        lines += [
            f"{r['label']}, {r['view']}; one share volume per scheme rendered by "
            f"`render_share` (SR-MPVR fixed point mod q, SR-MSSS three float channels, "
            f"SR-RSS one float channel), {r['how']}, {r['threads']} numba threads (VTK "
            f"the same).{vtk_note}",
            "",
            table(["renderer", "median", "p10 – p90", "÷ plain", "÷ VTK"], rows, align="lrrrr"),
            "",
        ]
    return lines


def write(ctx: Context) -> str:
    lines = ["## 5. Cost (paper 7.2.1, 7.2.2)", ""]
    lines += _recovery(ctx) + _bytes(ctx) + _creation(ctx) + _render(ctx)
    if "cost" in ctx.figures:
        lines += [
            figure(
                ctx.figures["cost"],
                ctx.out,
                "Left: recovery time per frame, sharecast and the paper. Middle: "
                "datacenter render time of one share image per scheme beside the "
                "plain renderer and VTK. Right: share creation time (all n shares) "
                "per data set.",
                number="Figure 5",
            ),
            "",
        ]
    return "\n".join(lines)
