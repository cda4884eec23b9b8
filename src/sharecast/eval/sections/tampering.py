"""Section 3 — tampering (paper Fig. 9): one, two and all share images altered, and none;
the paper's k-subset comparison beside sharecast's verified recovery from all n."""

from __future__ import annotations

from ...schemes import NAMES, SCHEMES, recover
from ..context import Context
from ..datasets import Dataset
from ..markdown import figure, table
from ..metrics import compare_images
from ..panels import Panel, picture_grid
from ..tamper import central_region, consistent_shift, randomize, subset_recoveries

CASES = ("none", "one", "two", "all")
CASE_TEXT = {
    "none": "no share tampered",
    "one": "share 1 tampered",
    "two": "shares 1 and 2 tampered",
    "all": "all shares shifted consistently",
}
#: colour offset of the consistent (homomorphic) attack: a green tint
DELTA = (0, 60, 0)


def _cases(imgs, region):
    return {
        "none": list(imgs),
        "one": [randomize(imgs[0], region)] + list(imgs[1:]),
        "two": [randomize(imgs[0], region), randomize(imgs[1], region)] + list(imgs[2:]),
        "all": consistent_shift(imgs, region, DELTA),
    }


def _verdict(r) -> str:
    if not r.tampered:
        return "verified" if r.verified else "not verified"
    if r.verified:
        return f"corrected, named {list(r.named)}"
    who = f", named {list(r.named)}" if r.named else ", not attributed"
    return f"detected{who}"


def measure(ctx: Context, ds: Dataset) -> None:
    cam = ds.camera(ctx.config.size)
    plain = ds.plain(cam)
    out = ctx.section("tampering")
    out["dataset"] = ds.label
    out["view"] = ds.view_text(ctx.config.size)
    out["delta"] = list(DELTA)
    h, w = plain.rgb.shape[:2]
    region = central_region(h, w)
    out["region"] = [region[0].start, region[0].stop, region[1].start, region[1].stop]
    with ctx.rep.step(f"{ds.name}: tampering (Fig. 9)", total=len(SCHEMES) * len(CASES)) as tick:
        for s in SCHEMES:
            imgs = ctx.share_images[s]
            per = out.setdefault(s, {})
            for case, case_imgs in _cases(imgs, region).items():
                cmp = subset_recoveries(case_imgs)
                r = recover(case_imgs, verify=True)
                q_sub = compare_images(cmp.first_rgb, plain.rgb, plain.alpha)
                q_sc = compare_images(r.rgb, plain.rgb, plain.alpha)
                per[case] = {
                    "subsets": len(cmp.subsets),
                    "distinct_images": cmp.distinct,
                    "detected_by_subsets": cmp.detected,
                    "first_subset": list(cmp.subsets[0]),
                    "first_subset_quality": q_sub.to_dict(),
                    "sharecast": {
                        "tampered": r.tampered,
                        "verified": r.verified,
                        "corrected": r.corrected,
                        "named": list(r.named),
                        "unresolved": r.unresolved,
                        "summary": r.summary(),
                        "verdict": _verdict(r),
                    },
                    "sharecast_quality": q_sc.to_dict(),
                }
                ctx.images[f"tamper/{s}/{case}/subset"] = cmp.first_rgb
                ctx.images[f"tamper/{s}/{case}/sharecast"] = r.rgb
                tick()


def figures(ctx: Context) -> None:
    res = ctx.section("tampering")
    for s in SCHEMES:
        if s not in res:
            continue
        top, bottom = [], []
        for case in CASES:
            d = res[s][case]
            sub = ", ".join(str(x) for x in d["first_subset"])
            det = "subsets disagree" if d["detected_by_subsets"] else "subsets agree"
            top.append(
                Panel(
                    ctx.images[f"tamper/{s}/{case}/subset"],
                    CASE_TEXT[case],
                    f"shares {{{sub}}}; {d['distinct_images']} distinct images\n"
                    f"from {d['subsets']} subsets: {det}",
                )
            )
            sc = d["sharecast"]
            q = d["sharecast_quality"]
            bottom.append(
                Panel(
                    ctx.images[f"tamper/{s}/{case}/sharecast"],
                    CASE_TEXT[case],
                    f"{sc['verdict']}; max error {q['max_error']} vs plain",
                )
            )
        n = res[s]["none"]["subsets"]
        path = picture_grid(
            ctx.figure_path(f"fig3_tamper_{s}.png"),
            [top, bottom],
            row_labels=["paper: compare k-subsets", "sharecast: recover(all n)"],
            title=f"{NAMES[s]} on {res['dataset']}: tampered share images ({n} k-subsets)",
            dpi=ctx.config.dpi,
        )
        ctx.figures[f"tamper/{s}"] = path


def _get_none(res: dict, s: str) -> dict | None:
    return res.get(s, {}).get("none")


def write(ctx: Context) -> str:
    res = ctx.section("tampering")
    if not res:
        return "## 3. Tampering (paper Fig. 9)\n\nNot measured.\n"
    r0, r1, c0, c1 = res["region"]
    lines = [
        "## 3. Tampering (paper Fig. 9)",
        "",
        f"On {res['dataset']}, {res['view']}. *Tampered* = the share values in the central "
        f"rectangle (rows {r0}–{r1 - 1}, columns {c0}–{c1 - 1}) replaced by uniformly random "
        "values of the share's range (`sharecast.eval.tamper.randomize`). *All shifted* = every "
        f"datacenter adds the shares of the colour offset round(δ·A) inside the rectangle, "
        f"δ = {tuple(res['delta'])} and A the public pixel opacity (a tint that follows the "
        "tissue), with no random part (the homomorphic attack of paper 7.1.2, "
        "`consistent_shift`). The paper's client recovers from every k-subset "
        "and compares the images; sharecast's client calls `recover(all n, verify=True)` "
        "(SR-MPVR: Reed–Solomon decoding, corrects ⌊(n−k)/2⌋ = 1 wrong share per value and "
        "names it; SR-MSSS: residual checks, names a single wrong share with n ≥ k + 2; "
        "SR-RSS (3, 4, 5): one spare share, detects only). Max error = max |recovered − "
        "plain| over all pixels and channels.",
        "",
    ]
    rss_none = _get_none(res, "rss")
    if rss_none is not None and rss_none["detected_by_subsets"]:
        lines += [
            f"Note: for SR-RSS the {rss_none['subsets']} subsets give "
            f"{rss_none['distinct_images']} different images **without any tampering** — "
            "the rounding of the share images to g decimals is amplified differently by each "
            "subset's Vandermonde inverse, so the paper's comparison of reconstructions raises "
            "a false alarm on every frame of a lossy scheme; sharecast compares the shares "
            "against their rounding tolerance instead (verdict 'verified' when untouched).",
            "",
        ]
    rows = []
    for s in SCHEMES:
        if s not in res:
            continue
        for case in CASES:
            d = res[s][case]
            sc = d["sharecast"]
            rows.append(
                [
                    NAMES[s],
                    CASE_TEXT[case],
                    f"{d['distinct_images']} of {d['subsets']}",
                    "yes" if d["detected_by_subsets"] else "no",
                    d["first_subset_quality"]["max_error"],
                    sc["verdict"],
                    d["sharecast_quality"]["max_error"],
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
    for i, s in enumerate(s for s in SCHEMES if f"tamper/{s}" in ctx.figures):
        lines += [
            figure(
                ctx.figures[f"tamper/{s}"],
                ctx.out,
                f"{NAMES[s]}: top row, the image the paper's client recovers from the "
                "first k shares, with the number of distinct images over all "
                "k-subsets; bottom row, sharecast's verified recovery from all n and "
                "its verdict.",
                number=f"Figure 3{'abc'[i]}",
            ),
            "",
        ]
    return "\n".join(lines)
