"""A small benchmark harness: alternating A/B timing, robust statistics, tables, JSON.

Project rule: numbers come from benchmarks, not from timed tests, and every figure is
compared against an **anchor measured in the same run**. :func:`compare` calls the
candidates in turn, round after round (A B C A B C …), so slow drifts of a shared machine
(other processes, thermal state, caches) hit every candidate alike; the figure of merit is
the **median** over the rounds, with p10/p90 and min/max to show the spread, and the ratio
of each candidate's median to the anchor's (the first entry).

Statistics (all on wall times from :func:`time.perf_counter`, in seconds):

* median — :func:`statistics.median` (mean of the two middle values for an even count);
* p10 / p90 — linear interpolation between order statistics (numpy's default
  ``"linear"`` method): for sorted ``x_0 … x_{n−1}``, ``q(p) = x_⌊h⌋ + (h − ⌊h⌋)(x_⌈h⌉ − x_⌊h⌋)``
  with ``h = (n − 1)·p``;
* ratio — ``median(candidate) / median(anchor)``: below 1 the candidate is faster.

Peak memory, two tools with different scopes (choose per question):

* :func:`peak_rss_child` — runs a callable in a **fresh child process** (``spawn``). On
  Linux the child first resets its resident-set high-water mark (``echo 5 >
  /proc/self/clear_refs``), reads its current RSS (``/proc/self/statm``), calls, then reads
  its high-water mark ``VmHWM`` (``/proc/self/status``; ``ru_maxrss`` where that is missing,
  which on Linux also carries the forking parent's mark): ``peak = maxrss_after − rss_before``
  is the peak resident memory the call added on top of the interpreter and its imports.
  It sees *everything* (numpy, numba's NRT allocations inside compiled kernels, C
  libraries, threads). Where the mark cannot be reset, ``rss_before`` is replaced by
  ``ru_maxrss`` before the call, which makes ``peak`` a lower bound (``method`` says so).
  The callable and its arguments must be picklable (a module-level function, or a
  :func:`functools.partial` of one); a script that uses it needs an
  ``if __name__ == "__main__":`` guard, as ``spawn`` re-imports the main module.
* :func:`traced_peak` — :mod:`tracemalloc` peak of one call in *this* process. It sees
  Python objects and numpy array buffers (numpy reports its data allocations to
  tracemalloc) but **not** memory allocated inside numba ``njit`` code or by C libraries
  that bypass Python's allocator. Cheap, deterministic; use it for numpy pipelines.

Command-line conventions shared by every benchmark (:func:`common_parser`): ``--runs``,
``--warmup``, ``--quick``, ``--json PATH``, ``--data DIR``.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import platform
import resource
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

#: Repository root (benchmarks/ lives directly below it).
ROOT = Path(__file__).resolve().parents[1]
#: Default folder of the real data sets: ``../shared/data`` beside the repository.
DEFAULT_DATA = Path(os.environ.get("SHARECAST_DATA", ROOT.parent / "shared" / "data"))
#: Where benchmarks write figures and images (not tracked by git).
OUT_DIR = ROOT / "benchmarks" / "out"


def quantile(values: Sequence[float], p: float) -> float:
    """Quantile ``p`` ∈ [0, 1] by linear interpolation between order statistics.

    ``q(p) = x_⌊h⌋ + (h − ⌊h⌋)·(x_⌈h⌉ − x_⌊h⌋)``, ``h = (n − 1)·p`` on the sorted values
    (numpy's default method, so ``quantile(x, p) == np.quantile(x, p)``).
    """
    if not values:
        raise ValueError("quantile of an empty sequence")
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"p must be in [0, 1], got {p!r}")
    xs = sorted(float(v) for v in values)
    h = (len(xs) - 1) * p
    lo = math.floor(h)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (h - lo) * (xs[hi] - xs[lo])


@dataclass(frozen=True)
class Timing:
    """Wall times of one candidate (seconds, in the order they were taken) and their summary."""

    name: str
    times: tuple[float, ...]
    median: float
    p10: float
    p90: float
    min: float
    max: float
    ratio: float  # median / anchor median (1.0 for the anchor itself)

    @classmethod
    def of(cls, name: str, times: Sequence[float], anchor_median: float | None) -> Timing:
        """Summarise ``times``; ``anchor_median=None`` marks the anchor (ratio 1)."""
        if not times:
            raise ValueError(f"{name}: no timed runs")
        med = statistics.median(times)
        if anchor_median is None:
            ratio = 1.0
        elif anchor_median > 0:
            ratio = med / anchor_median
        else:
            ratio = math.inf if med > 0 else 1.0
        return cls(
            name,
            tuple(float(t) for t in times),
            float(med),
            quantile(times, 0.1),
            quantile(times, 0.9),
            float(min(times)),
            float(max(times)),
            float(ratio),
        )


@dataclass(frozen=True)
class Comparison:
    """The result of :func:`compare`: one :class:`Timing` per candidate, anchor first.

    ``order`` is the sequence of candidate names in the order they were called, warm-up
    calls included (``warmup_calls`` of them come first) — the evidence of alternation.
    """

    timings: tuple[Timing, ...]
    runs: int
    warmup: int
    order: tuple[str, ...]
    meta: dict = field(default_factory=dict)

    @property
    def anchor(self) -> Timing:
        return self.timings[0]

    def __getitem__(self, name: str) -> Timing:
        for t in self.timings:
            if t.name == name:
                return t
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form: every time in seconds."""
        return {
            "anchor": self.anchor.name,
            "runs": self.runs,
            "warmup": self.warmup,
            "order": list(self.order),
            "meta": dict(self.meta),
            "timings": [asdict(t) | {"times": list(t.times)} for t in self.timings],
        }


def compare(
    candidates: Mapping[str, Callable[[], object]],
    *,
    runs: int = 7,
    warmup: int = 1,
    clock: Callable[[], float] = time.perf_counter,
    meta: dict | None = None,
) -> Comparison:
    """Time the candidates alternately, round after round, and summarise.

    ``warmup`` rounds (untimed: numba compilation, caches, first-call setup) then ``runs``
    timed rounds; in each round every candidate is called once, in the mapping's order
    (A B A B … for two). The first entry is the anchor; each candidate's ``ratio`` is
    ``median(candidate) / median(anchor)``. Only the call itself is timed, with ``clock``
    read immediately before and after it (injectable for tests).
    """
    if not candidates:
        raise ValueError("compare() needs at least one candidate (the first is the anchor)")
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ValueError(f"runs must be a positive integer, got {runs!r}")
    if isinstance(warmup, bool) or not isinstance(warmup, int) or warmup < 0:
        raise ValueError(f"warmup must be a non-negative integer, got {warmup!r}")
    names = list(candidates)
    for n in names:
        if not callable(candidates[n]):
            raise TypeError(f"candidate {n!r} is not callable")
    order: list[str] = []
    for _ in range(warmup):
        for n in names:
            order.append(n)
            candidates[n]()
    times: dict[str, list[float]] = {n: [] for n in names}
    for _ in range(runs):
        for n in names:
            fn = candidates[n]
            order.append(n)
            t0 = clock()
            fn()
            t1 = clock()
            times[n].append(t1 - t0)
    anchor = Timing.of(names[0], times[names[0]], None)
    rest = [Timing.of(n, times[n], anchor.median) for n in names[1:]]
    return Comparison((anchor, *rest), runs, warmup, tuple(order), dict(meta or {}))


# ----------------------------------------------------------------------------- output


def _fmt_ms(seconds: float) -> str:
    ms = seconds * 1e3
    return f"{ms:.1f}" if ms >= 10 else f"{ms:.3g}"


def table_rows(cmp: Comparison) -> list[list[str]]:
    """Rows ``[name, median ms, p10 ms, p90 ms, min ms, max ms, ratio]`` as strings."""
    rows = []
    for t in cmp.timings:
        ratio = "anchor" if t is cmp.anchor else f"{t.ratio:.3f}"
        rows.append(
            [
                t.name,
                _fmt_ms(t.median),
                _fmt_ms(t.p10),
                _fmt_ms(t.p90),
                _fmt_ms(t.min),
                _fmt_ms(t.max),
                ratio,
            ]
        )
    return rows


HEADERS = ["candidate", "median ms", "p10 ms", "p90 ms", "min ms", "max ms", "ratio"]


def print_table(cmp: Comparison, title: str = "", *, file=None, plain: bool = False) -> None:
    """Print the comparison as a table (rich when available and ``plain`` is false)."""
    file = file or sys.stdout
    rows = table_rows(cmp)
    caption = (
        f"{cmp.runs} alternating runs after {cmp.warmup} warm-up round(s); "
        f"ratio = median / median of {cmp.anchor.name}"
    )
    if not plain:
        try:
            from rich.console import Console
            from rich.table import Table
        except ImportError:  # pragma: no cover - rich is a project dependency
            plain = True
    if not plain:
        tab = Table()
        for i, h in enumerate(HEADERS):
            tab.add_column(h, justify="left" if i == 0 else "right")
        for r in rows:
            tab.add_row(*r)
        con = Console(file=file, width=120, highlight=False)
        if title:
            con.print(title, markup=False)
        con.print(tab)
        con.print(caption, markup=False)
        return
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(HEADERS)]

    def line(cells: Sequence[str]) -> str:
        pairs = enumerate(zip(cells, widths, strict=True))
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in pairs)

    if title:
        print(title, file=file)
    print(line(HEADERS), file=file)
    print("  ".join("-" * w for w in widths), file=file)
    for r in rows:
        print(line(r), file=file)
    print(caption, file=file)


def environment() -> dict[str, Any]:
    """What the figures were measured on (for the JSON dump)."""
    env: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    try:
        env["load_avg"] = os.getloadavg()
    except OSError:  # pragma: no cover - not on every OS
        pass
    for mod in ("numpy", "numba", "vtk"):
        m = sys.modules.get(mod)
        if m is not None:
            env[mod] = getattr(m, "__version__", None) or _vtk_version(m)
    return env


def _vtk_version(m) -> str | None:
    try:
        return m.vtkVersion.GetVTKVersion()
    except AttributeError:
        return None


def dump_json(path: str | Path, payload: Mapping[str, Any]) -> Path:
    """Write ``payload`` (Comparisons are converted) plus the environment to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def conv(o):
        if isinstance(o, Comparison):
            return o.to_dict()
        if isinstance(o, Mapping):
            return {str(k): conv(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [conv(v) for v in o]
        if hasattr(o, "item"):  # numpy scalars
            return o.item()
        return o

    doc = {"environment": environment(), **conv(payload)}
    path.write_text(json.dumps(doc, indent=2, allow_nan=True) + "\n")
    return path


def common_parser(description: str = "") -> argparse.ArgumentParser:
    """The options every benchmark accepts (so ``run_all.py`` can forward them)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--runs", type=int, default=None, help="timed rounds (default per benchmark)")
    p.add_argument("--warmup", type=int, default=1, help="untimed warm-up rounds (default 1)")
    p.add_argument("--quick", action="store_true", help="a fast smoke run: fewer, smaller runs")
    p.add_argument(
        "--json",
        type=Path,
        default=None,
        metavar="PATH",
        help="also write the figures to this JSON file",
    )
    p.add_argument(
        "--data",
        type=Path,
        default=DEFAULT_DATA,
        metavar="DIR",
        help=f"folder of the real data sets (default {DEFAULT_DATA})",
    )
    return p


# ----------------------------------------------------------------------------- memory


@dataclass(frozen=True)
class PeakMemory:
    """Peak memory of one call, bytes.

    ``peak`` is the quantity to report: the high-water increase caused by the call.
    For :func:`peak_rss_child`, ``baseline`` is the child's RSS just before the call and
    ``total`` its maximum RSS after it; for :func:`traced_peak`, ``baseline`` is the
    traced size at the start and ``total`` the traced peak.
    """

    peak: int
    baseline: int
    total: int
    method: str


def _maxrss_bytes() -> int:
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(kib) * (1 if sys.platform == "darwin" else 1024)  # bytes on macOS, KiB on Linux


def _hwm_bytes() -> int | None:
    """This process's own RSS high-water mark, ``VmHWM`` of ``/proc/self/status`` (Linux;
    None elsewhere). Unlike ``ru_maxrss`` it is not raised by the parent's mark: Linux
    folds the pre-exec memory's mark (the forking parent's RSS) into the child's
    ``ru_maxrss``, so a spawned child of a parent holding 1.5 GB reports ≥ 1.5 GB."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _reset_high_water_mark() -> bool:
    """Reset this process's RSS high-water mark (Linux ≥ 4.0); False where impossible."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _rss_now_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _child(conn, fn, args, kwargs, send_result, setup=None) -> None:
    try:
        if setup is not None:
            setup()  # warm-up before the mark is reset: its memory goes into the baseline
        hwm = _reset_high_water_mark() and _hwm_bytes() is not None
        if hwm:
            method, before = "VmHWM after reset - rss before (spawned child)", _rss_now_bytes()
        elif _reset_high_water_mark():
            method, before = "ru_maxrss after reset - rss before (spawned child)", _rss_now_bytes()
        else:
            method, before = "ru_maxrss increase, a lower bound (spawned child)", _maxrss_bytes()
        out = fn(*args, **kwargs)
        after = _hwm_bytes() if hwm else _maxrss_bytes()
        conn.send(("ok", before, after, method, out if send_result else None))
    except BaseException as exc:  # report any failure to the parent
        conn.send(("error", 0, 0, "", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def peak_rss_child(
    fn: Callable[..., Any],
    *args: Any,
    return_result: bool = False,
    timeout: float = 600.0,
    setup: Callable[[], Any] | None = None,
    **kwargs: Any,
) -> tuple[PeakMemory, Any]:
    """Run ``fn(*args, **kwargs)`` in a fresh ``spawn`` child; peak RSS it added, bytes.

    ``peak = ru_maxrss(after) − RSS(before)`` in the child, the high-water mark reset just
    before the call (see the module docstring; everything the process touched counts:
    numpy, numba kernels, C libraries). The callable's module is imported in the child
    before the call, so import-time memory is in ``baseline``, not in ``peak``. Returns
    ``(PeakMemory, result)``; the result comes back (pickled) only if ``return_result``.
    ``setup`` (picklable, no arguments) is called in the child before the mark is reset,
    e.g. a small call that loads numba's compiled kernels, so that one-time cost is in
    ``baseline``, not in ``peak``.
    """
    ctx = multiprocessing.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, fn, args, kwargs, return_result, setup))
    proc.start()
    child.close()
    try:
        if not parent.poll(timeout):
            proc.kill()
            raise TimeoutError(f"peak_rss_child: no answer within {timeout} s")
        status, before, after, method, payload = parent.recv()
    finally:
        proc.join(timeout=30)
        parent.close()
    if status != "ok":
        raise RuntimeError(f"peak_rss_child: the call failed in the child: {payload}")
    return PeakMemory(max(after - before, 0), before, after, method), payload


def traced_peak(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[PeakMemory, Any]:
    """Peak :mod:`tracemalloc`-traced memory of one call above the traced size at start.

    Sees Python objects and numpy buffers; not numba-allocated or C-library memory.
    Returns ``(PeakMemory, result)``.
    """
    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        start, _ = tracemalloc.get_traced_memory()
        out = fn(*args, **kwargs)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        if not was_tracing:
            tracemalloc.stop()
    return PeakMemory(peak - start, start, peak, "tracemalloc"), out
