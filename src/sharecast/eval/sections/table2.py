"""The headline table (top of the report) and section 7 — the paper's Table 2, measured,
with a paragraph on every place where a measurement disagrees with the paper."""

from __future__ import annotations

import math

from ...schemes import NAMES, SCHEMES
from ..context import Context
from ..markdown import ms, pct, ratio, table, times
from ..metrics import format_psnr
from ..overhead import PAPER_OVERHEAD


def _psnr(v) -> str:
    return format_psnr(math.inf if v is None else v)


def _get(d: dict, *keys, default=None):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    return d


def headline(ctx: Context) -> str:
    cost = ctx.section("cost")
    rec = cost.get("recovery", {}).get("schemes", {})
    byt = cost.get("bytes", {}).get("schemes", {})
    qual = _get(ctx.section("pictures"), "quality", ctx.head, default={})
    rend = cost.get("render", {}).get(ctx.head) or next(iter(cost.get("render", {}).values()), {})
    sec = ctx.section("security").get("summary", {})
    rows = []

    def row(label, fn):
        rows.append([label] + [fn(s) for s in SCHEMES])

    size = cost.get("recovery", {}).get("size", [ctx.config.size] * 2)
    if rec:
        row(
            f"recovery of {size[0]}×{size[1]} from k shares (median)",
            lambda s: ms(rec[s]["from_k"]["median_ms"]),
        )
        row("  paper (Core 2 Quad)", lambda s: ms(rec[s]["paper_ms"]))
        row(
            "recovery, verified from all n (median)",
            lambda s: ms(rec[s]["verified_n"]["median_ms"]),
        )
    if byt:
        row(
            "bytes per frame (k share images, measured)",
            lambda s: (
                f"{byt[s]['fast']['total_bytes']:,} B "
                f"({byt[s]['fast']['bits_per_pixel']:.1f} bits/pixel)"
            ),
        )
        row("data overhead (bits − 32) / 32, measured", lambda s: times(byt[s]["fast"]["overhead"]))
        row("  paper", lambda s: f"≈ {PAPER_OVERHEAD[s]:g}×")
    if qual:
        row(
            "PSNR at the default parameters (first k)",
            lambda s: _psnr(qual[s]["from_k"]["psnr_db"]),
        )
        row(
            "  max error / exact pixels",
            lambda s: (
                f"{qual[s]['from_k']['max_error']} / {pct(qual[s]['from_k']['exact_pixels'])}"
            ),
        )
    allq = ctx.section("pictures").get("quality", {})
    if len(allq) > 1:

        def worst(s):
            ps = [d[s]["from_k"]["psnr_db"] for d in allq.values()]
            fin = [p for p in ps if p is not None]
            return _psnr(min(fin) if fin else None)

        row(f"  lowest PSNR over the {len(allq)} data sets", worst)
    if rend:
        t = rend["timings"]
        row("datacenter render ÷ plain renderer", lambda s: ratio(t[s]["ratio"]))
        if rend.get("vtk"):
            row("datacenter render ÷ VTK CPU ray caster", lambda s: ratio(rend["vtk"]["ratio"][s]))
        else:
            row(
                "datacenter render ÷ VTK CPU ray caster",
                lambda s: rend.get("vtk_missing", "VTK not installed"),
            )
    if sec:
        row("one share's leakage (section 6)", lambda s: sec.get(s, "—"))
    where = []
    if qual:
        where.append(f"images and quality: {qual['label']}, {qual['view']}")
    if rend:
        where.append(f"render times: {rend['label']}, {rend['how']}, {rend['threads']} threads")
    if rec:
        where.append(f"recovery: {cost['recovery']['how']}")
    lines = [
        "## Headline",
        "",
        "Default parameters: SR-MPVR (3, 5), d = 4, f = 6; SR-MSSS (3, 5), float64 share "
        "images; SR-RSS (3, 4, 5), g = 2. Measured on this machine in this run; "
        + "; ".join(where)
        + ".",
        "",
        table(["", *(NAMES[s] for s in SCHEMES)], rows, align="lrrr"),
        "",
    ]
    return "\n".join(lines)


def _quality_sweep_facts(ctx: Context) -> dict:
    """Per-scheme facts from the sweep: SR-RSS max error at each g, SR-MSSS at float32."""
    facts = {"rss": {}, "msss": {}, "mpvr_default": []}
    for d in ctx.section("quality").values():
        for p in d.get("rss", []):
            g = p["setting"]["g"]
            cur = facts["rss"].setdefault(
                g, {"max_error": 0, "paper_subset_max": 0, "overhead": p["overhead"]}
            )
            cur["max_error"] = max(cur["max_error"], p["worst"]["max_error"])
            cur["paper_subset_max"] = max(cur["paper_subset_max"], p["quality"]["max_error"])
        for p in d.get("msss", []):
            prec = p["setting"]["precision"]
            cur = facts["msss"].setdefault(
                prec,
                {"max_error": 0, "min_exact": 1.0, "overhead": p["overhead"], "identical": True},
            )
            cur["max_error"] = max(cur["max_error"], p["worst"]["max_error"])
            cur["min_exact"] = min(cur["min_exact"], p["worst"]["exact_pixels"])
            cur["identical"] = cur["identical"] and p["worst"]["identical"]
    return facts


def write(ctx: Context) -> str:
    cost = ctx.section("cost")
    rec = cost.get("recovery", {}).get("schemes", {})
    byt = cost.get("bytes", {}).get("schemes", {})
    qual_all = ctx.section("pictures").get("quality", {})
    sec = ctx.section("security").get("summary", {})
    rend = cost.get("render", {})
    facts = _quality_sweep_facts(ctx)

    def worst_quality(s):
        errs = [d[s]["from_k"]["max_error"] for d in qual_all.values()]
        ex = [d[s]["from_k"]["exact_pixels"] for d in qual_all.values()]
        ps = [d[s]["from_k"]["psnr_db"] for d in qual_all.values()]
        finite = [p for p in ps if p is not None]
        pmin = _psnr(min(finite)) if finite else "∞ (identical)"
        return (
            (
                f"max error {max(errs)} over {len(errs)} data sets, exact pixels ≥ "
                f"{pct(min(ex))}, PSNR ≥ {pmin}"
            )
            if errs
            else "—"
        )

    paper = {
        "security": (
            "Perfect security",
            "Some information loss",
            "More information loss than SR-MSSS",
        ),
        "overhead": (
            "Dependent on rounding bits. Typically, High",
            "Moderate",
            "Dependent on rounding bits. Typically, Low",
        ),
        "cost": ("High", "Low", "Moderate"),
        "quality": ("Lossy", "Lossless", "Lossy"),
    }
    rows = []
    for key, label in (
        ("security", "Security"),
        ("overhead", "Data overhead"),
        ("cost", "Computation cost"),
        ("quality", "Image quality"),
    ):
        rows.append([f"{label} (paper)", *paper[key]])
        measured = []
        for s in SCHEMES:
            if key == "security":
                measured.append(sec.get(s, "see section 6"))
            elif key == "overhead":
                measured.append(
                    f"{times(byt[s]['fast']['overhead'])} (b = {byt[s]['fast']['b']})"
                    if s in byt
                    else "—"
                )
            elif key == "cost":
                parts = []
                if s in rec:
                    parts.append(f"recovery {ms(rec[s]['from_k']['median_ms'])}")
                for r in rend.values():
                    parts.append(
                        f"render {ratio(r['timings'][s]['ratio'])} plain "
                        f"({r['label'].split(' (')[0]})"
                    )
                measured.append(", ".join(parts) or "—")
            else:
                measured.append(worst_quality(s))
        rows.append([f"{label} (measured)", *measured])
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
    lines += [f"* {p}" for p in disagreements(ctx, facts)]
    lines.append("")
    return "\n".join(lines)


def disagreements(ctx: Context, facts: dict) -> list[str]:
    """One paragraph per difference, each from the numbers of this run where it can be."""
    out = []
    cost = ctx.section("cost")
    rec = cost.get("recovery", {}).get("schemes", {})
    byt = cost.get("bytes", {}).get("schemes", {})
    m32, m64 = facts["msss"].get(32), facts["msss"].get(64)
    if "msss" in byt and m32 and m64:
        f64_text = (
            "identical to the plain image on every subset and data set"
            if m64["identical"]
            else f"max error {m64['max_error']}"
        )
        out.append(
            f"**SR-MSSS overhead and losslessness.** The paper's ≈ 8× assumes float32 share "
            f"images. Measured at float32: overhead {times(m32['overhead'])}, but over every "
            f"3-subset and data set the recovered image differs from the plain one by up to "
            f"{m32['max_error']} (exact pixels ≥ {pct(m32['min_exact'])}): the Lagrange "
            f"coefficients (e.g. (10, −15, 6) for shares {{3, 4, 5}}) amplify float32 rounding "
            f"enough to flip the floor (DESIGN errata). sharecast's default is float64: "
            f"{f64_text}, at an overhead of {times(byt['msss']['fast']['overhead'])}. "
            "SR-MSSS is lossless only in exact arithmetic; which precision is 'lossless' is a "
            "measured choice."
        )
    g = facts["rss"]
    if 1 in g:
        verdict = (
            "exceeds 1, as the DESIGN errata predict"
            if g[1]["max_error"] > 1
            else "stays within 1 on these images (the errata's bound 2.33 is a worst case)"
        )
        out.append(
            f"**SR-RSS at g = 1.** The paper rounds share images to one decimal and says the "
            f"error stays below 1. Measured over every 4-subset and data set the max error at "
            f"g = 1 is {g[1]['max_error']} ({g[1]['paper_subset_max']} for the paper's "
            f"shares {{1, 2, 3, 4}}): it {verdict}. The bound 0.5·10⁻ᵍ·Σ C(5, i) of 6.4.3 "
            "ignores the Vandermonde inverse, which amplifies the rounding up to 2.33× "
            "for {2, 3, 4, 5}. sharecast's default is g = 2"
            + (
                f" (max error {g[2]['max_error']}, overhead {times(g[2]['overhead'])}; "
                f"the paper's ≈ 2× is {times(g[1]['overhead'])} here at g = 1)."
                if 2 in g
                else "."
            )
        )
    if rec:
        t = {s: rec[s]["from_k"]["median_ms"] for s in SCHEMES}
        order = sorted(SCHEMES, key=t.get)
        measured = ", ".join(f"{NAMES[s]} {ms(t[s])}" for s in SCHEMES)
        size = cost["recovery"]["size"]
        close = abs(t["msss"] - t["rss"]) / min(t["msss"], t["rss"]) < 0.5
        text = (
            f"**Computation cost.** The paper ranks recovery High (SR-MPVR 132 ms) > "
            f"Moderate (SR-RSS 34 ms) > Low (SR-MSSS 29 ms), for a 512×512 image. Measured "
            f"here ({size[0]}×{size[1]}, this machine, {cost['recovery']['how']}): "
            f"{measured}; fastest to slowest {' < '.join(NAMES[s] for s in order)}. "
        )
        rel = t["mpvr"] / t["msss"]
        if order[-1] == "mpvr":
            text += "SR-MPVR is the most expensive, as in the paper, "
        else:
            text += "SR-MPVR is not the most expensive here, unlike the paper: "
        text += (
            f"it costs {rel:.1f}× SR-MSSS against {132 / 29:.1f}× in the paper — its mod-q "
            "Lagrange combination runs on int64 here (q < 2^42), not on big integers. "
        )
        gap = abs(t["msss"] - t["rss"]) / min(t["msss"], t["rss"])
        if close:
            text += (
                f"SR-MSSS and SR-RSS are within {100 * gap:.0f} % of each other: on a busy "
                "shared machine their order is not a finding. "
            )
        elif t["msss"] < t["rss"]:
            text += "SR-MSSS is cheaper than SR-RSS, as in the paper. "
        else:
            text += "SR-RSS is cheaper than SR-MSSS (one channel to combine, not three). "
        text += "Absolute times are not comparable (different hardware)."
        out.append(text)
    qh = ctx.section("pictures").get("quality", {})
    maxc = max(
        (d.get("max_samples_per_ray") or 0 for d in ctx.section("datasets").values()), default=0
    )
    if qh:
        mp = [d["mpvr"]["from_k"] for d in qh.values()]
        out.append(
            f"**SR-MPVR image quality.** The paper calls SR-MPVR lossy; Theorem 1 bounds the "
            f"error by 1 for up to 7000 samples per ray (d = 4, f = 6; checked: eq. 15 gives "
            f"|ε| ≤ 0.995). Measured max error {max(q['max_error'] for q in mp)}, exact pixels "
            f"≥ {pct(min(q['exact_pixels'] for q in mp))} over the data sets: lossy by at most "
            "one level, as the theorem says."
            + (
                f" The paper's premise 'no ray takes more than 700 samples' is checked too: the "
                f"rays here take at most {maxc} samples, within Theorem 1's 7000."
                if maxc
                else ""
            )
        )
    out += _mpvr_df(ctx)
    out += _security(ctx)
    tam = ctx.section("tampering")
    if tam:
        mp = tam.get("mpvr", {})
        one = _get(mp, "one", "sharecast", "verdict", default="?")
        allc = {s: _get(tam, s, "all", "sharecast", "verdict", default="?") for s in SCHEMES}
        caught = [
            NAMES[s] for s in SCHEMES if _get(tam, s, "all", "sharecast", "tampered", default=False)
        ]
        out.append(
            "**Integrity goes further than the paper.** The paper detects tampering by "
            "comparing k-subsets and cannot name the datacenter; sharecast's SR-MPVR client "
            f"decodes the Reed–Solomon code: with share 1 tampered its verdict is '{one}'. "
            "The consistent shift of all shares (paper: undetectable) gives: "
            + "; ".join(f"{NAMES[s]} '{v}'" for s, v in allc.items())
            + ". "
            + (
                "As the paper says, no client can notice it: every share is consistent. "
                if not caught
                else f"{', '.join(caught)} noticed it anyway: a recovered value above "
                "(255 + ε_max)·10^(d+f) (SR-MPVR) is not a colour, which catches shifted "
                "bright pixels, not a shift that stays in range. "
            )
            + "For the lossy SR-RSS the paper's own test misfires: its k-subsets disagree "
            "even without tampering (section 3)."
        )
    out.append(
        "**Errata found in the paper** (DESIGN §1). Known-answer tests check the numerical "
        "ones: Appendix A's q = 257000000011 is not prime (31·1423·5825947, "
        "`tests/test_field_primes_bounds.py`) and is below its own reconstructed values (any "
        "prime above 2.55·10¹² works, e.g. 2560000000013); A_s1 = 0.40625 is rounded to 0.406 "
        "(O₁⁽⁶⁾ = 284200) and Table 3's blue values give 70, not the printed 68 "
        "(`tests/test_schemes_appendix_a.py`); 6.4.1's a₀ ≤ 26011 can reach 65536, so "
        "sharecast uses 26010 and shares fit 16 bits, and 6.4.3's g = 1 is amplified up to "
        "2.33× (`tests/test_sharing_integer_ramp.py`; measured above). Typos, not tested: "
        "Table 6's G(0,0,0) is 552, not 452; Tables 3–6 list coordinate 4,3,3 twice (the "
        "second is 4,3,4); section 8's second 'SR-MSSS' means SR-MPVR."
    )
    ds = ctx.section("datasets")
    if ds:
        hd = ds.get(ctx.head, {})
        out.append(
            "**Data sets.** The paper's Head is 256×256×124 at 8 bits; the head here is "
            f"{hd.get('label', '?')}, {'×'.join(str(v) for v in hd.get('dims', []))} at "
            f"{hd.get('bits_per_voxel', '?')} bits (values "
            f"{'–'.join(f'{v:g}' for v in hd.get('value_range', []))}). The Foot is not "
            "available; bonsai (256³, 8 bit) stands in at the same size. Pictures and PSNR "
            "depend on the transfer function, which the paper does not give, so only the "
            "trends are comparable, not the dB values."
        )
    return out


def _mpvr_df(ctx: Context) -> list[str]:
    """The paper's (d, f) = (4, 6) against the other splits measured in the sweep."""
    qual = ctx.section("quality")
    if not qual:
        return []
    better, n = [], 0
    labels = None
    for d in qual.values():
        pts = {p["label"]: p for p in d["mpvr"]}
        default = pts.get("d=4, f=6")
        if default is None:
            continue
        n += 1
        best = next(
            (p for p in d["mpvr_best"] if abs(p["overhead"] - default["overhead"]) < 1e-9), default
        )
        if best["label"] != default["label"]:
            better.append(
                (
                    d["label"],
                    best["label"],
                    best["quality"]["psnr_db"],
                    default["quality"]["psnr_db"],
                )
            )
        ok = {lab for lab, p in pts.items() if p["quality"]["max_error"] <= 1 and p["theorem1"]}
        labels = ok if labels is None else labels & ok
    if not n:
        return []
    text = "**SR-MPVR's d and f.** The paper fixes d = 4, f = 6. "
    if better:
        splits = sorted({b[1] for b in better})
        text += (
            f"At the same overhead (same d + f, same b) the split {' / '.join(splits)}"
            f" gives a higher PSNR on {len(better)} of {n} data sets ("
            + "; ".join(f"{b[0]}: {_psnr(b[2])} against {_psnr(b[3])}" for b in better)
            + "). "
        )
    if labels:
        pts0 = next(iter(qual.values()))["mpvr"]
        by = {p["label"]: p for p in pts0}
        cheap = min(labels, key=lambda lab: by[lab]["overhead"])
        text += (
            f"The cheapest setting that keeps the max error ≤ 1 on every data set while "
            f"Theorem 1 covers the views is {cheap} (b = {by[cheap]['frame']['b']}, "
            f"overhead {times(by[cheap]['overhead'])} against "
            f"{times(by['d=4, f=6']['overhead'])} for d = 4, f = 6): for rays of at most a "
            "few hundred samples, as here, (4, 6) spends bits the error bound does not "
            "need. (d, f) must still be chosen for the longest ray the owner admits."
        )
    return [text]


def _security(ctx: Context) -> list[str]:
    """Table 2's security row against section 6's measurements."""
    num = ctx.section("security").get("numbers")
    if not num or "leakage" not in num:
        return []
    lk = num["leakage"]
    xm = max(lk["msss"], key=int)
    ms_ex = [c["exact_bits"] for c in lk["msss"][xm]]
    ms_g = [c["guess_success"] for c in lk["msss"][xm]]
    ms_p = [c["prior_success"] for c in lk["msss"][xm]]
    rs_ex = [c["exact_bits"] for c in lk["rss"][xm]]
    uni = min(u["p"] for u in num["uniformity"].values())
    att = num.get("rss_attack", {})
    blind = max((a["blind"]["exact"] for a in att.values()), default=0.0)
    pal = max((a["palette"]["exact"] for a in att.values()), default=0.0)
    cand = min((a["blind"]["mean_log2_candidates"] for a in att.values()), default=0.0)
    tt = [g for g in num.get("t_table", []) if g["coef_range"][0] > 256]
    claim = all(g["t_min"] > 256 for g in tt) if tt else None
    zmax = max(abs(c["z"]) for rows in lk["mpvr"].values() for c in rows)
    if uni >= 1e-3 and zmax <= 5:
        mp = (
            f"SR-MPVR agrees with the paper: its shares pass the uniformity test (χ² p ≥ "
            f"{uni:.2g}) and their MI with the colour is at the permutation baseline "
            f"(|z| ≤ {zmax:.1f}). "
        )
    else:
        mp = (
            f"SR-MPVR's shares should be uniform and independent of the colour, but here "
            f"χ² p ≥ {uni:.2g} and |z| up to {zmax:.1f}: look at section 6 (a chance result "
            "at this sample size, or a fault). "
        )
    text = (
        "**Security.** " + mp + f"SR-MSSS: the paper's count T exceeds 256 for a_i > 256 "
        f"({'holds' if claim else 'does not hold'} for every share in section 6.3), but "
        "a large T is no protection: share x reveals C mod x, "
        f"{max(ms_ex):.2f} bits per channel for x = {xm} (log2 {xm} = "
        f"{math.log2(int(xm)):.2f}), and the best guess of a channel from it "
        f"is right {100 * min(ms_g):.1f}–{100 * max(ms_g):.1f} % of the time against "
        f"{100 * min(ms_p):.1f}–{100 * max(ms_p):.1f} % without it. One SR-RSS share leaks "
        f"{min(rs_ex):.2f}–{max(rs_ex):.2f} bit per channel (x = {xm}), "
        f"{num['rss_whole_colour_exact_bits'][xm]:.2f} bit of the whole colour: against "
        "one datacenter SR-MSSS leaks more than SR-RSS here, the reverse of Table 2's order. "
    )
    if att:
        text += (
            f"Two SR-RSS datacenters (the paper: 'can easily guess some of the secret "
            f"color'): blind, they get at most {100 * blind:.1f} % of the colours exactly "
            f"({cand:.1f} bits of candidates left per voxel); knowing the palette of "
            f"colours in use (the transfer function), {100 * pal:.0f} % — the paper's "
            "warning holds for an adversary who knows the colour table."
        )
    return [text]
