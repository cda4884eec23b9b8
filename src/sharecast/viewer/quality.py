"""Adaptive quality: the resolution of fast (interactive) frames that holds a target rate.

A fast frame at ``s × s`` pixels takes about ``t(s) = a + b·s²`` ms (a: round trips, request
handling and recovery set-up; b: ray casting, transfer and recovery per pixel). The
controller fits both to the last :data:`HISTORY` frames it saw (the whole frame: request,
recovery, PNG encoding):

* ``b`` is the median over those frames of ``(t − a) / s²`` (robust to the odd frame that
  waited on a busy machine);
* ``a`` is the least-squares intercept of ``t`` against ``s²`` once the history holds sizes
  far enough apart (``s²`` spanning a factor :data:`SPREAD`); until then it keeps its prior
  (``a_ms``), and it is clamped to ``[0, 0.8·min t]``.

It then picks the largest size on a :data:`STEP` grid with ``a + b·s² ≤ budget``, clamped to
``[min_size, max_size]``. Up it moves at most :data:`UP_STEPS` grid steps per frame and only
where the prediction leaves :data:`HEADROOM` of the budget (no oscillation around the
edge); down it moves one step per frame, or straight to the fitted size when the last frames
ran over the budget by more than half. The full-resolution verify frame on settle is
independent of it.

The budget is the frame time ``1000 / target_fps``. With one frame in flight an event waits
on average half a frame for the frame in flight, then one frame for its own, so its
event-to-frame latency is about 1.5 frame times; a ``target_latency_ms`` (off by default)
caps the budget at ``target_latency_ms / 1.5`` as well, trading resolution for latency.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field

STEP = 16
#: frames the fit looks at
HISTORY = 12
#: a is fitted once the sizes seen span this factor in s² (else its prior is kept)
SPREAD = 1.5
#: move up only if the prediction at the larger size is within this fraction of the budget
HEADROOM = 0.95
#: at most this many grid steps up per frame
UP_STEPS = 2


@dataclass
class AdaptiveQuality:
    """Chooses the fast-frame size; feed it ``observe(size, ms)`` after every fast frame."""

    target_fps: float = 12.0
    target_latency_ms: float | None = None
    min_size: int = 96
    max_size: int = 512
    size: int = 192
    #: prior of the fixed part a (ms), until sizes far enough apart were seen
    a_ms: float = 20.0
    _b_ms: float | None = None
    _history: list[tuple[int, float]] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        if not self.target_fps > 0:
            raise ValueError(f"target frame rate must be positive, got {self.target_fps}")
        if not 16 <= self.min_size <= self.max_size:
            raise ValueError(
                f"need 16 <= min size <= max size, got {self.min_size}, {self.max_size}"
            )
        self.size = self._clamp(self.size)

    @property
    def budget_ms(self) -> float:
        frame = 1000.0 / self.target_fps
        if self.target_latency_ms is None:
            return frame
        return min(frame, self.target_latency_ms / 1.5)

    def _clamp(self, s: float) -> int:
        s = int(s // STEP * STEP)
        return max(self.min_size, min(self.max_size, s))

    def predict(self, size: int) -> float | None:
        """The fitted frame time (ms) at ``size²`` pixels (None before any frame)."""
        if self._b_ms is None:
            return None
        return self.a_ms + self._b_ms * size * size

    def _fit(self) -> None:
        pts = [(float(s * s), ms) for s, ms in self._history]
        xs = [x for x, _ in pts]
        if max(xs) >= SPREAD * min(xs):  # least squares: t = a + b·s²
            mx, my = statistics.fmean(xs), statistics.fmean(ms for _, ms in pts)
            sxx = sum((x - mx) ** 2 for x in xs)
            sxy = sum((x - mx) * (ms - my) for x, ms in pts)
            if sxx > 0 and sxy > 0:
                self.a_ms = my - sxy / sxx * mx
        self.a_ms = min(max(self.a_ms, 0.0), 0.8 * min(ms for _, ms in pts))
        self._b_ms = statistics.median(max(ms - self.a_ms, 0.05 * ms) / x for x, ms in pts)

    def observe(self, size: int, ms: float) -> int:
        """Record a fast frame of ``size²`` pixels that took ``ms``; return the next size."""
        self._history.append((size, ms))
        del self._history[:-HISTORY]
        self._fit()
        assert self._b_ms is not None
        budget = self.budget_ms
        ideal = math.sqrt(max(budget - self.a_ms, 1.0) / self._b_ms)
        want = self._clamp(ideal)
        if want > self.size:
            want = min(want, self.size + UP_STEPS * STEP)
            while want > self.size and self.a_ms + self._b_ms * want * want > HEADROOM * budget:
                want -= STEP
        elif want < self.size:
            recent = statistics.median(t for _, t in self._history[-3:])
            if recent < 1.5 * budget:
                want = max(want, self.size - STEP)
        self.size = self._clamp(max(want, self.min_size))
        return self.size
