"""Progress display of the evaluation: an overall bar over the planned steps, the current
step's own bar, and log lines above them (rich). ``Reporter(enabled=False)`` is silent."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Progress


class Reporter:
    """``with rep.step("bonsai: share creation", total=9) as tick: ... tick()``."""

    def __init__(
        self, total_steps: int, *, enabled: bool = True, console: Console | None = None
    ) -> None:
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.lines: list[str] = []
        self._prog: Progress | None = None
        if enabled:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                SpinnerColumn,
                TextColumn,
                TimeElapsedColumn,
            )

            self._prog = Progress(
                SpinnerColumn(),
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=console,
                transient=False,
            )
            self._overall = self._prog.add_task("sharecast evaluate", total=total_steps)

    def __enter__(self) -> Reporter:
        if self._prog is not None:
            self._prog.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._prog is not None:
            self._prog.stop()

    def log(self, message: str) -> None:
        """A line above the bars (and kept for the report's run log)."""
        stamp = f"[{time.perf_counter() - self.t0:7.1f} s] {message}"
        self.lines.append(stamp)
        if self._prog is not None:
            self._prog.console.print(stamp, highlight=False, markup=False)

    @contextmanager
    def step(self, description: str, *, total: int = 1) -> Iterator[Callable[..., None]]:
        """One step of the plan; yields ``tick(n=1)`` for its own sub-progress."""
        t0 = time.perf_counter()
        prog = self._prog
        if prog is None:
            yield lambda n=1: None
            self.lines.append(f"{description}: {time.perf_counter() - t0:.1f} s")
            return
        sub = prog.add_task(f"  {description}", total=max(total, 1))
        prog.update(self._overall, description=f"sharecast evaluate: {description}")

        def tick(n: int = 1) -> None:
            prog.advance(sub, n)

        try:
            yield tick
        finally:
            prog.update(sub, completed=max(total, 1), visible=False)
            prog.remove_task(sub)
            prog.advance(self._overall, 1)
            self.log(f"{description}: {time.perf_counter() - t0:.1f} s")

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self.t0
