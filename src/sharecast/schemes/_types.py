"""Share volumes, share images and the result of a recovery."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import SharecastError
from ._guarantee import Guarantee, Level
from ._params import SchemeParams


class SchemeError(SharecastError, ValueError):
    """Base of the scheme errors; every message says what to do."""


class InsufficientShares(SchemeError):
    """Fewer than k usable share images."""


class IncompatibleShares(SchemeError):
    """Share images that cannot belong together (scheme, parameters, size, duplicates, or
    bound to different volumes, sharings or views): a user error, not tampering."""


@dataclass(frozen=True)
class ShareVolume:
    """Share volume V_p of datacenter p: colour shares and the (public) opacity.

    values: (nz, ny, nx, C) in the scheme's ``volume_dtype`` — SR-MPVR int64 in [0, q),
        SR-MSSS int32/int64, SR-RSS uint16.
    alpha: float32 (nz, ny, nx), identical in every share (opacity is not hidden).
    sharing_nonce: 32 hex digits, random per sharing (the same in its n share volumes;
        "" for shares written before it existed); every share image rendered from it
        carries it, so images of two sharings of one volume are never mixed.
    """

    params: SchemeParams
    x: int
    values: np.ndarray
    alpha: np.ndarray
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    volume_id: str = "volume"
    sharing_nonce: str = ""
    #: the grid (nz, ny, nx) when ``values`` (rows, C) and ``alpha`` (rows,) are a brick
    #: pool (:mod:`sharecast.render.bricks`: a datacenter's lazily loaded volume), which
    #: renders only with its bricked ``PreparedOpacity``; None for a dense volume
    grid_shape: tuple[int, int, int] | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        if self.grid_shape is not None:
            return self.grid_shape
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
    Binding (issue 9.5): ``volume_id``, ``sharing_nonce`` (of the share volume) and
    ``view_hash`` (32 hex digits, :func:`~sharecast.schemes.view_digest` of the camera and
    step) must be equal in all images a recovery combines ("" where unknown).
    """

    params: SchemeParams
    x: int
    values: np.ndarray
    opacity: np.ndarray | None
    volume_id: str = "volume"
    view_id: str = ""
    sharing_nonce: str = ""
    view_hash: str = ""

    @property
    def binding(self) -> tuple[str, str, str]:
        """(volume id, sharing nonce, view hash): equal in images that belong together."""
        return (self.volume_id, self.sharing_nonce, self.view_hash)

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
    named: shares found wrong and corrected around (attributed).
    corrected: ``guarantee.level`` is ``corrected``: wrong values were corrected within the
        radius t and none are left over (under the assumption that at most t datacenters
        are faulty; coalition-safe for the default t).
    tampered: some inconsistency was found.
    verified: ``guarantee.level`` is ``verified``: more than k share images and all agree
        (a corrected image is never called verified).
    unresolved: pixel values found inconsistent that could not be corrected.
    guarantee: what the result guarantees (:class:`Guarantee`: level, r, k, t, the largest
        coalition that would have been detected, and a sentence); built from the old
        fields when not given.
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
    guarantee: Guarantee = None  # type: ignore[assignment]  # filled in __post_init__

    def __post_init__(self) -> None:
        if self.guarantee is None:
            g = Guarantee.legacy(
                self.used,
                verified=self.verified,
                corrected=self.corrected,
                tampered=self.tampered,
                unresolved=self.unresolved,
                named=self.named,
            )
            object.__setattr__(self, "guarantee", g)

    @property
    def level(self) -> Level:
        """``guarantee.level``."""
        return self.guarantee.level

    @cached_property
    def alpha(self) -> np.ndarray:
        """Pixel opacity A = opacity / 255, float64 (H, W)."""
        return np.asarray(self.opacity / 255.0)

    def summary(self) -> str:
        """One line: shares used and the guarantee in words."""
        used = ", ".join(str(x) for x in self.used)
        return f"shares used: {used}; {self.guarantee.text}. {self.message}".strip()
