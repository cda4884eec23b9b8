"""What the status panel says: each datacenter's state and the guarantee of the frame shown.

A datacenter is

``answered``   sent a valid share image for the frame;
``slow``       answered, but more than :data:`SLOW_FACTOR` times the median of the others
               (or its answer was not needed: another was asked when it lagged — hedged);
``down``       unreachable, HTTP error or no answer within the deadline;
``invalid``    sent an answer that failed a check (size, checksum, nonce, volume digest);
``tampering``  named by the recovery as having sent wrong values;
``not asked``  fast mode asks k datacenters only: its last known state is kept, with the
               number of the frame it comes from.

The guarantee (DESIGN §1, "Integrity and availability") of a frame is one of ``verified``
(redundant shares, all consistent), ``corrected`` (wrong values found and corrected under the
scheme's assumption, e.g. SR-MPVR (3, 5): at most one wrong share per pixel; the wrong
datacenter named), ``detected`` (tampering found, not corrected: the image must not be
trusted) or ``not verified`` (fast mode: k shares, nothing to cross-check; or only k
answered in verify mode).
"""

from __future__ import annotations

import statistics
from dataclasses import asdict, dataclass
from typing import Any

from ..net import DatacenterReport, Manifest, ViewResult

SLOW_FACTOR = 2.5
#: a latency below this is never called slow (ms)
SLOW_FLOOR_MS = 60.0
_DOWN = ("error", "timeout")
_BAD = ("invalid", "wrong volume")


@dataclass(frozen=True)
class DatacenterState:
    """One row of the status panel."""

    x: int
    id: str
    url: str
    state: str
    latency_ms: float | None
    detail: str
    frame: int  # the frame number this state comes from
    render_ms: float | None = None  # the datacenter's own render time (X-Render-Ms)


@dataclass(frozen=True)
class Guarantee:
    """What may be said of the image on screen: ``level`` and a one-line ``text``."""

    level: str  # verified | corrected | detected | failed | not verified
    text: str


def guarantee_of(res: ViewResult) -> Guarantee:
    """The guarantee of a recovered frame: the recovery's own
    (:class:`sharecast.schemes.Guarantee`, coalition-safe policy), its ``unchecked`` level
    shown as ``not verified``."""
    g = res.recovery.guarantee
    level = str(g.level)
    if level == "unchecked":
        if res.mode == "fast":
            return Guarantee("not verified", "not verified: fast mode (k shares, nothing to check)")
        return Guarantee("not verified", f"not verified: {g.text}")
    return Guarantee(level, g.text)


def _state(r: DatacenterReport, median: float | None) -> str:
    if r.tampering:
        return "tampering"
    if r.status == "ok":
        if (
            median is not None
            and r.elapsed_ms is not None
            and r.elapsed_ms > max(SLOW_FACTOR * median, SLOW_FLOOR_MS)
        ):
            return "slow"
        return "answered"
    if r.status in _DOWN:
        return "down"
    if r.status in _BAD:
        return "invalid"
    if r.status == "cancelled":
        return "slow"
    return "not asked"


class StatusBoard:
    """The per-datacenter rows, updated from each frame's reports (or a failed frame's)."""

    def __init__(self, manifest: Manifest) -> None:
        self._rows = {
            d.x: DatacenterState(d.x, d.id, d.url, "not asked", None, "", 0)
            for d in manifest.datacenters
        }

    def update(
        self, reports: tuple[DatacenterReport, ...] | list[DatacenterReport], frame: int
    ) -> StatusBoard:
        ok = [r.elapsed_ms for r in reports if r.status == "ok" and r.elapsed_ms is not None]
        median = statistics.median(ok) if len(ok) >= 2 else None
        for r in reports:
            state = _state(r, median)
            if state == "not asked":
                continue  # keep what was last known
            old = self._rows[r.x]
            good = r.status == "ok"
            latency = r.elapsed_ms if good else old.latency_ms
            render = r.render_ms if good else old.render_ms
            self._rows[r.x] = DatacenterState(
                r.x, old.id, old.url, state, latency, r.detail[:200], frame, render
            )
        return self

    def mark(self, x: int, state: str, detail: str, frame: int) -> None:
        """Set one row from outside a frame (the liveness probe)."""
        old = self._rows[x]
        self._rows[x] = DatacenterState(
            x, old.id, old.url, state, old.latency_ms, detail, frame, old.render_ms
        )

    def rows(self) -> list[DatacenterState]:
        return [self._rows[x] for x in sorted(self._rows)]

    def to_json(self) -> list[dict[str, Any]]:
        return [asdict(r) for r in self.rows()]
