"""Alternating-runs timing: candidates called in turn, medians, ratios to an anchor.

The machine is shared, so single numbers drift. :func:`alternate` calls the candidates
round after round (A B C A B C …) after ``warmup`` untimed rounds (numba compiles or loads
its kernels on a first call), so slow drifts hit every candidate alike. Each candidate's
figure is the **median** of its ``runs`` wall times (:func:`time.perf_counter`); the
ratio of a candidate is ``median / median(anchor)``, the anchor being the first candidate.
Optional ``setup`` callables run untimed before a candidate's call (e.g. to free the
previous result, so peak memory stays one result).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Timing:
    """Wall times of one candidate in milliseconds, in the order taken."""

    name: str
    times_ms: tuple[float, ...]
    ratio: float  # median / median of the anchor (1 for the anchor)

    @property
    def median_ms(self) -> float:
        return float(statistics.median(self.times_ms))

    @property
    def p10_ms(self) -> float:
        return float(np.quantile(self.times_ms, 0.1))

    @property
    def p90_ms(self) -> float:
        return float(np.quantile(self.times_ms, 0.9))

    @property
    def runs(self) -> int:
        return len(self.times_ms)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "times_ms": list(self.times_ms),
            "median_ms": self.median_ms,
            "p10_ms": self.p10_ms,
            "p90_ms": self.p90_ms,
            "ratio": self.ratio,
        }


def alternate(
    candidates: Mapping[str, Callable[[], object]],
    *,
    runs: int,
    warmup: int = 1,
    setup: Mapping[str, Callable[[], object]] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> dict[str, Timing]:
    """Time ``candidates`` in alternation; the first is the anchor of the ratios."""
    if not candidates:
        raise ValueError("no candidates to time")
    if runs < 1 or warmup < 0:
        raise ValueError(f"need runs >= 1 and warmup >= 0, got {runs}, {warmup}")
    setup = setup or {}
    times: dict[str, list[float]] = {name: [] for name in candidates}
    for r in range(warmup + runs):
        for name, fn in candidates.items():
            if name in setup:
                setup[name]()
            t0 = clock()
            fn()
            dt = clock() - t0
            if r >= warmup:
                times[name].append(dt * 1000.0)
    anchor = statistics.median(next(iter(times.values())))
    out = {}
    for name, ts in times.items():
        med = statistics.median(ts)
        ratio = med / anchor if anchor > 0 else float("nan")
        out[name] = Timing(name, tuple(ts), ratio)
    return out


def how(runs: int, warmup: int) -> str:
    """The measurement method in words, for the report."""
    w = f" after {warmup} untimed warm-up round{'s' if warmup != 1 else ''}" if warmup else ""
    return f"median of {runs} alternating run{'s' if runs != 1 else ''}{w}"
