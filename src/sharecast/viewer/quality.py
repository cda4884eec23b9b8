"""Adaptive quality: the resolution of fast (interactive) frames that holds a target rate.

A fast frame at ``s × s`` pixels takes about ``t(s) = a + b·s²`` ms (a: round trips and
recovery set-up, b: ray casting and recovery per pixel). The controller keeps exponential
moving averages of both from the frames it sees (a from the smallest sizes it has measured,
b from the excess over a) and picks the largest size on a :data:`STEP` grid with
``a + b·s² ≤ budget``, clamped to ``[min_size, max_size]``; between frames it
moves at most one grid step per frame down (no oscillation) unless the budget is exceeded
by more than half. The full-resolution verify frame on settle is independent of it.

The budget is ``min(1000 / target_fps, target_latency_ms / 1.5)``: with one frame in flight
an event waits on average half a frame for the frame in flight to finish, then one frame for
its own, so its event-to-frame latency is about 1.5 frame times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

STEP = 16


@dataclass
class AdaptiveQuality:
    """Chooses the fast-frame size; feed it ``observe(size, ms)`` after every fast frame."""

    target_fps: float = 12.0
    target_latency_ms: float | None = 100.0
    min_size: int = 96
    max_size: int = 512
    size: int = 192
    smoothing: float = 0.3
    _a_ms: float = 25.0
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

    def observe(self, size: int, ms: float) -> int:
        """Record a fast frame of ``size²`` pixels that took ``ms``; return the next size."""
        self._history.append((size, ms))
        del self._history[:-32]
        lam = self.smoothing
        b = max(ms - self._a_ms, 0.05 * ms) / (size * size)
        self._b_ms = b if self._b_ms is None else (1 - lam) * self._b_ms + lam * b
        small = min(self._history)[0]
        if size == small:  # the smallest sizes tell most about the fixed part
            a = max(ms - self._b_ms * size * size, 0.0)
            self._a_ms = (1 - lam) * self._a_ms + lam * a
        room = self.budget_ms - self._a_ms
        ideal = math.sqrt(max(room, 1.0) / self._b_ms)
        want = self._clamp(ideal)
        if want < self.size and ms < 1.5 * self.budget_ms:
            want = max(want, self.size - STEP)
        self.size = want
        return want
