"""``sharecast evaluate`` on tiny inputs (phantom 32³, 64² images, two sweep points): the
report and every figure are written, and the numbers in them are consistent."""

from __future__ import annotations

import io
import json
import math
import re
import statistics
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sharecast.cli import main
from sharecast.eval import EvalConfig, evaluate
from sharecast.eval.datasets import DATASETS, load_dataset
from sharecast.eval.metrics import compare_images, format_psnr, psnr
from sharecast.eval.overhead import formula_bits, measure_frame, overhead
from sharecast.eval.report.markdown import table
from sharecast.eval.timing import compare
from sharecast.schemes.files import encode_image


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> tuple[Path, dict, str]:
    out = tmp_path_factory.mktemp("report")
    assert main(["evaluate", "--tiny", "--quiet", "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    return out, res, (out / "REPORT.md").read_text()


# -- helpers, known answers -------------------------------------------------------------------


def test_psnr_known_answers():
    a = np.zeros((2, 2, 3), dtype=np.uint8)
    assert psnr(a, a) == math.inf and format_psnr(psnr(a, a)) == "∞ (identical)"
    b = a.copy()
    b[0, 0, 0] = 1  # MSE = 1/12 → PSNR = 10·log10(255²·12) = 10·log10(780300) = 58.9226 dB
    assert psnr(b, a) == pytest.approx(58.92262, abs=1e-4)
    b[1, 1, 2] = 255  # MSE = (1 + 255²)/12
    assert psnr(b, a) == pytest.approx(10 * math.log10(255**2 * 12 / (1 + 255**2)))
    q = compare_images(b, a, np.array([[1.0, 0.0], [0.0, 0.5]]))
    assert (q.max_error, q.differing_values, q.covered_pixels) == (255, 2, 2)
    assert q.exact_pixels == 0.0 and not q.identical


def test_overhead_matches_the_paper_formula():
    # paper 7.2.2: (3bk - 24)/32 with b = 42, k = 3 → 11.06; float32 → 8.25; 4·20 + 8 → 1.75
    assert formula_bits(3, 42, 3) == 386 and overhead(386) == pytest.approx((3 * 42 * 3 - 24) / 32)
    assert overhead(formula_bits(3, 32, 3)) == pytest.approx(8.25)
    assert overhead(formula_bits(1, 20, 4)) == pytest.approx(1.75)


def test_alternate_interleaves_and_takes_medians():
    calls: list[str] = []
    ticks = iter(range(1000))
    cands = {"a": lambda: calls.append("a"), "b": lambda: calls.append("b")}
    t = compare(cands, runs=3, warmup=1, clock=lambda: float(next(ticks)))
    assert calls == ["a", "b"] * 4
    assert t["a"].times == (1.0,) * 3 and t["a"].ratio == 1.0 and t["b"].ratio == 1.0


def test_markdown_table_escapes_and_checks():
    t = table(["x", "y"], [["a|b", 1]])
    assert t.splitlines()[2] == "| a\\|b | 1 |"
    with pytest.raises(ValueError):
        table(["x", "y"], [[1]])


def test_missing_data_falls_back_to_the_phantom(tmp_path):
    ds = load_dataset(DATASETS["bucky"], tmp_path / "nowhere", phantom_size=16)
    assert ds.fallback and "not found" in ds.fallback and ds.volume.shape == (16, 16, 16)
    assert "phantom" in ds.label and ds.preset_name == "colour-coded"


# -- the report -------------------------------------------------------------------------------


def test_report_and_every_figure_written(report):
    out, res, md = report
    for heading in (
        "## Headline",
        "## 1. Data sets",
        "## 2. Pictures",
        "## 3. Tampering",
        "## 4. Quality against overhead",
        "## 5. Cost",
        "## 6. Security",
        "## 7. Table 2, measured",
        "## 8. Fully hidden mode",
        "## 9. Every data set",
    ):
        assert heading in md, heading
    # tiny: the phantom stands in, so the sections on the real files say they were not run
    assert "Not measured: the phantom stands in for every data set" in md
    assert res["xray"] is None and res["gallery"] is None and res["jitter"] is None
    linked = set(re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", md))
    written = {p.name for p in out.glob("*.png")}
    expected = {
        "fig2a_head_schemes.png",
        "fig2b_mpvr_datasets.png",
        "fig2c_head_views.png",
        "fig3_tamper_mpvr.png",
        "fig3_tamper_msss.png",
        "fig3_tamper_rss.png",
        "fig4_quality_overhead.png",
        "fig5_cost.png",
        "fig6_security.png",
    }
    assert expected <= written and linked == written
    for name in written:
        with Image.open(out / name) as im:
            assert im.size[0] >= 300 and im.size[1] >= 200, name
            assert np.asarray(im.convert("L")).std() > 5, f"{name} looks blank"
    assert "phantom" in md and "not found" not in md  # tiny: phantom requested, said so
    for d in res["datasets"].values():
        assert d["fallback"]


def _qualities(node):
    """Every ImageQuality dict anywhere in the results."""
    if isinstance(node, dict):
        if {"psnr_db", "differing_values", "identical"} <= set(node):
            yield node
        for v in node.values():
            yield from _qualities(v)
    elif isinstance(node, list):
        for v in node:
            yield from _qualities(v)


def test_psnr_is_infinite_exactly_when_images_are_equal(report):
    _, res, md = report
    qs = list(_qualities(res))
    assert len(qs) > 50
    assert any(q["identical"] for q in qs) and any(not q["identical"] for q in qs)
    for q in qs:
        equal = q["differing_values"] == 0
        assert (q["psnr_db"] is None) == equal == q["identical"] == (q["max_error"] == 0)
        if not equal:
            assert math.isfinite(q["psnr_db"]) and q["psnr_db"] > 0
    # SR-MSSS at float64 is identical to the plain image: the report says ∞ (identical)
    assert all(d["schemes"]["msss"]["from_k"]["identical"] for d in res["pictures"].values())
    assert "∞ (identical)" in md


def _frames(res):
    b = res["cost"]["bytes"]["schemes"]
    for s in b.values():
        yield s["fast"]
        yield s["verify"]
    for d in res["quality"].values():
        for key in ("mpvr", "rss", "msss"):
            for p in d[key]:
                yield p["frame"]
                assert p["overhead"] == pytest.approx(p["frame"]["overhead"])


def test_overheads_follow_from_the_measured_bytes(report):
    _, res, md = report
    frames = list(_frames(res))
    for f in frames:
        pixels = f["width"] * f["height"]
        assert f["total_bytes"] == sum(f["image_bytes"])
        assert f["bits_per_pixel"] == pytest.approx(8 * f["total_bytes"] / pixels)
        assert f["overhead"] == pytest.approx(f["bits_per_pixel"] / 32 - 1)
        # the formula accounts for everything but headers and digests (< 1 KiB per image)
        assert 0 < f["extra_bytes"] < 1024 * f["images"]
    b = res["cost"]["bytes"]["schemes"]
    assert (b["mpvr"]["fast"]["b"], b["mpvr"]["fast"]["formula_bits"]) == (42, 3 * 42 * 3 + 8)
    assert (b["msss"]["fast"]["b"], b["msss"]["fast"]["formula_bits"]) == (64, 3 * 64 * 3 + 8)
    assert (b["rss"]["fast"]["b"], b["rss"]["fast"]["formula_bits"]) == (23, 4 * 23 + 8)
    for s in ("mpvr", "msss", "rss"):
        assert f"{b[s]['fast']['overhead']:.2f}×" in md


def test_measured_bytes_are_the_wire_encoding():
    """measure_frame counts exactly what encode_image produces (opacity once)."""
    from sharecast.classify import classify
    from sharecast.render import Geometry, orbit
    from sharecast.schemes import default_params, render_share, share_volume
    from sharecast.volume import shepp_logan_phantom

    rgba = classify(shepp_logan_phantom(16), "colour-coded")
    g = Geometry.of(rgba)
    cam = orbit(g.shape, g.spacing, g.origin, width=24, height=20)
    imgs = [render_share(sv, cam) for sv in share_volume(rgba, default_params("mpvr"))]
    f = measure_frame(imgs[:3])
    want = [
        len(encode_image(imgs[0])),
        *(len(encode_image(im, with_opacity=False)) for im in imgs[1:3]),
    ]
    assert list(f.image_bytes) == want and f.pixels == 480


def test_tampering_verdicts(report):
    _, res, _ = report
    t = res["tampering"]["schemes"]
    for s in ("mpvr", "msss", "rss"):
        assert not t[s]["none"]["sharecast"]["tampered"] and t[s]["none"]["sharecast"]["verified"]
        assert t[s]["one"]["sharecast"]["tampered"] and t[s]["two"]["sharecast"]["tampered"]
    for s in ("mpvr", "msss"):  # exact schemes: untouched subsets agree; one liar is named
        assert t[s]["none"]["distinct_images"] == 1
        one = t[s]["one"]["sharecast"]  # corrected (under the stated assumption), not verified
        assert one["named"] == [1] and one["corrected"] and not one["verified"]
        assert "under the assumption that at most 1 datacenter is faulty" in one["summary"]
        assert t[s]["one"]["sharecast_quality"]["max_error"] <= 1
        assert t[s]["all"]["distinct_images"] == 1  # the homomorphic shift fools subsets
        assert t[s]["all"]["detected_by_subsets"] is False
    # (3, 4, 5): the residuals detect only; a value beyond what share 1 can hold proves it
    assert t["rss"]["one"]["sharecast"]["named"] in ([], [1])


def test_sweep_and_defaults_are_consistent(report):
    _, res, _ = report
    for d in res["quality"].values():
        assert all(c["identical"] for c in d["mpvr_checks"])
        labels = {p["label"] for p in d["mpvr"]}
        assert labels == {"d=2, f=3", "d=4, f=6"}
        assert [p["setting"]["g"] for p in d["rss"]] == [1, 2]
        # more rounding digits cost more bytes
        ov = [p["overhead"] for p in d["rss"]]
        assert ov == sorted(ov) and ov[0] < ov[1]
        default = next(p for p in d["mpvr"] if p["label"] == "d=4, f=6")
        assert default["theorem1"] and default["quality"]["max_error"] <= 1
    pq = res["pictures"]
    for d in pq.values():
        s = d["schemes"]
        assert s["mpvr"]["from_k"]["max_error"] <= 1 and s["rss"]["from_k"]["max_error"] <= 1


def test_sparse_share_bytes_per_nonzero_voxel(report):
    """5.3 states what one datacenter stores per voxel with opacity > 0 (sparse share files):
    the count matches the data set's own 8-bit opacity, and the bytes lie between what
    those voxels alone must carry and the dense share volume."""
    from sharecast.classify import opacity_u8

    _, res, md = report
    assert "sparse share file" in md and "bytes / voxel with opacity > 0" in md
    for name, c in res["cost"]["creation"].items():
        ds = load_dataset(DATASETS[name], Path("/nonexistent"), phantom_size=32)
        nonzero = int((opacity_u8(ds.rgba.alpha) > 0).sum())
        assert 0 < nonzero < c["voxels"]
        for s, d in c["schemes"].items():
            assert d["nonzero_voxels"] == nonzero and d["sparse_brick"] == 32
            # at least the 8-bit opacity, and the packed uniform shares mod q (42 bits each)
            # or the 16-bit ramp share per voxel
            bits = {"mpvr": 3 * 42 + 8, "msss": 8, "rss": 16 + 8}[s]
            assert nonzero * bits / 8 < d["sparse_bytes"] <= d["share_volume_bytes"] + 4096, s


def test_timings_are_medians_of_the_stated_runs(report):
    _, res, _ = report
    runs = res["config"]["recovery_runs"]
    rec = res["cost"]["recovery"]["schemes"]
    for s in rec.values():
        for key in ("from_k", "verified_n"):
            tm = s[key]
            assert len(tm["times"]) == runs
            assert tm["median"] == pytest.approx(statistics.median(tm["times"]))
    for r in res["cost"]["render"].values():
        plain = r["timings"]["plain"]["median"]
        for tm in r["timings"].values():
            assert tm["ratio"] == pytest.approx(tm["median"] / plain)


def test_security_section(report):
    _, res, md = report
    sec = res["security"]
    assert sec["checks"]["eq20_mismatches"] == [] and sec["checks"]["guess_mismatches"] == []
    assert sec["checks"]["eq20_cases"] == 2 * 5 * 120
    assert sec["opacity_images_identical"] and sec["opacity_equals_plain"]
    num = sec["numbers"]
    assert set(num["leakage"]) == {"mpvr", "msss", "rss"}
    assert all(0.0 <= u["p"] <= 1.0 for u in num["uniformity"].values())
    # SR-MSSS share x reveals C mod x: about log2(5) bits for x = 5 (exact value, any volume
    # whose colours are spread over many residues)
    assert max(c["exact_bits"] for c in num["leakage"]["msss"]["5"]) > 1.5
    assert all(c["exact_bits"] == 0.0 for c in num["leakage"]["mpvr"]["1"])
    for s in ("mpvr", "msss", "rss"):
        assert num["summary"][s] in md


def test_single_dataset_without_vtk_says_so(tmp_path, monkeypatch):
    from rich.console import Console

    import sharecast.eval.measure.cost as cost_mod
    import sharecast.eval.run as run_mod

    monkeypatch.setattr(cost_mod, "vtk_version", lambda: None)
    monkeypatch.setattr(run_mod, "vtk_version", lambda: None)
    buf = io.StringIO()
    cfg = EvalConfig.tiny(datasets=("cthead",), data_dir=tmp_path / "absent", force_phantom=False)
    path = evaluate(tmp_path / "rep", cfg, progress=True, console=Console(file=buf, width=120))
    md = path.read_text()
    assert "VTK not installed" in md and "data file not found" in md
    assert "Not measured: cthead, bonsai not found in" in md
    assert "The gallery was not measured" in md
    assert "cthead: share creation" in buf.getvalue()


DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
SMALL = ("bucky/bucky_32x32x32_uint8.raw", "headmrvolume/headmrvolume_48x62x42_uint8.raw")


@pytest.mark.skipif(
    not all((DATA / f).is_file() for f in SMALL), reason="../shared/data is not available"
)
def test_gallery_and_jitter_on_the_small_real_files(tmp_path):
    """The gallery and the jitter before/after on a folder holding two small real files:
    they render those, name the absent ones, and draw their figures."""
    from sharecast.eval.measure import gallery, jitter
    from sharecast.eval.report import gallery as gallery_report

    for f in SMALL:
        (tmp_path / f).parent.mkdir(parents=True)
        (tmp_path / f).write_bytes((DATA / f).read_bytes())
    gal, gimgs = gallery.gallery(tmp_path, 48)
    assert gal is not None and [e.name for e in gal.entries] == ["bucky", "headmrvolume"]
    assert len(gal.missing) == len(gallery.GALLERY) - 2 and "cthead" in gal.missing
    assert gal.entries[1].dims == (48, 62, 42) and gal.entries[1].spacing == (4.0, 4.0, 4.0)
    for e in gal.entries:
        img = gimgs[gallery.image_key(e.name)]
        assert img.shape == (48, 48, 3) and img.std() > 5, e.name  # the volume is in view
    jit, jimgs = jitter.jitter(tmp_path, 48)
    assert jit is not None and [r.name for r in jit.rows] == ["headmrvolume"]
    assert jit.missing == ("cthead",)
    row = jit.rows[0]
    off = jimgs[jitter.image_key(row.name, row.step, "off")]
    on = jimgs[jitter.image_key(row.name, row.step, "on")]
    changed = float(np.any(off != on, axis=-1).mean())
    assert row.changed_pixels == pytest.approx(changed) and changed > 0  # the jitter acts
    from sharecast.eval.config import EvalConfig as Cfg
    from sharecast.eval.results import Cost, Results

    r = Results(Cfg.tiny(), None, "cthead", {}, {}, None, None, {}, Cost(), None, 0.0, None,
                gallery=gal, jitter=jit)  # type: ignore[arg-type]  # fmt: skip
    figs = gallery_report.figures(r, {**gimgs, **jimgs}, tmp_path)
    with Image.open(figs["gallery"]) as im:
        assert im.size == (4 * 48, 48 + 16)
    with Image.open(figs["jitter"]) as im:
        assert im.size == (4 * 48, 48 + 18)
    md = gallery_report.write(r, figs, tmp_path)
    assert "2 of the 12 data sets" in md and "fig9a_gallery.png" in md
    assert "headmrvolume, default step:" in md and "fig9b_jitter_before_after.png" in md
