"""Alternating-runs timing, shared by ``sharecast evaluate`` and ``benchmarks/``.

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

Optional ``setup`` callables run untimed before a candidate's call, warm-up included (e.g.
to free the previous result, so peak memory stays one result).
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field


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

    @property
    def runs(self) -> int:
        return len(self.times)

    @property
    def median_ms(self) -> float:
        return 1e3 * self.median

    @property
    def p10_ms(self) -> float:
        return 1e3 * self.p10

    @property
    def p90_ms(self) -> float:
        return 1e3 * self.p90

    @property
    def spread(self) -> float:
        """p90 / p10 (inf when p10 is 0): above 2 the machine was busy."""
        return self.p90 / self.p10 if self.p10 > 0 else math.inf

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form: every time in seconds."""
        return asdict(self) | {"times": list(self.times)}


@dataclass(frozen=True)
class Comparison:
    """The result of :func:`compare`: one :class:`Timing` per candidate, anchor first.

    ``order`` is the sequence of candidate names in the order they were called, warm-up
    calls included (``warmup`` rounds of them come first) — the evidence of alternation.
    """

    timings: tuple[Timing, ...]
    runs: int
    warmup: int
    order: tuple[str, ...]
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def anchor(self) -> Timing:
        return self.timings[0]

    def __getitem__(self, name: str) -> Timing:
        for t in self.timings:
            if t.name == name:
                return t
        raise KeyError(name)

    def __contains__(self, name: object) -> bool:
        return any(t.name == name for t in self.timings)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.timings)

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form: every time in seconds."""
        return {
            "anchor": self.anchor.name,
            "runs": self.runs,
            "warmup": self.warmup,
            "order": list(self.order),
            "meta": dict(self.meta),
            "timings": [t.to_dict() for t in self.timings],
        }


def compare(
    candidates: Mapping[str, Callable[[], object]],
    *,
    runs: int = 7,
    warmup: int = 1,
    setup: Mapping[str, Callable[[], object]] | None = None,
    clock: Callable[[], float] = time.perf_counter,
    meta: dict[str, object] | None = None,
) -> Comparison:
    """Time the candidates alternately, round after round, and summarise.

    ``warmup`` rounds (untimed: caches, lazy imports, first-call setup) then ``runs``
    timed rounds; in each round every candidate is called once, in the mapping's order
    (A B A B … for two). The first entry is the anchor; each candidate's ``ratio`` is
    ``median(candidate) / median(anchor)``. Only the call itself is timed, with ``clock``
    read immediately before and after it (injectable for tests); ``setup[name]`` runs
    untimed before each call of ``name``.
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
    setup = setup or {}
    order: list[str] = []
    for _ in range(warmup):
        for n in names:
            if n in setup:
                setup[n]()
            order.append(n)
            candidates[n]()
    times: dict[str, list[float]] = {n: [] for n in names}
    for _ in range(runs):
        for n in names:
            fn = candidates[n]
            if n in setup:
                setup[n]()
            order.append(n)
            t0 = clock()
            fn()
            t1 = clock()
            times[n].append(t1 - t0)
    anchor = Timing.of(names[0], times[names[0]], None)
    rest = [Timing.of(n, times[n], anchor.median) for n in names[1:]]
    return Comparison((anchor, *rest), runs, warmup, tuple(order), dict(meta or {}))


def how(runs: int, warmup: int) -> str:
    """The measurement method in words, for the report."""
    w = f" after {warmup} untimed warm-up round{'s' if warmup != 1 else ''}" if warmup else ""
    return f"median of {runs} alternating run{'s' if runs != 1 else ''}{w}"
