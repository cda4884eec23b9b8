"""A bounded worker pool for the datacenter's CPU work, off the event loop.

Renders run the compiled engine's OpenMP kernels, each with a team of up to
``--threads`` threads (``net/server.py``: ``render_threads``): one render already uses every
core it was given, so a pool of **one** thread runs them, one at a time, in arrival order,
and the datacenter never runs more render threads than its cores. Around it:

* at most ``max_pending`` jobs are admitted (running + queued); one more is refused at once
  (:class:`~.errors.Refused` 503 with ``Retry-After``);
* an admitted job that has not *started* within ``wait_s`` seconds is withdrawn from the
  queue and refused the same way (a started one always runs to the end: the kernels
  cannot be interrupted, and their work is bounded by the request caps);
* cancelling the awaiting coroutine (the render's client went away) withdraws a job that
  has not started; a started one runs to its end and still counts as pending until then.

:class:`Admission` comes before the pool for renders: each request is admitted against a
cost estimate (pixels × samples per ray) so the queued work stays bounded, and each client
key may have only a few requests admitted at once, so one client cannot fill the queue.

Each job runs in the worker thread and its result or exception is handed back to the
awaiting coroutine; jobs never share mutable state, so they cannot corrupt each other.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from .errors import Refused


def busy(detail: str, retry_after: float = 1.0) -> Refused:
    """A 503 refusal with ``Retry-After``."""
    return Refused(503, detail, headers={"Retry-After": str(max(1, round(retry_after)))})


class Admission:
    """Bounded render admission: ``per_client`` requests per key, ``max_cost`` queued in all."""

    def __init__(self, *, per_client: int, max_cost: int) -> None:
        if per_client < 1 or max_cost < 1:
            raise ValueError("per_client and max_cost must be >= 1")
        self.per_client = per_client
        self.max_cost = max_cost
        self._lock = threading.Lock()
        self._by_client: dict[str, int] = {}
        self.cost = 0

    @contextmanager
    def admit(self, client: str, cost: int) -> Iterator[None]:
        """Hold a slot of ``client`` and ``cost`` units while the block runs, or refuse."""
        with self._lock:
            mine = self._by_client.get(client, 0)
            if mine >= self.per_client:
                raise Refused(
                    429,
                    f"this client already has {mine} render(s) admitted (the limit "
                    f"{self.per_client} per client); wait for them",
                    headers={"Retry-After": "1"},
                )
            if self.cost + cost > self.max_cost:
                raise busy(
                    f"the render queue holds {self.cost} sample-pixels of work; this request "
                    f"({cost}) would pass the cap of {self.max_cost}: try again shortly"
                )
            self._by_client[client] = mine + 1
            self.cost += cost
        try:
            yield
        finally:
            with self._lock:
                self.cost -= cost
                left = self._by_client[client] - 1
                if left:
                    self._by_client[client] = left
                else:
                    del self._by_client[client]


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
        self.withdrawn = 0

    @property
    def pending(self) -> int:
        """Jobs admitted and not finished (running + queued)."""
        with self._lock:
            return self._pending

    def _release(self, _fut: concurrent.futures.Future[Any]) -> None:
        with self._lock:
            self._pending -= 1
            self.completed += 1

    async def run(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run ``fn(*args)`` in the pool; refuse (503) if it cannot be admitted or started."""
        with self._lock:
            if self._pending >= self.max_pending:
                self.refused += 1
                raise busy(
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
        except asyncio.CancelledError:
            if fut.cancel():  # not started: nobody waits for it any more
                with self._lock:
                    self.withdrawn += 1
            raise
        except TimeoutError:
            if fut.cancel():  # still queued: withdraw it
                with self._lock:
                    self.refused += 1
                raise busy(
                    f"{self.name}: waited {self.wait_s:g} s in the queue without "
                    "starting; try again later",
                    retry_after=self.wait_s,
                ) from None
            return await afut  # already running: it finishes (bounded work)

    def shutdown(self) -> None:
        """Stop accepting work; queued jobs are cancelled, a running one finishes."""
        self._executor.shutdown(wait=False, cancel_futures=True)
