"""What a frame through the network gave: the recovered image and each datacenter's part."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..render import Camera, save_png
from ..schemes import Guarantee, Recovery, ShareImage


@dataclass(frozen=True)
class DatacenterReport:
    """What one datacenter did for one frame.

    ``status``: ``ok``, ``timeout``, ``error`` (HTTP error or unreachable), ``invalid`` (an
    answer that failed a check), ``wrong volume`` (rendered from a share volume other than
    the one the signed manifest lists), ``cancelled`` (fast mode: not needed any more) or
    ``not asked``. ``tampering``: named by the recovery as having sent wrong values.
    """

    x: int
    url: str
    status: str
    detail: str = ""
    elapsed_ms: float | None = None
    nbytes: int = 0
    render_ms: float | None = None
    opacity: bool = False
    tampering: bool = False


@dataclass(frozen=True)
class ViewResult:
    """A recovered view and what happened on the way.

    ``images``: the valid share images the recovery used (by share index), as received.
    ``guarantee``: the recovery's :class:`~sharecast.schemes.Guarantee` (level, r, k, t,
    the coalition that would have been detected, and its sentence); ``verified`` is true
    only for level ``verified`` (a corrected image never is).
    """

    recovery: Recovery
    mode: str
    reports: tuple[DatacenterReport, ...]
    elapsed_ms: float
    camera: Camera
    images: tuple[ShareImage, ...] = ()

    rgb = property(lambda self: self.recovery.rgb)
    alpha = property(lambda self: self.recovery.alpha)
    verified = property(lambda self: self.recovery.verified)
    tampered = property(lambda self: self.recovery.tampered)
    corrected = property(lambda self: self.recovery.corrected)

    @property
    def guarantee(self) -> Guarantee:
        """What this frame's recovery guarantees."""
        return self.recovery.guarantee

    def _xs(self, status: str) -> tuple[int, ...]:
        return tuple(r.x for r in self.reports if r.status == status)

    @property
    def answered(self) -> tuple[int, ...]:
        """Share indices whose datacenters sent a valid share image."""
        return self._xs("ok")

    @property
    def timed_out(self) -> tuple[int, ...]:
        return self._xs("timeout")

    @property
    def errored(self) -> dict[int, str]:
        """x -> message for datacenters that errored, sent invalid answers or served another
        volume."""
        bad = ("error", "invalid", "wrong volume")
        return {r.x: r.detail for r in self.reports if r.status in bad}

    @property
    def tampering(self) -> tuple[int, ...]:
        """Share indices named as tampering by the recovery."""
        return tuple(self.recovery.named)

    @property
    def bytes_received(self) -> int:
        """Wire bytes of every share image received for this frame (bodies only)."""
        return sum(r.nbytes for r in self.reports)

    @property
    def bits_per_pixel(self) -> float:
        """Received wire bits per pixel (the paper's 3bk + 8 / 4b + 8 accounting, 7.2.2)."""
        return 8.0 * self.bytes_received / (self.camera.width * self.camera.height)

    def summary(self) -> str:
        parts = [
            f"{self.mode} mode: {len(self.answered)} share image(s) from {list(self.answered)}"
        ]
        if self.timed_out:
            parts.append(f"timed out {list(self.timed_out)}")
        if self.errored:
            parts.append("errors " + ", ".join(f"{x}: {m}" for x, m in self.errored.items()))
        g = self.guarantee
        if g.level == "unchecked" and self.mode == "fast":
            parts.append(
                f"NOT verified (fast mode: only k = {g.k} share images, nothing cross-checked)"
            )
        else:
            parts.append(g.text)
        if self.recovery.message and g.level != "unchecked":
            parts.append(self.recovery.message)
        parts.append(f"{self.bytes_received} bytes, {self.elapsed_ms:.1f} ms")
        return "; ".join(parts)

    def save_png(self, path: str | os.PathLike[str], *, background: Any = None) -> Path:
        return save_png(Path(path), self.rgb, self.alpha, background=background)
