"""A bounded worker pool for the datacenter's CPU work, off the event loop.

Renders use numba ``parallel=True`` kernels, which must not be entered from two threads at
once under the default workqueue threading layer (DESIGN §2): the kernel already uses every
core, so a pool of **one** thread runs them, one at a time, in arrival order. Around it:

* at most ``max_pending`` jobs are admitted (running + queued); one more is refused at once
  with :class:`Busy` (the app answers 503 with ``Retry-After``);
* an admitted job that has not *started* within ``wait_s`` seconds is withdrawn from the
  queue and refused with :class:`Busy` (a started one always runs to the end: the kernels
  cannot be interrupted, and their work is bounded by the request caps).

Each job runs in the worker thread and its result or exception is handed back to the
awaiting coroutine; jobs never share mutable state, so they cannot corrupt each other.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
from collections.abc import Callable
from typing import Any


class Busy(Exception):
    """The pool is full or the job waited too long to start (HTTP 503)."""

    def __init__(self, detail: str, retry_after: float = 1.0) -> None:
        super().__init__(detail)
        self.detail = detail
        self.retry_after = retry_after


class WorkerPool:
    """``await pool.run(fn, *args)`` runs ``fn`` in the pool's thread(s), bounded."""

    def __init__(
        self, name: str, *, threads: int = 1, max_pending: int = 8, wait_s: float = 30.0
    ) -> None:
        if threads < 1 or max_pending < 1 or not wait_s > 0:
            raise ValueError("threads and max_pending must be >= 1 and wait_s > 0")
        self.name = name
        self.max_pending = max_pending
        self.wait_s = wait_s
        self._executor = concurrent.futures.ThreadPoolExecutor(threads, thread_name_prefix=name)
        self._lock = threading.Lock()
        self._pending = 0
        self.completed = 0
        self.refused = 0

    @property
    def pending(self) -> int:
        """Jobs admitted and not finished (running + queued)."""
        with self._lock:
            return self._pending

    def _release(self, _fut: concurrent.futures.Future) -> None:
        with self._lock:
            self._pending -= 1
            self.completed += 1

    async def run(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run ``fn(*args)`` in the pool; raise :class:`Busy` if it cannot be admitted/started."""
        with self._lock:
            if self._pending >= self.max_pending:
                self.refused += 1
                raise Busy(
                    f"{self.name}: {self._pending} jobs already admitted (the limit); "
                    "try again shortly"
                )
            self._pending += 1
        try:
            fut = self._executor.submit(fn, *args)
        except BaseException:
            with self._lock:
                self._pending -= 1
            raise
        fut.add_done_callback(self._release)
        afut = asyncio.wrap_future(fut)
        try:
            return await asyncio.wait_for(asyncio.shield(afut), self.wait_s)
        except TimeoutError:
            if fut.cancel():  # still queued: withdraw it
                with self._lock:
                    self.refused += 1
                raise Busy(
                    f"{self.name}: waited {self.wait_s:g} s in the queue without "
                    "starting; try again later",
                    retry_after=self.wait_s,
                ) from None
            return await afut  # already running: it finishes (bounded work)

    def shutdown(self) -> None:
        """Stop accepting work; queued jobs are cancelled, a running one finishes."""
        self._executor.shutdown(wait=False, cancel_futures=True)
