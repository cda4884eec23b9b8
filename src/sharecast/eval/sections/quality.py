"""Section 4 — quality against overhead (paper Fig. 10) on every data set."""

from __future__ import annotations

import math

from ...schemes import default_params, share_volume
from ..context import Context
from ..datasets import Dataset
from ..figures import quality_overhead
from ..markdown import figure, table, times
from ..metrics import format_psnr
from ..sweep import (
    best_per_overhead,
    mpvr_check,
    mpvr_point,
    msss_point,
    rss_point,
    secret_share,
)

DEFAULT_DF = (4, 6)
SMALL_VOXELS = 1 << 20  # below this, also check an off-default (d, f) with real shares


def measure(ctx: Context, ds: Dataset) -> None:
    cfg = ctx.config
    size = cfg.sweep_size
    cam = ds.camera(size)
    plain = ds.plain(cam)
    prep = ds.prepared
    pairs = list(dict.fromkeys(list(cfg.mpvr_sweep) + [DEFAULT_DF]))
    out = ctx.section("quality").setdefault(
        ds.name, {"label": ds.label, "view": ds.view_text(size)}
    )
    secret = secret_share(ds.rgba.rgb, ds.rgba.alpha, ds.rgba.spacing, ds.rgba.origin)
    total = len(pairs) + len(cfg.rss_sweep) + 2 + 1
    with ctx.rep.step(
        f"{ds.name}: quality vs overhead at {size}² ({len(pairs)} (d, f), {len(cfg.rss_sweep)} g)",
        total=total,
    ) as tick:
        points, rgb_at = [], {}
        for d, f in pairs:
            pt, rgb = mpvr_point(secret, prep, cam, plain, d, f)
            points.append(pt)
            rgb_at[(d, f)] = rgb
            tick()
        del secret
        checks = [
            {
                "d": DEFAULT_DF[0],
                "f": DEFAULT_DF[1],
                "shares": "(3, 5) of this run",
                "identical": mpvr_check(ctx.shares["mpvr"], prep, cam, rgb_at[DEFAULT_DF]),
            }
        ]
        if ds.rgba.alpha.size <= SMALL_VOXELS:
            d, f = pairs[0]
            real = share_volume(ds.rgba, default_params("mpvr", d=d, f=f))
            checks.append(
                {
                    "d": d,
                    "f": f,
                    "shares": "fresh (3, 5)",
                    "identical": mpvr_check(real, prep, cam, rgb_at[(d, f)]),
                }
            )
            del real
        tick()
        rss = []
        for g in cfg.rss_sweep:
            rss.append(rss_point(ctx.shares["rss"], prep, cam, plain, g))
            tick()
        msss = []
        for prec in (32, 64):
            msss.append(msss_point(ctx.shares["msss"], prep, cam, plain, prec))
            tick()
    out["mpvr"] = [p.to_dict() for p in points]
    out["mpvr_best"] = [p.to_dict() for p in best_per_overhead(points)]
    out["mpvr_checks"] = checks
    out["rss"] = [p.to_dict() for p in rss]
    out["msss"] = [p.to_dict() for p in msss]


def figures(ctx: Context) -> None:
    res = ctx.section("quality")
    if res:
        ctx.figures["quality"] = quality_overhead(
            ctx.figure_path("fig4_quality_overhead.png"),
            {d["label"]: d for d in res.values()},
            dpi=ctx.config.dpi,
        )


def _psnr(p: dict, key: str = "quality") -> str:
    v = p[key]["psnr_db"]
    return format_psnr(math.inf if v is None else v)


def write(ctx: Context) -> str:
    res = ctx.section("quality")
    cfg = ctx.config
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
    if "quality" in ctx.figures:
        lines += [
            figure(
                ctx.figures["quality"],
                ctx.out,
                "PSNR against data overhead per data set: SR-MPVR's best (d, f) at "
                "each overhead (labels d,f; grey: every pair), SR-RSS over g, SR-MSSS "
                "at float32 and float64.",
                number="Figure 4",
            ),
            "",
        ]
    for d in res.values():
        lines += [f"**{d['label']}** — {d['view']}", ""]
        rows = []
        for p in d["mpvr_best"]:
            tried = [q for q in d["mpvr"] if abs(q["overhead"] - p["overhead"]) < 1e-9]
            rows.append(
                [
                    p["setting"]["d"] + p["setting"]["f"],
                    p["frame"]["b"],
                    times(p["overhead"]),
                    p["label"],
                    _psnr(p),
                    p["quality"]["max_error"],
                    f"{100 * p['quality']['exact_pixels']:.2f} %",
                    "yes" if p["theorem1"] else "no",
                    p["over_limit"],
                    ", ".join(
                        f"{q['label']}: {_psnr(q)}" for q in tried if q["label"] != p["label"]
                    )
                    or "—",
                ]
            )
        lines += [
            table(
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
            ),
            "",
        ]
        rows = []
        for key, name in (("rss", "SR-RSS"), ("msss", "SR-MSSS")):
            for p in d[key]:
                rows.append(
                    [
                        name,
                        p["label"],
                        p["frame"]["b"],
                        times(p["overhead"]),
                        f"{_psnr(p)} / {p['quality']['max_error']}",
                        f"{100 * p['quality']['exact_pixels']:.2f} %",
                        f"{_psnr(p, 'worst')} / {p['worst']['max_error']}",
                        f"{100 * p['worst']['exact_pixels']:.2f} %",
                    ]
                )
        lines += [
            table(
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
            ),
            "",
        ]
        checks = "; ".join(
            f"(d, f) = ({c['d']}, {c['f']}) with {c['shares']} shares: "
            f"{'identical' if c['identical'] else 'DIFFERENT'}"
            for c in d["mpvr_checks"]
        )
        lines += [f"Check of the (1, 1) shortcut — {checks}.", ""]
    return "\n".join(lines)
