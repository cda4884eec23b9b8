"""The report's conditional prose (sharecast.eval.report.prose): every paragraph whose
wording depends on the measured numbers, branch by branch, on typed results built by hand
(no measurement runs here)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from sharecast.eval.config import EvalConfig
from sharecast.eval.environment import Environment
from sharecast.eval.guessing import GuessCount
from sharecast.eval.measure.tampering import verdict_text
from sharecast.eval.metrics import ImageQuality
from sharecast.eval.overhead import FrameBytes
from sharecast.eval.report import prose, render_report
from sharecast.eval.results import (
    AttackModes,
    AttackResult,
    BruteForceChecks,
    Cost,
    DatasetInfo,
    FrameBytesOfView,
    Gallery,
    GalleryEntry,
    JitterComparison,
    JitterRow,
    LeakageRow,
    OpacityStats,
    PicturesOfDataset,
    QualitySweep,
    RecoveryTiming,
    RenderTiming,
    Results,
    SchemeBytes,
    SchemeQuality,
    SchemeRecovery,
    Security,
    SecurityNumbers,
    TamperCase,
    Tampering,
    Uniformity,
    Verdict,
    to_jsonable,
)
from sharecast.eval.sweep import SweepPoint
from sharecast.eval.timing import Timing
from sharecast.eval.xray import XRayMeasurement

# -- builders ---------------------------------------------------------------------------------


def quality(psnr: float = 40.0, max_error: int = 1, exact: float = 0.9) -> ImageQuality:
    if math.isinf(psnr):
        return ImageQuality(math.inf, 0, 0.0, 1.0, 100, 0)
    return ImageQuality(psnr, max_error, 0.1, exact, 100, 7)


def frame(bytes_per_image: int, *, b: int = 42, channels: int = 3, k: int = 3) -> FrameBytes:
    return FrameBytes("x", k, k, 10, 10, (bytes_per_image,) * k, 1, b, channels)


def timing(name: str, ms: float, *, p10: float | None = None, p90: float | None = None) -> Timing:
    s = ms / 1e3
    lo = s if p10 is None else p10 / 1e3
    hi = s if p90 is None else p90 / 1e3
    return Timing(name, (lo, s, hi), s, lo, hi, lo, hi, 1.0)


def mpvr_point(d: int, f: int, psnr: float, *, max_error: int = 1, theorem1: bool = True):
    q = quality(psnr, max_error)
    # the overhead depends on d + f only, as in the real sweep
    return SweepPoint(
        "mpvr", f"d={d}, f={f}", {"d": d, "f": f}, frame(100 * (d + f)), q, q, theorem1
    )


def sweep(
    points: list[SweepPoint], *, label: str = "cthead (Head)", rss=(), msss=()
) -> QualitySweep:
    by: dict[float, SweepPoint] = {}
    for p in points:
        cur = by.get(p.overhead)
        if cur is None or p.quality.psnr_db > cur.quality.psnr_db:
            by[p.overhead] = p
    best = tuple(by[k] for k in sorted(by))
    return QualitySweep("cthead", label, "view", tuple(points), best, (), tuple(rss), tuple(msss))


def recovery(mpvr: float, msss: float, rss: float) -> RecoveryTiming:
    def one(s: str, ms: float) -> SchemeRecovery:
        return SchemeRecovery(s, 3, 5, timing(f"{s}/k", ms), timing(f"{s}/n", 2 * ms))

    return RecoveryTiming(
        "cthead (Head)",
        "view",
        (512, 512),
        "median of 3 alternating runs",
        {"mpvr": one("mpvr", mpvr), "msss": one("msss", msss), "rss": one("rss", rss)},
    )


def verdict(tampered: bool, verified: bool, named: tuple[int, ...] = ()) -> Verdict:
    return Verdict(tampered, verified, False, named, 0, "", verdict_text(tampered, verified, named))


def case(distinct: int, v: Verdict, subsets: int = 10) -> TamperCase:
    return TamperCase(subsets, distinct, distinct > 1, (1, 2, 3), quality(), v, quality())


def tampering(*, rss_none_distinct: int = 1, all_tampered: bool = False) -> Tampering:
    schemes = {}
    for s in ("mpvr", "msss", "rss"):
        schemes[s] = {
            "none": case(rss_none_distinct if s == "rss" else 1, verdict(False, True)),
            "one": case(2, verdict(True, True, (1,)) if s != "rss" else verdict(True, False)),
            "all": case(1, verdict(all_tampered and s == "mpvr", not all_tampered or s != "mpvr")),
        }
    return Tampering("cthead (Head)", "view", (0, 60, 0), (0, 4, 0, 4), schemes)


def leak(exact: float, z: float = 0.0, guess: float = 0.1, prior: float = 0.05) -> LeakageRow:
    return LeakageRow("R", exact, 0.0, 0.01, z, exact, 8.0, guess, prior)


def attack(exact: float) -> AttackResult:
    return AttackResult(
        exact, {1: exact, 5: exact, 10: exact}, exact, (0, 0, 0), 1.0, 3.0, 2.5, 100
    )


def guess_count(coef_lo: int, t_min: int) -> GuessCount:
    return GuessCount(
        3, (coef_lo, coef_lo + 100), 2, 255, 0, 1, t_min, t_min + 5, t_min, 1, 2, 1.5, 0.5, 1 / 256
    )


def security(
    *,
    p: float = 0.5,
    z: float = 1.0,
    msss_bits: float = 2.3,
    rss_bits: float = 0.4,
    t_table: tuple[GuessCount, ...] = (),
    attacks: bool = True,
) -> Security:
    rows = lambda bits, zz=0.0: tuple(leak(bits, zz) for _ in range(3))  # noqa: E731
    num = SecurityNumbers(
        voxels=1000,
        visible_fraction=0.5,
        region="visible",
        measured_voxels=500,
        bins=16,
        permutations=5,
        uniformity={1: Uniformity(60.0, p), 5: Uniformity(61.0, p)},
        leakage={
            "mpvr": {1: rows(0.0, z), 5: rows(0.0, z)},
            "msss": {1: rows(0.0), 5: rows(msss_bits)},
            "rss": {1: rows(0.1), 5: rows(0.2)},
        },
        rss_whole_colour_exact_bits={1: 0.1, 5: rss_bits},
        t_table=t_table,
        rss_attack={(4, 5): AttackModes(attack(0.02), attack(0.1), attack(0.6))} if attacks else {},
        opacity=OpacityStats(0.5, 0.2, 0.3),
        summary={"mpvr": "uniform", "msss": "leaks", "rss": "leaks less"},
    )
    checks = BruteForceChecks(10, (), 4, (), 120, ((2, (0, 15), 15),))
    return Security("cthead (Head)", "view", num, checks, True, True)


def dataset_info(max_samples: int = 400) -> DatasetInfo:
    return DatasetInfo(
        "cthead", "cthead (Head)", "cthead", "Head", "f", None, (256, 256, 113), ">u2", 16,
        100, (0.0, 3272.0), (1.0, 1.0, 2.0), "ct-bone", 0.3, 10, "", 1.0, max_samples,
    )  # fmt: skip


def pictures(mpvr_error: int = 1) -> PicturesOfDataset:
    def sq(s: str, q: ImageQuality) -> SchemeQuality:
        return SchemeQuality(s, "p", 3, 5, q, q, True, "verified")

    return PicturesOfDataset(
        "cthead",
        "cthead (Head)",
        "view",
        {
            "mpvr": sq("mpvr", quality(50.0, mpvr_error, 0.99)),
            "msss": sq("msss", quality(math.inf)),
            "rss": sq("rss", quality(45.0, 1, 0.95)),
        },
    )


def results(**kw: object) -> Results:
    base: dict[str, object] = dict(
        config=EvalConfig.tiny(data_dir=Path("/nowhere")),
        environment=Environment(
            "cpu",
            2,
            2,
            "g++ 12.2.0, OpenMP 201511, kernels avx512",
            "3.11",
            "2",
            None,
            "linux",
            None,
            None,
            "now",
        ),
        head="cthead",
        datasets={},
        pictures={},
        views=None,
        tampering=None,
        quality={},
        cost=Cost(),
        security=None,
        elapsed_s=1.0,
        load_at_end=None,
    )
    base.update(kw)
    return Results(**base)  # type: ignore[arg-type]


# -- (d, f) ------------------------------------------------------------------------------------


def test_df_five_five_beats_four_six_at_the_same_overhead():
    pts = [mpvr_point(4, 6, 40.0), mpvr_point(5, 5, 43.5), mpvr_point(2, 3, 38.0)]
    text = prose.mpvr_df({"cthead": sweep(pts)})
    assert text is not None
    assert "the split d=5, f=5 gives a higher PSNR on 1 of 1 data sets" in text
    assert "43.50 dB against 40.00 dB" in text
    # (2, 3) keeps the error ≤ 1 under Theorem 1 and is cheaper
    assert "The cheapest setting that keeps the max error ≤ 1" in text and "is d=2, f=3" in text


def test_df_default_is_best_and_nothing_cheaper_works():
    pts = [mpvr_point(4, 6, 44.0), mpvr_point(5, 5, 40.0), mpvr_point(2, 3, 20.0, max_error=9)]
    text = prose.mpvr_df({"cthead": sweep(pts)})
    assert text is not None
    assert "no other split gives a higher PSNR" in text and "the split" not in text
    assert "No cheaper setting keeps the max error ≤ 1" in text


def test_df_no_setting_within_the_bound():
    pts = [mpvr_point(4, 6, 44.0, theorem1=False), mpvr_point(2, 3, 20.0, max_error=9)]
    text = prose.mpvr_df({"cthead": sweep(pts)})
    assert text is not None and "No measured setting keeps the max error ≤ 1" in text


def test_df_without_the_default_in_the_sweep_says_nothing():
    assert prose.mpvr_df({"cthead": sweep([mpvr_point(2, 3, 30.0)])}) is None
    assert prose.mpvr_df({}) is None


# -- timing notes ------------------------------------------------------------------------------


def test_noisy_note_only_above_the_spread_threshold():
    calm = [timing("plain", 10.0, p10=9.0, p90=12.0), timing("mpvr", 20.0, p10=19.0, p90=25.0)]
    assert prose.noisy_timing_note(calm) == ""
    busy = [*calm, timing("rss", 10.0, p10=5.0, p90=15.0)]
    note = prose.noisy_timing_note(busy)
    assert "**Noisy:** p90/p10 reaches 3.0" in note
    assert prose.noisy_timing_note([timing("zero", 0.0)]) == ""  # no p10 > 0: no claim


def test_vtk_note_missing():
    rt = RenderTiming("b", "bonsai", "bonsai", "v", 2, "how", {}, None, "VTK not enabled")
    assert prose.vtk_note(rt) == " VTK not enabled: no VTK comparison."


# -- computation cost, whatever the order ----------------------------------------------------


def test_cost_paper_order():
    text = prose.computation_cost(recovery(mpvr=20.0, msss=5.0, rss=10.0))
    assert text is not None
    assert "High (SR-MPVR 132 ms) > Moderate (SR-RSS 34 ms) > Low (SR-MSSS 29 ms)" in text
    assert "fastest to slowest SR-MSSS < SR-RSS < SR-MPVR" in text
    assert "SR-MPVR is the most expensive, as in the paper" in text
    assert "it costs 4.0× SR-MSSS against 4.6× in the paper" in text
    assert "SR-MSSS is cheaper than SR-RSS, as in the paper." in text


def test_cost_mpvr_cheapest_and_rss_cheaper_than_msss():
    text = prose.computation_cost(recovery(mpvr=2.0, msss=10.0, rss=4.0))
    assert text is not None
    assert "fastest to slowest SR-MPVR < SR-RSS < SR-MSSS" in text
    assert "SR-MPVR is not the most expensive here, unlike the paper" in text
    assert "as in the paper:" not in text
    assert "SR-RSS is cheaper than SR-MSSS" in text


def test_cost_close_medians_are_not_ranked():
    # SR-MPVR 11 ms just below SR-RSS 12 ms: within 50 %, no claim either way
    text = prose.computation_cost(recovery(mpvr=11.0, msss=4.0, rss=12.0))
    assert text is not None
    assert "SR-MPVR and SR-RSS are within 9 % of each other" in text
    assert "unlike the paper" not in text
    text = prose.computation_cost(recovery(mpvr=30.0, msss=10.0, rss=12.0))
    assert text is not None and "SR-MSSS and SR-RSS are within 20 % of each other" in text
    assert prose.computation_cost(None) is None


# -- security ----------------------------------------------------------------------------------


def test_security_agrees_and_msss_leaks_more():
    tt = (guess_count(300, 400), guess_count(10, 50))
    text = prose.security_paragraph(security(t_table=tt))
    assert text is not None
    assert "SR-MPVR agrees with the paper" in text and "χ² p ≥ 0.5" in text
    assert "(holds for every share in section 6.3)" in text  # only a_i > 256 counts
    assert "2.30 bits per channel for x = 5 (log2 5 = 2.32)" in text
    assert "SR-MSSS leaks more than SR-RSS here, the reverse of Table 2's order" in text
    assert "blind, they get at most 2.0 %" in text and "palette of colours in use" in text
    assert "60 %" in text


def test_security_failing_uniformity_and_order_as_in_table2():
    tt = (guess_count(300, 100),)
    text = prose.security_paragraph(
        security(p=1e-5, msss_bits=0.1, rss_bits=0.4, t_table=tt, attacks=False)
    )
    assert text is not None
    assert "SR-MPVR's shares should be uniform" in text and "look at section 6" in text
    assert "(does not hold for every share in section 6.3)" in text
    assert "SR-RSS leaks at least as much as SR-MSSS here, Table 2's order" in text
    assert "Two SR-RSS datacenters" not in text
    # a large |z| alone fails the check too
    text = prose.security_paragraph(security(z=8.0))
    assert text is not None and "|z| up to 8.0" in text
    text = prose.security_paragraph(security())
    assert text is not None and "not evaluated" in text
    assert prose.security_paragraph(None) is None


# -- tampering ---------------------------------------------------------------------------------


def test_verdict_words():
    assert verdict_text(False, True, ()) == "verified"
    assert verdict_text(False, False, ()) == "not verified"
    assert verdict_text(True, True, (1,)) == "corrected, named [1]"
    assert verdict_text(True, False, (2,)) == "detected, named [2]"
    assert verdict_text(True, False, ()) == "detected, not attributed"


def test_k_subset_false_alarm_note():
    assert prose.subset_false_alarms(tampering()) is None
    note = prose.subset_false_alarms(tampering(rss_none_distinct=4))
    assert note is not None
    assert "for SR-RSS the 10 subsets give 4 different images **without any tampering**" in note
    assert "SR-MPVR" not in note and "SR-MSSS" not in note


def test_integrity_paragraph():
    text = prose.integrity(tampering(rss_none_distinct=4))
    assert text is not None
    assert "with share 1 tampered its verdict is 'corrected, named [1]'" in text
    assert "As the paper says, no client can notice it" in text
    assert "For the lossy SR-RSS the paper's own test misfires" in text
    text = prose.integrity(tampering(all_tampered=True))
    assert text is not None
    assert "SR-MPVR noticed it anyway" in text and "no client can notice" not in text
    assert "the k-subsets agree for every scheme" in text
    assert prose.integrity(None) is None


# -- quality ---------------------------------------------------------------------------------


def test_rss_rounding_branches():
    def rss_pt(g: int, worst: int, paper: int) -> SweepPoint:
        return SweepPoint("rss", f"g={g}", {"g": g}, frame(50 + g, b=20, channels=1, k=4),
                          quality(40.0, paper), quality(35.0, worst))  # fmt: skip

    text = prose.rss_rounding([sweep([], rss=[rss_pt(1, 3, 2), rss_pt(2, 1, 1)])])
    assert text is not None
    assert "the max error at g = 1 is 3 (2 for the paper's shares {1, 2, 3, 4})" in text
    assert "it exceeds 1, as the DESIGN errata predict" in text
    assert "(max error 1, overhead" in text
    text = prose.rss_rounding([sweep([], rss=[rss_pt(1, 1, 1)])])
    assert text is not None and "stays within 1 on these images" in text
    assert text.endswith("sharecast's default is g = 2.")
    assert prose.rss_rounding([sweep([], rss=[rss_pt(2, 1, 1)])]) is None


def test_msss_precision_branches():
    def msss_pt(prec: int, q: ImageQuality) -> SweepPoint:
        return SweepPoint("msss", f"float{prec}", {"precision": prec}, frame(prec, b=prec), q, q)

    fb = FrameBytesOfView("l", (10, 10), {"msss": SchemeBytes("p", frame(64, b=64), frame(64))})
    lossy = [sweep([], msss=[msss_pt(32, quality(45.0, 2, 0.97)), msss_pt(64, quality(math.inf))])]
    text = prose.msss_precision(lossy, fb)
    assert text is not None
    assert "differs from the plain one by up to 2 (exact pixels ≥ 97.00 %)" in text
    assert "float64: identical to the plain image on every subset and data set" in text
    exact = [sweep([], msss=[msss_pt(32, quality(math.inf)), msss_pt(64, quality(math.inf))])]
    text = prose.msss_precision(exact, fb)
    assert text is not None and "float32 rounding did not flip a floor" in text
    assert prose.msss_precision(exact, None) is None


def test_mpvr_quality_ray_lengths():
    r = results(datasets={"cthead": dataset_info(400)}, pictures={"cthead": pictures()})
    text = prose.mpvr_quality(r)
    assert text is not None
    assert "lossy by at most one level, as the theorem says" in text
    assert "at most 400 samples, within the premise and within Theorem 1's 7000" in text
    r = results(datasets={"cthead": dataset_info(9000)}, pictures={"cthead": pictures(3)})
    text = prose.mpvr_quality(r)
    assert text is not None
    assert "an error of 3 levels, beyond the theorem's bound" in text
    assert "beyond the premise and beyond Theorem 1's 7000" in text


# -- the whole report from typed results --------------------------------------------------------


def test_report_renders_from_hand_built_results(tmp_path):
    r = results(
        datasets={"cthead": dataset_info()},
        pictures={"cthead": pictures()},
        tampering=tampering(rss_none_distinct=3),
        quality={"cthead": sweep([mpvr_point(4, 6, 40.0), mpvr_point(5, 5, 42.0)])},
        cost=Cost(recovery=recovery(20.0, 5.0, 10.0)),
        security=security(),
    )
    md = render_report(r, {}, tmp_path, ["step: 1.0 s"])
    for heading in ("## Headline", "## 3. Tampering", "## 5. Cost", "## 7. Table 2, measured"):
        assert heading in md
    assert "without any tampering" in md and "**Computation cost.**" in md
    assert "**Security.**" in md and "the split d=5, f=5" in md
    doc = json.loads(json.dumps(to_jsonable(r)))
    assert doc["pictures"]["cthead"]["schemes"]["msss"]["from_k"]["psnr_db"] is None
    assert doc["security"]["numbers"]["rss_attack"]["4,5"]["palette"]["exact"] == 0.6


def test_nothing_measured_leaves_only_the_errata():
    paragraphs = prose.disagreements(results())
    assert paragraphs == [prose.ERRATA]


@pytest.mark.parametrize("value, text", [(math.inf, "∞ (identical)"), (41.234, "41.23 dB")])
def test_psnr_text(value, text):
    assert prose.psnr_text(value) == text


# -- sections 8 and 9: the X-ray mode, the gallery, the jitter ---------------------------------


def xray_m(
    name: str = "cthead",
    *,
    max_error: float = 3e-6,
    bound: float = 4e-3,
    p: float = 0.5,
    xray_ms: float = 120.0,
    plain_ms: float = 100.0,
    mpvr_ms: float = 60.0,
) -> XRayMeasurement:
    return XRayMeasurement(
        name, 64, max_error, bound, 60.0, p, 129.1, 129,
        {"xray": xray_ms / 1e3, "plain ray sum": plain_ms / 1e3, "mpvr": mpvr_ms / 1e3},
    )  # fmt: skip


def test_xray_within_the_bound_and_meets_the_target():
    text = prose.xray_verdict(xray_m(xray_ms=120.0, plain_ms=100.0))
    assert "is within the proven bound" in text and "NOT" not in text
    assert "passes the χ² uniformity test" in text
    assert "1.20× the plain float ray sum, which meets the 1.5× target" in text
    assert "2.00× the SR-MPVR share render" in text


def test_xray_outside_the_bound_and_misses_the_target():
    text = prose.xray_verdict(xray_m(max_error=5e-3, p=0.001, xray_ms=160.0, plain_ms=100.0))
    assert "is NOT within the proven bound" in text and "a defect" in text
    assert "FAILS the χ² uniformity test" in text
    assert "1.60× the plain float ray sum, which misses the 1.5× target" in text


def test_xray_section_rendered_from_hand_built_measurements(tmp_path):
    r = results(xray=(xray_m("cthead"), xray_m("bonsai", max_error=1.0, bound=0.5)))
    md = render_report(r, {}, tmp_path, [])
    sec = md[md.index("## 8. Fully hidden mode") :]
    assert "**cthead** (64²): the recovered ray sum is within the proven bound" in sec
    assert "**bonsai** (64²): the recovered ray sum is NOT within the proven bound" in sec
    assert "| cthead | 64² | 3.00e-06 | 4.00e-03 |" in sec
    doc = json.loads(json.dumps(to_jsonable(r)))
    assert doc["xray"][0]["within_bound"] is True and doc["xray"][1]["within_bound"] is False
    assert doc["xray"][0]["ratio_plain"] == pytest.approx(1.2)
    assert "pictures" not in doc["xray"][0]


def test_xray_gallery_jitter_not_measured(tmp_path):
    md = render_report(results(xray_missing="bonsai not found in /nowhere"), {}, tmp_path, [])
    assert "## 8. Fully hidden mode" in md and "Not measured: bonsai not found in /nowhere." in md
    assert "The gallery was not measured" in md and "jitter before/after was not measured" in md


def gallery_of(missing: tuple[str, ...] = ()) -> Gallery:
    e = GalleryEntry("bucky", "bucky/b.raw", (32, 32, 32), "uint8", (1, 1, 1), "ct-cardiac",
                     "+z", 0.2, 0.5)  # fmt: skip
    f = GalleryEntry("cthead", "cthead/c.raw.gz", (256, 256, 113), "uint16", (1, 1, 2),
                     "ct-bone", "-z", 0.3, 1.5)  # fmt: skip
    return Gallery(160, 30.0, 15.0, (e, f), missing)


def test_gallery_sentence_all_or_some():
    assert prose.gallery_sentence(gallery_of()).startswith("All 2 data sets of the shared")
    some = prose.gallery_sentence(gallery_of(("fuel",)))
    assert some.startswith("2 of the 3 data sets") and "(absent: fuel)" in some
    assert "longest: cthead, 1.5 s" in some and "2.0 s in all" in some


def test_jitter_sentence_changed_or_not():
    rows = (
        JitterRow("cthead", None, "cthead, default step", 0.25, 0.5, 40),
        JitterRow("bucky", 3.0, "bucky, step 3", 0.0, 0.0, 0),
    )
    text = prose.jitter_sentence(JitterComparison(96, rows, ()))
    assert "cthead, default step: 25.0 % of the pixels change (mean |Δ| 0.50, max 40" in text
    assert "bucky, step 3: no pixel changes" in text and "at 96²" in text
