"""Share volumes, share images and the result of a recovery."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import SharecastError
from ._params import SchemeParams


class SchemeError(SharecastError, ValueError):
    """Base of the scheme errors; every message says what to do."""


class InsufficientShares(SchemeError):
    """Fewer than k usable share images."""


class IncompatibleShares(SchemeError):
    """Share images that cannot belong together (scheme, parameters, size, duplicates)."""


@dataclass(frozen=True)
class ShareVolume:
    """Share volume V_p of datacenter p: colour shares and the (public) opacity.

    values: (nz, ny, nx, C) in the scheme's ``volume_dtype`` — SR-MPVR int64 in [0, q),
        SR-MSSS int32/int64, SR-RSS uint16.
    alpha: float32 (nz, ny, nx), identical in every share (opacity is not hidden).
    """

    params: SchemeParams
    x: int
    values: np.ndarray
    alpha: np.ndarray
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    volume_id: str = "volume"

    @property
    def shape(self) -> tuple[int, int, int]:
        nz, ny, nx = self.alpha.shape
        return (int(nz), int(ny), int(nx))

    @property
    def nbytes(self) -> int:
        """In-memory size of the share (values + opacity)."""
        return int(self.values.nbytes + self.alpha.nbytes)


@dataclass(frozen=True)
class ShareImage:
    """Share image of datacenter p for one view.

    values: (H, W, C) — SR-MPVR int64 C'_p in [0, q); SR-MSSS float32/float64 C_p;
        SR-RSS int64 round(C_p·10^g).
    opacity: uint8 (H, W) = round(255·A), or None when this datacenter was not asked for it
        (the client needs it once, and from all only to compare them for integrity).
    """

    params: SchemeParams
    x: int
    values: np.ndarray
    opacity: np.ndarray | None
    volume_id: str = "volume"
    view_id: str = ""

    @property
    def size(self) -> tuple[int, int]:
        """(width, height)."""
        return (int(self.values.shape[1]), int(self.values.shape[0]))


@dataclass(frozen=True)
class Recovery:
    """A recovered image and what the client could say about its integrity.

    rgb: uint8 (H, W, 3) recovered colour; opacity: uint8 (H, W) pixel opacity ×255;
    ``alpha`` is the opacity as float64 in [0, 1] (computed on first use).
    used: share indices x the image was computed from.
    wrong: x → number of pixel values at which that share was found wrong (colour or opacity).
    named: shares found tampering (could be attributed).
    corrected: wrong values were corrected (the image is the true one where correctable).
    tampered: some inconsistency was found.
    verified: there was redundancy to check and every value is consistent after correction.
    unresolved: pixel values found inconsistent that could not be corrected.
    """

    rgb: np.ndarray
    opacity: np.ndarray
    used: tuple[int, ...]
    wrong: dict[int, int] = field(default_factory=dict)
    named: tuple[int, ...] = ()
    corrected: bool = False
    tampered: bool = False
    verified: bool = False
    unresolved: int = 0
    message: str = ""

    @cached_property
    def alpha(self) -> np.ndarray:
        """Pixel opacity A = opacity / 255, float64 (H, W)."""
        return np.asarray(self.opacity / 255.0)

    def summary(self) -> str:
        """One line: shares used, integrity verdict."""
        used = ", ".join(str(x) for x in self.used)
        if not self.tampered:
            state = "verified" if self.verified else "NOT verified"
        elif self.verified:
            state = f"tampering by share(s) {list(self.named)} corrected"
        else:
            who = f" (share(s) {list(self.named)} named)" if self.named else ""
            state = f"TAMPERING DETECTED{who}, {self.unresolved} value(s) unresolved"
        return f"shares used: {used}; {state}. {self.message}".strip()
