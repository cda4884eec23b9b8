"""The benchmarks' harness: the shared timing and environment of :mod:`sharecast.eval`,
plus what only benchmarks need — tables, JSON dumps, command-line options, peak memory.

Project rule: numbers come from benchmarks, not from timed tests, and every figure is
compared against an **anchor measured in the same run**: :func:`compare`,
:class:`Timing`, :class:`Comparison`, :func:`quantile` (alternating rounds, medians, ratios
to the first candidate) and :func:`environment` are :mod:`sharecast.eval.timing` and
:mod:`sharecast.eval.environment`, re-exported here, so ``sharecast evaluate`` and the
benchmarks time the same way.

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
import multiprocessing
import os
import resource
import sys
import tracemalloc
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sharecast.eval.environment import Environment, environment
from sharecast.eval.timing import Comparison, Timing, compare, how, quantile

__all__ = [
    "DEFAULT_DATA",
    "OUT_DIR",
    "ROOT",
    "Comparison",
    "Environment",
    "PeakMemory",
    "Timing",
    "common_parser",
    "compare",
    "dump_json",
    "environment",
    "how",
    "peak_rss_child",
    "print_table",
    "quantile",
    "table_rows",
    "traced_peak",
]

#: Repository root (benchmarks/ lives directly below it).
ROOT = Path(__file__).resolve().parents[1]
#: Default folder of the real data sets: ``../shared/data`` beside the repository.
DEFAULT_DATA = Path(os.environ.get("SHARECAST_DATA", ROOT.parent / "shared" / "data"))
#: Where benchmarks write figures and images (not tracked by git).
OUT_DIR = ROOT / "benchmarks" / "out"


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

    doc = {"environment": asdict(environment()), **conv(payload)}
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
