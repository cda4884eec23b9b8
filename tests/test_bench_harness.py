"""The benchmark harness (benchmarks/_harness.py): alternation, statistics, output, memory.

Timing logic is checked with fake callables and an injected fake clock, so every expected
number is exact and comes from hand computation, never from a measured time.
"""

from __future__ import annotations

import functools
import importlib
import io
import json
import operator
import os
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
if str(BENCH) not in sys.path:  # the spawned child of peak_rss_child must import it too
    # at the END: benchmarks/distributed.py must not shadow the ``distributed`` package
    sys.path.append(str(BENCH))
H = importlib.import_module("_harness")


class FakeClock:
    """A clock that only moves when a fake candidate 'works' for a given duration."""

    def __init__(self) -> None:
        self.now = 100.0
        self.reads = 0

    def __call__(self) -> float:
        self.reads += 1
        return self.now


def fake(name: str, durations: list[float], clock: FakeClock, log: list[str]):
    """A candidate that logs its name and advances the clock by the next duration."""
    it = iter(durations)

    def run() -> None:
        log.append(name)
        clock.now += next(it)

    return run


def test_alternation_order_warmup_then_rounds():
    clock, log = FakeClock(), []
    cands = {
        "A": fake("A", [1.0] * 5, clock, log),
        "B": fake("B", [2.0] * 5, clock, log),
        "C": fake("C", [3.0] * 5, clock, log),
    }
    cmp = H.compare(cands, runs=3, warmup=2, clock=clock)
    assert log == ["A", "B", "C"] * 5  # 2 warm-up rounds + 3 timed rounds, A B C each
    assert list(cmp.order) == log
    assert [t.name for t in cmp.timings] == ["A", "B", "C"]
    # the clock is read only around timed calls: two reads per timed call, none in warm-up
    assert clock.reads == 2 * 3 * 3
    assert cmp.runs == 3 and cmp.warmup == 2


def test_warmup_calls_are_not_timed():
    clock, log = FakeClock(), []
    # the warm-up call takes 50 s (a numba compilation, say); it must not show anywhere
    cands = {
        "A": fake("A", [50.0, 1.0, 1.0, 1.0], clock, log),
        "B": fake("B", [70.0, 2.0, 2.0, 2.0], clock, log),
    }
    cmp = H.compare(cands, runs=3, warmup=1, clock=clock)
    assert cmp["A"].times == (1.0, 1.0, 1.0)
    assert cmp["B"].times == (2.0, 2.0, 2.0)


def test_median_spread_and_ratio_by_hand():
    clock, log = FakeClock(), []
    a = [0.30, 0.10, 0.20, 0.50, 0.40]  # sorted 0.1 .. 0.5, median 0.3
    b = [
        0.90,
        0.60,
        0.75,
        0.30,
        1.20,
    ]  # sorted 0.3 0.6 0.75 0.9 1.2, median 0.75
    cands = {
        "anchor": fake("anchor", [9.0] + a, clock, log),
        "cand": fake("cand", [9.0] + b, clock, log),
    }
    cmp = H.compare(cands, runs=5, warmup=1, clock=clock)
    an, ca = cmp.anchor, cmp["cand"]
    assert an.name == "anchor" and an.ratio == 1.0
    assert an.times == pytest.approx(tuple(a))  # recorded in call order
    assert an.median == pytest.approx(0.3)
    assert ca.median == pytest.approx(0.75)
    assert ca.ratio == pytest.approx(0.75 / 0.3)  # = 2.5
    # p10 with n = 5: h = 0.4 → x0 + 0.4 (x1 − x0); p90: h = 3.6 → x3 + 0.6 (x4 − x3)
    assert an.p10 == pytest.approx(0.1 + 0.4 * 0.1)
    assert an.p90 == pytest.approx(0.4 + 0.6 * 0.1)
    assert ca.p10 == pytest.approx(0.3 + 0.4 * 0.3)
    assert ca.p90 == pytest.approx(0.9 + 0.6 * 0.3)
    assert (ca.min, ca.max) == pytest.approx((0.3, 1.2))


def test_even_number_of_runs_median_is_mean_of_middle_pair():
    clock, log = FakeClock(), []
    cands = {"A": fake("A", [4.0, 1.0, 3.0, 2.0], clock, log)}
    cmp = H.compare(cands, runs=4, warmup=0, clock=clock)
    assert cmp.anchor.median == pytest.approx(2.5)


def test_quantile_matches_numpy_linear():
    rng = np.random.default_rng(7)
    x = rng.random(13).tolist()
    for p in (0.0, 0.1, 0.25, 0.5, 0.9, 1.0):
        assert H.quantile(x, p) == pytest.approx(float(np.quantile(x, p)))
    assert H.quantile([5.0], 0.9) == 5.0


@pytest.mark.parametrize(
    "kw, err",
    [
        ({"runs": 0}, ValueError),
        ({"runs": 2.5}, ValueError),
        ({"runs": True}, ValueError),
        ({"warmup": -1}, ValueError),
    ],
)
def test_bad_arguments(kw, err):
    with pytest.raises(err):
        H.compare({"A": lambda: None}, **kw)


def test_empty_and_non_callable():
    with pytest.raises(ValueError, match="at least one"):
        H.compare({})
    with pytest.raises(TypeError, match="'B'"):
        H.compare({"A": lambda: None, "B": 3})


def test_real_clock_smoke():
    # the default clock works; only the structure is asserted, never a time
    cmp = H.compare({"A": lambda: sum(range(100)), "B": lambda: None}, runs=3, warmup=0)
    assert len(cmp["A"].times) == 3 and all(t >= 0 for t in cmp["B"].times)


def _two_candidate_comparison():
    clock, log = FakeClock(), []
    cands = {
        "vtk": fake("vtk", [0.2, 0.2, 0.3], clock, log),
        "sharecast": fake("sharecast", [0.1, 0.1, 0.15], clock, log),
    }
    return H.compare(cands, runs=3, warmup=0, clock=clock, meta={"dataset": "x"})


def test_plain_table():
    cmp = _two_candidate_comparison()
    buf = io.StringIO()
    H.print_table(cmp, "title here", file=buf, plain=True)
    text = buf.getvalue()
    assert "title here" in text and "anchor" in text
    lines = text.splitlines()
    sc = next(ln for ln in lines if ln.startswith("sharecast"))
    assert sc.split() == ["sharecast", "100.0", "100.0", "140.0", "100.0", "150.0", "0.500"]


def test_rich_table_renders():
    cmp = _two_candidate_comparison()
    buf = io.StringIO()
    H.print_table(cmp, "rich title", file=buf)
    text = buf.getvalue()
    assert "sharecast" in text and "0.500" in text and "rich title" in text


def test_json_dump_round_trip(tmp_path):
    cmp = _two_candidate_comparison()
    path = H.dump_json(tmp_path / "sub" / "r.json", {"bonsai": cmp, "note": np.float64(1.5)})
    doc = json.loads(path.read_text())
    assert doc["bonsai"]["anchor"] == "vtk"
    assert doc["bonsai"]["meta"] == {"dataset": "x"}
    t = {d["name"]: d for d in doc["bonsai"]["timings"]}
    assert t["sharecast"]["ratio"] == pytest.approx(0.5)
    assert t["vtk"]["times"] == pytest.approx([0.2, 0.2, 0.3])
    assert doc["bonsai"]["order"] == ["vtk", "sharecast"] * 3
    assert doc["note"] == 1.5 and "python" in doc["environment"]


def test_common_parser_defaults(tmp_path):
    args = H.common_parser().parse_args(["--quick", "--json", str(tmp_path / "a.json")])
    assert args.quick and args.runs is None and args.warmup == 1
    assert args.json == tmp_path / "a.json" and args.data == H.DEFAULT_DATA


def test_traced_peak_sees_a_numpy_allocation():
    mem, out = H.traced_peak(lambda: float(np.ones(1_000_000).sum()))  # 8 MB temporary
    assert out == 1e6
    assert 8_000_000 <= mem.peak < 9_000_000
    assert mem.method == "tracemalloc"


def test_peak_rss_child_sees_a_touched_buffer():
    n = 96 << 20  # b"x" * n writes every byte, so the pages are resident
    mem, out = H.peak_rss_child(functools.partial(operator.mul, b"x", n))
    assert out is None  # not sent back unless asked
    assert mem.peak >= n * 0.9
    assert mem.total >= mem.baseline + mem.peak - 1


def test_peak_rss_child_result_and_error():
    mem, out = H.peak_rss_child(operator.add, 2, 3, return_result=True)
    assert out == 5 and mem.peak >= 0
    with pytest.raises(RuntimeError, match="ValueError"):
        H.peak_rss_child(int, "not a number")


def test_run_all_discovers_modules_with_main(tmp_path):
    run_all = importlib.import_module("run_all")
    (tmp_path / "alpha.py").write_text("def main(argv=None):\n    return 0\n")
    (tmp_path / "beta.py").write_text("def helper():\n    pass\n")  # no main(): not a benchmark
    (tmp_path / "_private.py").write_text("def main(argv=None):\n    return 0\n")
    (tmp_path / "run_all.py").write_text("def main(argv=None):\n    return 0\n")
    (tmp_path / "gamma.py").write_text("class X:\n    def main(self):\n        pass\n")
    assert run_all.discover(tmp_path) == ["alpha"]
    assert "render_vs_vtk" in run_all.discover()


def test_timing_and_environment_are_the_packages():
    """One implementation: the benchmarks time and describe the machine as ``evaluate`` does."""
    from sharecast.eval import environment, timing

    for name in ("compare", "Timing", "Comparison", "quantile", "how"):
        assert getattr(H, name) is getattr(timing, name), name
    assert H.environment is environment.environment
    env = H.environment()
    assert env.cores == os.cpu_count() and env.python
