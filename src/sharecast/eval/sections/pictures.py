"""Section 2 — pictures (paper Figs. 4–8) and the image quality at the default parameters.

Every scheme on every data set, main view: the n share images are rendered by
``render_share`` from the n share volumes, the image is recovered from the first k
(``verify=False``) and from all n (``verify=True``), and both are compared with the plain
render R(V) of the same view (:mod:`sharecast.eval.metrics`).
"""

from __future__ import annotations

from ...render import over_background
from ...schemes import NAMES, SCHEMES, recover, render_share
from ...schemes.preview import share_preview
from ..context import Context
from ..datasets import Dataset
from ..markdown import figure, pct, table
from ..metrics import compare_images, difference_image, format_psnr
from ..panels import Panel, picture_grid


def measure(ctx: Context, ds: Dataset) -> None:
    size = ctx.config.size
    cam = ds.camera(size)
    plain = ds.plain(cam)
    out = ctx.section("pictures").setdefault("quality", {})[ds.name] = {
        "label": ds.label,
        "view": ds.view_text(size),
    }
    ctx.images[f"plain/{ds.name}"] = over_background(plain.rgb, plain.alpha, "black")
    with ctx.rep.step(
        f"{ds.name}: share images and recovery at {size}²", total=len(SCHEMES)
    ) as tick:
        for s in SCHEMES:
            shares = ctx.shares[s]
            imgs = [render_share(sv, cam, prepared=ds.prepared) for sv in shares]
            k = imgs[0].params.k
            rk = recover(imgs[:k], verify=False)
            rn = recover(imgs, verify=True)
            qk = compare_images(rk.rgb, plain.rgb, plain.alpha)
            qn = compare_images(rn.rgb, plain.rgb, plain.alpha)
            out[s] = {
                "params": imgs[0].params.describe(),
                "k": k,
                "n": len(imgs),
                "from_k": qk.to_dict(),
                "from_n": qn.to_dict(),
                "verified": rn.verified,
                "summary": rn.summary(),
            }
            ctx.images[f"share/{ds.name}/{s}"] = share_preview(imgs[0])
            ctx.images[f"recovered/{ds.name}/{s}"] = rk.rgb
            ctx.images[f"diff/{ds.name}/{s}"] = difference_image(rk.rgb, plain.rgb)
            if ds.name == ctx.head:
                ctx.share_images[s] = imgs
            tick()


def measure_views(ctx: Context, ds: Dataset) -> None:
    """SR-MPVR share image 1 of the head from several azimuths (paper Fig. 8)."""
    size = ctx.config.view_size
    views = ctx.config.head_views
    sv = ctx.shares["mpvr"][0]
    res = ctx.section("pictures")
    res["views"] = {"dataset": ds.label, "azimuths": list(views), "view": ds.view_text(size)}
    with ctx.rep.step(
        f"{ds.name}: SR-MPVR share images from {len(views)} views (Fig. 8)", total=len(views)
    ) as tick:
        for az in views:
            cam = ds.camera(size, azimuth=az)
            plain = ds.plain(cam)
            ctx.images[f"views/plain/{az:g}"] = over_background(plain.rgb, plain.alpha, "black")
            ctx.images[f"views/share/{az:g}"] = share_preview(
                render_share(sv, cam, prepared=ds.prepared)
            )
            tick()


def _row(ctx: Context, name: str, s: str) -> list[Panel]:
    q = ctx.section("pictures")["quality"][name][s]["from_k"]
    k = ctx.section("pictures")["quality"][name][s]["k"]
    share_note = {
        "mpvr": "values as 255·C'/q",
        "msss": "values scaled to the maximum",
        "rss": "one channel, grey",
    }[s]
    return [
        Panel(ctx.images[f"plain/{name}"], "secret image R(V) (plain)", "conventional renderer"),
        Panel(ctx.images[f"share/{name}/{s}"], "share image of datacenter 1", share_note),
        Panel(
            ctx.images[f"recovered/{name}/{s}"],
            f"recovered from shares 1..{k}",
            f"PSNR {format_psnr(q['psnr_db'] if q['psnr_db'] is not None else float('inf'))}"
            f", max error {q['max_error']}",
        ),
        Panel(
            ctx.images[f"diff/{name}/{s}"],
            "|recovered − plain|",
            f"{q['differing_values']} values differ; exact pixels {pct(q['exact_pixels'])}",
            kind="diff",
        ),
    ]


def figures(ctx: Context) -> None:
    qual = ctx.section("pictures").get("quality", {})
    if ctx.head in qual:
        rows = [_row(ctx, ctx.head, s) for s in SCHEMES]
        ctx.figures["head_schemes"] = picture_grid(
            ctx.figure_path("fig2a_head_schemes.png"),
            rows,
            row_labels=[NAMES[s] for s in SCHEMES],
            title=f"{qual[ctx.head]['label']}: the three schemes (paper Figs. 4–6)",
            dpi=ctx.config.dpi,
        )
    others = [n for n in qual if n != ctx.head]
    if others:
        ctx.figures["mpvr_datasets"] = picture_grid(
            ctx.figure_path("fig2b_mpvr_datasets.png"),
            [_row(ctx, n, "mpvr") for n in others],
            row_labels=[qual[n]["label"] for n in others],
            title="SR-MPVR on the other data sets (paper Fig. 7)",
            dpi=ctx.config.dpi,
        )
    views = ctx.section("pictures").get("views")
    if views:
        azs = views["azimuths"]
        rows = [
            [Panel(ctx.images[f"views/plain/{a:g}"], f"azimuth {a:g}°", "plain") for a in azs],
            [
                Panel(ctx.images[f"views/share/{a:g}"], f"azimuth {a:g}°", "SR-MPVR share image 1")
                for a in azs
            ],
        ]
        ctx.figures["head_views"] = picture_grid(
            ctx.figure_path("fig2c_head_views.png"),
            rows,
            row_labels=["plain (for reference)", "SR-MPVR share 1"],
            title=f"{views['dataset']}: SR-MPVR share images from several viewpoints "
            "(paper Fig. 8)",
            panel_in=2.2,
            dpi=ctx.config.dpi,
        )


def quality_table(ctx: Context) -> str:
    rows = []
    for _name, d in ctx.section("pictures").get("quality", {}).items():
        for s in SCHEMES:
            qk, qn = d[s]["from_k"], d[s]["from_n"]
            rows.append(
                [
                    d["label"],
                    NAMES[s],
                    _psnr(qk),
                    qk["max_error"],
                    pct(qk["exact_pixels"]),
                    _psnr(qn),
                    qn["max_error"],
                    "yes" if d[s]["verified"] else "NO",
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


def _psnr(q: dict) -> str:
    return format_psnr(float("inf") if q["psnr_db"] is None else q["psnr_db"])


def write(ctx: Context) -> str:
    res = ctx.section("pictures")
    qual = res.get("quality", {})
    size = ctx.config.size
    lines = ["## 2. Pictures (paper Figs. 4–8) and image quality at the default parameters", ""]
    views = "; ".join(f"{d['label']}: {d['view']}" for d in qual.values())
    lines += [
        f"Default parameters: SR-MPVR (3, 5), d = 4, f = 6; SR-MSSS (3, 5), float64 share "
        f"images; SR-RSS (3, 4, 5), g = 2. Images {size}×{size}, over black. Views — {views}. "
        "PSNR over all pixels and channels (∞ exactly when the images are identical); exact "
        "pixels = pixels whose three channels equal the plain render, over the pixels the "
        "rays hit; max error in levels of 255. *First k* = shares 1..k without verification; "
        "*all n* = every share, verified (the colour still comes from k of them; the others "
        "are checked against it, and a share found wrong is left out where it can be named).",
        "",
        quality_table(ctx),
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
        if key in ctx.figures:
            lines += [figure(ctx.figures[key], ctx.out, cap, number=num), ""]
    return "\n".join(lines)
