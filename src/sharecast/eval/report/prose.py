"""The report's conditional prose: every paragraph whose wording depends on the measured
numbers, as functions of typed results (unit-tested branch by branch in
``tests/test_report_prose.py``, on results built by hand).

The paragraphs compare with the paper's claims about named schemes, so they look results
up by scheme name (``"mpvr"``, ``"msss"``, ``"rss"``) and skip a paragraph whose scheme was
not measured.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from ...schemes import NAMES
from ..metrics import format_psnr
from ..paper import (
    DEFAULT_DF,
    RAY_SAMPLES_PREMISE,
    RECOVER_MS,
    RECOVER_SIZE,
    T_CLAIM,
    THEOREM1_SAMPLES,
)
from ..paper import TABLE1 as PAPER_TABLE1
from ..results import (
    FrameBytesOfView,
    Gallery,
    JitterComparison,
    QualitySweep,
    RecoveryTiming,
    RenderTiming,
    Results,
    Security,
    Tampering,
)
from ..timing import Timing
from ..xray import XRayMeasurement
from .markdown import ms, pct, times

#: p90/p10 above this: the timings of a table are flagged as noisy
NOISY_SPREAD = 2.0
#: two medians closer than this (relative to the smaller) are not ordered by the report
CLOSE = 0.5
#: SR-MPVR's shares count as uniform and independent when χ² p ≥ this and |z| ≤ Z_MAX
UNIFORM_P = 1e-3
Z_MAX = 5.0


def psnr_text(v: float) -> str:
    return format_psnr(v)


def _df_label(d: int, f: int) -> str:
    return f"d={d}, f={f}"


# -- small facts gathered from several sections ----------------------------------------------


def lowest_psnr(r: Results, s: str) -> float:
    """The lowest PSNR of scheme ``s`` (first k) over the data sets; inf if all identical."""
    return min((d.schemes[s].from_k.psnr_db for d in r.pictures.values()), default=math.inf)


def worst_quality(r: Results, s: str) -> str:
    """Table 2's measured image-quality cell of scheme ``s``."""
    qs = [d.schemes[s].from_k for d in r.pictures.values() if s in d.schemes]
    if not qs:
        return "—"
    return (
        f"max error {max(q.max_error for q in qs)} over {len(qs)} data sets, exact pixels ≥ "
        f"{pct(min(q.exact_pixels for q in qs))}, PSNR ≥ {psnr_text(min(q.psnr_db for q in qs))}"
    )


@dataclass(frozen=True)
class RssFact:
    """SR-RSS at one g over the data sets: worst max error, on the paper's subset too."""

    g: int
    max_error: int  # worst over every 4-subset and data set
    paper_subset_max: int  # shares {1, 2, 3, 4}
    overhead: float  # on the first data set


@dataclass(frozen=True)
class MsssFact:
    """SR-MSSS at one share-image precision over the data sets."""

    precision: int
    max_error: int
    min_exact: float
    overhead: float
    identical: bool  # on every subset and data set


def rss_facts(sweeps: Iterable[QualitySweep]) -> dict[int, RssFact]:
    out: dict[int, RssFact] = {}
    for d in sweeps:
        for p in d.rss:
            g = p.setting["g"]
            cur = out.get(g)
            out[g] = RssFact(
                g,
                max(p.worst.max_error, cur.max_error if cur else 0),
                max(p.quality.max_error, cur.paper_subset_max if cur else 0),
                cur.overhead if cur else p.overhead,
            )
    return out


def msss_facts(sweeps: Iterable[QualitySweep]) -> dict[int, MsssFact]:
    out: dict[int, MsssFact] = {}
    for d in sweeps:
        for p in d.msss:
            prec = p.setting["precision"]
            cur = out.get(prec)
            out[prec] = MsssFact(
                prec,
                max(p.worst.max_error, cur.max_error if cur else 0),
                min(p.worst.exact_pixels, cur.min_exact if cur else 1.0),
                cur.overhead if cur else p.overhead,
                p.worst.identical and (cur.identical if cur else True),
            )
    return out


# -- notes inside sections --------------------------------------------------------------------


def subset_false_alarms(t: Tampering) -> str | None:
    """Section 3: the paper's k-subset test raising an alarm without any tampering."""
    alarms = [
        (s, cases["none"])
        for s, cases in t.schemes.items()
        if "none" in cases and cases["none"].detected_by_subsets
    ]
    if not alarms:
        return None
    which = "; ".join(
        f"for {NAMES.get(s, s)} the {c.subsets} subsets give {c.distinct_images} different images"
        for s, c in alarms
    )
    return (
        f"Note: {which} **without any tampering** — the rounding of the share images "
        "(SR-RSS: to g decimals) is amplified differently by each subset's Vandermonde "
        "inverse, so the paper's comparison of reconstructions raises a false alarm on every "
        "frame of a lossy scheme; sharecast compares the shares against their rounding "
        "tolerance instead (verdict 'verified' when untouched)."
    )


def vtk_note(rt: RenderTiming) -> str:
    """Section 5.4: how VTK was run and how its image compares, or why it is missing."""
    v = rt.vtk
    if v is None:
        return f" {rt.vtk_missing or 'VTK not installed'}: no VTK comparison."
    ic = v.image_check
    return (
        f" VTK {v.version} ({v.window}, off-screen CPU ray casting of the "
        f"same pre-classified RGBA volume, same step, camera and size; its "
        f"image differs from sharecast's plain image by {ic.mean_abs_diff:.2f} "
        f"levels on average, max {ic.max_abs_diff}, "
        f"{100 * ic.pixels_off_by_more_than_16:.2f} % of pixels by more than "
        "16 — VTK stops rays at T < 255/32768, sharecast at 5·10⁻⁷)."
    )


def noisy_timing_note(timings: Iterable[Timing]) -> str:
    """A warning when the spread of a timing table says the machine was busy ('' if not)."""
    spreads = [t.spread for t in timings if t.p10 > 0]
    if not spreads or max(spreads) <= NOISY_SPREAD:
        return ""
    return (
        f" **Noisy:** p90/p10 reaches {max(spreads):.1f} here — the shared machine "
        "was busy; the ratios of the alternated medians are the robust figures, "
        "the absolute times are not."
    )


# -- section 7: where the measurements disagree with the paper ---------------------------------


def msss_precision(sweeps: Iterable[QualitySweep], frame: FrameBytesOfView | None) -> str | None:
    """SR-MSSS's 'lossless' at float32 (the paper's ≈ 8×) against float64."""
    facts = msss_facts(sweeps)
    m32, m64 = facts.get(32), facts.get(64)
    if frame is None or "msss" not in frame.schemes or m32 is None or m64 is None:
        return None
    f64_text = (
        "identical to the plain image on every subset and data set"
        if m64.identical
        else f"max error {m64.max_error}"
    )
    f32_text = (
        "and over every 3-subset and data set the recovered image is identical to the plain "
        "one: at these images float32 rounding did not flip a floor (it can: the Lagrange "
        "coefficients, e.g. (10, −15, 6) for shares {3, 4, 5}, amplify it; DESIGN errata)"
        if m32.identical
        else "but over every 3-subset and data set the recovered image differs from the plain "
        f"one by up to {m32.max_error} (exact pixels ≥ {pct(m32.min_exact)}): the Lagrange "
        "coefficients (e.g. (10, −15, 6) for shares {3, 4, 5}) amplify float32 rounding "
        "enough to flip the floor (DESIGN errata)"
    )
    return (
        f"**SR-MSSS overhead and losslessness.** The paper's ≈ 8× assumes float32 share "
        f"images. Measured at float32: overhead {times(m32.overhead)}, {f32_text}. "
        f"sharecast's default is float64: {f64_text}, at an overhead of "
        f"{times(frame.schemes['msss'].fast.overhead)}. SR-MSSS is lossless only in exact "
        "arithmetic; which precision is 'lossless' is a measured choice."
    )


def rss_rounding(sweeps: Iterable[QualitySweep]) -> str | None:
    """SR-RSS at the paper's g = 1: does the error stay below 1?"""
    g = rss_facts(sweeps)
    g1 = g.get(1)
    if g1 is None:
        return None
    verdict = (
        "exceeds 1, as the DESIGN errata predict"
        if g1.max_error > 1
        else "stays within 1 on these images (the errata's bound 2.33 is a worst case)"
    )
    g2 = g.get(2)
    tail = (
        f" (max error {g2.max_error}, overhead {times(g2.overhead)}; "
        f"the paper's ≈ 2× is {times(g1.overhead)} here at g = 1)."
        if g2 is not None
        else "."
    )
    return (
        f"**SR-RSS at g = 1.** The paper rounds share images to one decimal and says the "
        f"error stays below 1. Measured over every 4-subset and data set the max error at "
        f"g = 1 is {g1.max_error} ({g1.paper_subset_max} for the paper's "
        f"shares {{1, 2, 3, 4}}): it {verdict}. The bound 0.5·10⁻ᵍ·Σ C(5, i) of 6.4.3 "
        "ignores the Vandermonde inverse, which amplifies the rounding up to 2.33× "
        "for {2, 3, 4, 5}. sharecast's default is g = 2" + tail
    )


def _gap(a: float, b: float) -> float:
    lo = min(a, b)
    return abs(a - b) / lo if lo > 0 else math.inf


#: why a scheme's recovery costs what it does here (appended to the cost paragraph)
COST_REASON = {
    "mpvr": " — its mod-q Lagrange combination runs on int64 here (q < 2^42), not on big integers",
}
CHEAPER_REASON = {"rss": " (one channel to combine, not three)"}


def computation_cost(rec: RecoveryTiming | None) -> str | None:
    """The recovery ranking of Table 2 against the measured medians, whatever their order.

    Two medians within :data:`CLOSE` of each other are not ranked (on a busy shared
    machine their order is not a finding)."""
    if rec is None or set(rec.schemes) != set(RECOVER_MS):
        return None
    t = {s: d.from_k.median_ms for s, d in rec.schemes.items()}
    order = sorted(t, key=t.__getitem__)
    paper_order = sorted(RECOVER_MS, key=RECOVER_MS.__getitem__, reverse=True)
    level = dict(zip(paper_order, ("High", "Moderate", "Low"), strict=False))
    paper = " > ".join(f"{level[s]} ({NAMES[s]} {RECOVER_MS[s]:g} ms)" for s in paper_order)
    measured = ", ".join(f"{NAMES[s]} {ms(t[s])}" for s in rec.schemes)
    w, h = rec.size
    text = (
        f"**Computation cost.** The paper ranks recovery {paper}, for a "
        f"{RECOVER_SIZE[0]}×{RECOVER_SIZE[1]} image. Measured here ({w}×{h}, this machine, "
        f"{rec.how}): {measured}; fastest to slowest {' < '.join(NAMES[s] for s in order)}. "
    )
    hi, mid, lo = paper_order  # the paper's most expensive, moderate, cheapest
    slowest_other = max((s for s in t if s != hi), key=t.__getitem__)
    if order[-1] == hi:
        text += f"{NAMES[hi]} is the most expensive, as in the paper: "
    elif _gap(t[hi], t[slowest_other]) < CLOSE:
        text += (
            f"{NAMES[hi]} and {NAMES[slowest_other]} are within "
            f"{100 * _gap(t[hi], t[slowest_other]):.0f} % of each other, so whether "
            f"{NAMES[hi]} is the most expensive, as in the paper, is not a finding here: "
        )
    else:
        text += f"{NAMES[hi]} is not the most expensive here, unlike the paper: "
    rel = t[hi] / t[lo] if t[lo] > 0 else math.inf
    text += (
        f"it costs {rel:.1f}× {NAMES[lo]} against {RECOVER_MS[hi] / RECOVER_MS[lo]:.1f}× "
        f"in the paper{COST_REASON.get(hi, '')}. "
    )
    gap = _gap(t[lo], t[mid])
    if gap < CLOSE:
        text += (
            f"{NAMES[lo]} and {NAMES[mid]} are within {100 * gap:.0f} % of each other: on a "
            "busy shared machine their order is not a finding. "
        )
    elif t[lo] < t[mid]:
        text += f"{NAMES[lo]} is cheaper than {NAMES[mid]}, as in the paper. "
    else:
        text += (
            f"{NAMES[mid]} is cheaper than {NAMES[lo]}{CHEAPER_REASON.get(mid, '')}, "
            "unlike the paper. "
        )
    return text + "Absolute times are not comparable (different hardware)."


def mpvr_quality(r: Results) -> str | None:
    """SR-MPVR's 'lossy': Theorem 1's bound against the measured error and ray lengths."""
    mp = [d.schemes["mpvr"].from_k for d in r.pictures.values() if "mpvr" in d.schemes]
    if not mp:
        return None
    maxc = max((d.max_samples_per_ray for d in r.datasets.values()), default=0)
    text = (
        f"**SR-MPVR image quality.** The paper calls SR-MPVR lossy; Theorem 1 bounds the "
        f"error by 1 for up to {THEOREM1_SAMPLES} samples per ray (d = 4, f = 6; checked: "
        f"eq. 15 gives |ε| ≤ 0.995). Measured max error {max(q.max_error for q in mp)}, exact "
        f"pixels ≥ {pct(min(q.exact_pixels for q in mp))} over the data sets: "
    )
    worst = max(q.max_error for q in mp)
    text += (
        "lossy by at most one level, as the theorem says."
        if worst <= 1
        else f"an error of {worst} levels, beyond the theorem's bound of 1 — a fault to look at."
    )
    if maxc:
        premise = "within" if maxc <= RAY_SAMPLES_PREMISE else "beyond"
        theorem = "within" if maxc <= THEOREM1_SAMPLES else "beyond"
        text += (
            f" The paper's premise 'no ray takes more than {RAY_SAMPLES_PREMISE} samples' is "
            f"checked too: the rays here take at most {maxc} samples, {premise} the premise "
            f"and {theorem} Theorem 1's {THEOREM1_SAMPLES}."
        )
    return text


def mpvr_df(sweeps: Mapping[str, QualitySweep]) -> str | None:
    """The paper's (d, f) = (4, 6) against the other splits measured in the sweep."""
    better: list[tuple[str, str, float, float]] = []
    n = 0
    ok_all: set[tuple[int, int]] | None = None
    dd, df = DEFAULT_DF
    for d in sweeps.values():
        default = d.mpvr_at(dd, df)
        if default is None:
            continue
        n += 1
        best = next((p for p in d.mpvr_best if abs(p.overhead - default.overhead) < 1e-9), default)
        if best.label != default.label:
            better.append((d.label, best.label, best.quality.psnr_db, default.quality.psnr_db))
        ok = {
            (p.setting["d"], p.setting["f"])
            for p in d.mpvr
            if p.quality.max_error <= 1 and p.theorem1
        }
        ok_all = ok if ok_all is None else ok_all & ok
    if not n:
        return None
    text = f"**SR-MPVR's d and f.** The paper fixes d = {dd}, f = {df}. "
    if better:
        splits = sorted({b[1] for b in better})
        text += (
            f"At the same overhead (same d + f, same b) the split {' / '.join(splits)}"
            f" gives a higher PSNR on {len(better)} of {n} data sets ("
            + "; ".join(f"{b[0]}: {psnr_text(b[2])} against {psnr_text(b[3])}" for b in better)
            + "). "
        )
    else:
        text += (
            f"At its overhead (same d + f, same b) no other split gives a higher PSNR on any "
            f"of the {n} data sets. "
        )
    first = next(d for d in sweeps.values() if d.mpvr_at(dd, df) is not None)
    by = {(p.setting["d"], p.setting["f"]): p for p in first.mpvr}
    if ok_all:
        cheap = min(ok_all, key=lambda key: by[key].overhead)
        ref = by[DEFAULT_DF]
        if by[cheap].overhead < ref.overhead - 1e-9:
            text += (
                f"The cheapest setting that keeps the max error ≤ 1 on every data set while "
                f"Theorem 1 covers the views is {_df_label(*cheap)} (b = {by[cheap].frame.b}, "
                f"overhead {times(by[cheap].overhead)} against {times(ref.overhead)} for "
                f"d = {dd}, f = {df}): for rays of at most a few hundred samples, as here, "
                f"({dd}, {df}) spends bits the error bound does not need. (d, f) must still "
                "be chosen for the longest ray the owner admits."
            )
        else:
            text += (
                f"No cheaper setting keeps the max error ≤ 1 on every data set while "
                f"Theorem 1 covers the views: ({dd}, {df}) is the cheapest that does here."
            )
    else:
        text += (
            "No measured setting keeps the max error ≤ 1 on every data set while Theorem 1 "
            "covers the views."
        )
    return text


def security_paragraph(sec: Security | None) -> str | None:
    """Table 2's security row against section 6's measurements."""
    if sec is None:
        return None
    num = sec.numbers
    lk = num.leakage
    if not {"mpvr", "msss", "rss"} <= set(lk):
        return None
    xm = max(lk["msss"])
    ms_ex = [c.exact_bits for c in lk["msss"][xm]]
    ms_g = [c.guess_success for c in lk["msss"][xm]]
    ms_p = [c.prior_success for c in lk["msss"][xm]]
    rs_ex = [c.exact_bits for c in lk["rss"][xm]]
    ms_leak, rs_leak = max(ms_ex), num.rss_whole_colour_exact_bits[xm]
    uni = min(u.p for u in num.uniformity.values())
    zmax = max(abs(c.z) for rows in lk["mpvr"].values() for c in rows)
    tt = [g for g in num.t_table if g.coef_range[0] > T_CLAIM]
    if uni >= UNIFORM_P and zmax <= Z_MAX:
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
    if not tt:
        claim = f"(not evaluated: section 6.3 has no coefficient range above {T_CLAIM})"
    elif all(g.t_min > T_CLAIM for g in tt):
        claim = "(holds for every share in section 6.3)"
    else:
        claim = "(does not hold for every share in section 6.3)"
    if ms_leak > rs_leak:
        order = (
            "against one datacenter SR-MSSS leaks more than SR-RSS here, the reverse of "
            "Table 2's order. "
        )
    else:
        order = "SR-RSS leaks at least as much as SR-MSSS here, Table 2's order. "
    text = (
        "**Security.** " + mp + f"SR-MSSS: the paper's count T exceeds {T_CLAIM} for "
        f"a_i > {T_CLAIM} {claim}, but a large T is no protection: share x reveals C mod x, "
        f"{ms_leak:.2f} bits per channel for x = {xm} (log2 {xm} = "
        f"{math.log2(xm):.2f}), and the best guess of a channel from it "
        f"is right {100 * min(ms_g):.1f}–{100 * max(ms_g):.1f} % of the time against "
        f"{100 * min(ms_p):.1f}–{100 * max(ms_p):.1f} % without it. One SR-RSS share leaks "
        f"{min(rs_ex):.2f}–{max(rs_ex):.2f} bit per channel (x = {xm}), "
        f"{rs_leak:.2f} bit of the whole colour: " + order
    )
    att = num.rss_attack
    if att:
        blind = max(a.blind.exact for a in att.values())
        pal = max(a.palette.exact for a in att.values())
        cand = min(a.blind.mean_log2_candidates for a in att.values())
        text += (
            f"Two SR-RSS datacenters (the paper: 'can easily guess some of the secret "
            f"color'): blind, they get at most {100 * blind:.1f} % of the colours exactly "
            f"({cand:.1f} bits of candidates left per voxel); knowing the palette of "
            f"colours in use (the transfer function), {100 * pal:.0f} % — the paper's "
            "warning holds for an adversary who knows the colour table."
        )
    return text


def integrity(t: Tampering | None) -> str | None:
    """Integrity: naming a tampering datacenter, and the consistent shift of all shares."""
    if t is None:
        return None
    one = t.schemes.get("mpvr", {}).get("one")
    allc = {s: cases["all"].sharecast for s, cases in t.schemes.items() if "all" in cases}
    caught = [NAMES.get(s, s) for s, v in allc.items() if v.tampered]
    text = (
        "**Integrity goes further than the paper.** The paper detects tampering by "
        "comparing k-subsets and cannot name the datacenter"
    )
    if one is not None:
        text += (
            "; sharecast's SR-MPVR client decodes the Reed–Solomon code: with share 1 "
            f"tampered its verdict is '{one.sharecast.verdict}'. "
        )
    else:
        text += ". "
    if allc:
        text += (
            "The consistent shift of all shares (paper: undetectable) gives: "
            + "; ".join(f"{NAMES.get(s, s)} '{v.verdict}'" for s, v in allc.items())
            + ". "
            + (
                "As the paper says, no client can notice it: every share is consistent. "
                if not caught
                else f"{', '.join(caught)} noticed it anyway: a recovered value above "
                "(255 + ε_max)·10^(d+f) (SR-MPVR) is not a colour, which catches shifted "
                "bright pixels, not a shift that stays in range. "
            )
        )
    alarms = [
        NAMES.get(s, s)
        for s, cases in t.schemes.items()
        if "none" in cases and cases["none"].detected_by_subsets
    ]
    if alarms:
        text += (
            f"For the lossy {', '.join(alarms)} the paper's own test misfires: its k-subsets "
            "disagree even without tampering (section 3)."
        )
    else:
        text += "Without tampering the k-subsets agree for every scheme here (section 3)."
    return text


ERRATA = (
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


def datasets_paragraph(r: Results) -> str | None:
    """The head here against the paper's Head; the Foot's stand-in."""
    hd = r.datasets.get(r.head)
    if hd is None:
        return None
    paper = PAPER_TABLE1.get(hd.name, PAPER_TABLE1["cthead"])
    foot = PAPER_TABLE1["bonsai"]
    return (
        f"**Data sets.** The paper's {paper.name} is {'×'.join(str(v) for v in paper.dims)} at "
        f"{paper.bits} bits; the head here is {hd.label}, {'×'.join(str(v) for v in hd.dims)} "
        f"at {hd.bits_per_voxel} bits (values {hd.value_range[0]:g}–{hd.value_range[1]:g}). "
        f"The {foot.name} is not available; bonsai ({foot.dims[0]}³, {foot.bits} bit) stands "
        "in at the same size. Pictures and PSNR depend on the transfer function, which the "
        "paper does not give, so only the trends are comparable, not the dB values."
    )


def disagreements(r: Results) -> list[str]:
    """One paragraph per difference from the paper, each from the numbers of this run."""
    paragraphs = [
        msss_precision(r.quality.values(), r.cost.bytes),
        rss_rounding(r.quality.values()),
        computation_cost(r.cost.recovery),
        mpvr_quality(r),
        mpvr_df(r.quality),
        security_paragraph(r.security),
        integrity(r.tampering),
        ERRATA,
        datasets_paragraph(r),
    ]
    return [p for p in paragraphs if p]


#: the X-ray share render against the plain float ray sum (issue 14, performance target)
XRAY_TARGET = 1.5
#: a χ² p-value below this: the share volume fails the uniformity test
UNIFORM_P = 0.01


def xray_verdict(m: XRayMeasurement) -> str:
    """One data set's X-ray paragraph: the error against the proven bound, the uniformity
    of one share volume, bits per pixel and the render time against the 1.5× target."""
    if m.within_bound:
        err = (
            f"the recovered ray sum is within the proven bound (max error {m.max_error:.2e} "
            f"≤ {m.bound:.2e})"
        )
    else:
        err = (
            f"the recovered ray sum is NOT within the proven bound (max error "
            f"{m.max_error:.2e} > {m.bound:.2e}): a defect"
        )
    if m.chi2_p >= UNIFORM_P:
        uni = f"one share volume passes the χ² uniformity test on [0, q) (p = {m.chi2_p:.2f})"
    else:
        uni = (
            f"one share volume FAILS the χ² uniformity test on [0, q) (p = {m.chi2_p:.2g} "
            f"< {UNIFORM_P:g}, which a uniform share gives in {100 * UNIFORM_P:g} % of runs)"
        )
    meets = "meets" if m.ratio_plain <= XRAY_TARGET else "misses"
    return (
        f"**{m.name}** ({m.size}²): {err}; {uni}; k share images cost "
        f"{m.bits_per_pixel:.1f} bits per pixel (k·b = {m.kb}). The X-ray share render takes "
        f"{times(m.ratio_plain)} the plain float ray sum, which {meets} the "
        f"{XRAY_TARGET:g}× target (stated at 512²), and {times(m.ratio_mpvr)} the SR-MPVR "
        "share render of the same view."
    )


def gallery_sentence(g: Gallery) -> str:
    """How many of the shared folder's data sets the gallery shows, and which are absent."""
    n = len(g.entries)
    if not g.missing:
        head = f"All {n} data sets of the shared data folder"
    else:
        head = (
            f"{n} of the {n + len(g.missing)} data sets of the shared data folder (absent: "
            f"{', '.join(g.missing)})"
        )
    slow = max(g.entries, key=lambda e: e.seconds)
    return (
        f"{head}, rendered at {g.size}² with the default view (azimuth {g.azimuth:g}°, "
        f"elevation {g.elevation:g}°, the whole box framed), each upright; loading, "
        f"classifying and rendering took {sum(e.seconds for e in g.entries):.1f} s in all "
        f"(longest: {slow.name}, {slow.seconds:.1f} s)."
    )


def jitter_sentence(j: JitterComparison) -> str:
    """What the per-pixel ray-start offset changed, row by row."""
    parts = []
    for row in j.rows:
        if row.changed_pixels == 0:
            parts.append(f"{row.label}: no pixel changes")
        else:
            parts.append(
                f"{row.label}: {pct(row.changed_pixels, 1)} of the pixels change (mean "
                f"|Δ| {row.mean_abs_diff:.2f}, max {row.max_abs_diff} levels)"
            )
    return (
        f"Jitter off against on at {j.size}² — "
        + "; ".join(parts)
        + ". The offset moves where each ray samples, not what it can see: rings and moiré "
        "of a fixed start become fine noise."
    )
