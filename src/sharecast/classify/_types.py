"""The pre-classified RGBA volume: the owner's output of the pre ray-projection step.

Axis order as :class:`sharecast.volume.Volume`: arrays indexed ``[z, y, x]``,
spacing and origin in x, y, z order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._errors import ClassifyError


@dataclass(frozen=True)
class RGBAVolume:
    """Shaded colour and opacity per voxel (DESIGN §1, pipeline step 5).

    Attributes:
        rgb: ``uint8`` array, shape ``(nz, ny, nx, 3)``: the shaded colour C_v, 0..255
            per channel (the secrets are integers).
        alpha: ``float32`` array, shape ``(nz, ny, nx)``: the opacity A_v in [0, 1].
            Opacity is public: it is copied into every share.
        spacing: voxel size ``(dx, dy, dz)``.
        origin: world position of voxel ``[0, 0, 0]``.
        source: description (volume source and preset).
    """

    rgb: np.ndarray
    alpha: np.ndarray
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.rgb.dtype != np.uint8 or self.rgb.ndim != 4 or self.rgb.shape[-1] != 3:
            raise ClassifyError(
                f"rgb must be uint8 of shape (nz, ny, nx, 3), got {self.rgb.dtype} {self.rgb.shape}"
            )
        if self.alpha.dtype != np.float32 or self.alpha.shape != self.rgb.shape[:3]:
            raise ClassifyError(
                f"alpha must be float32 of shape {self.rgb.shape[:3]}, "
                f"got {self.alpha.dtype} {self.alpha.shape}"
            )
        object.__setattr__(self, "spacing", tuple(float(s) for s in self.spacing))
        object.__setattr__(self, "origin", tuple(float(o) for o in self.origin))

    @property
    def shape(self) -> tuple[int, int, int]:
        """Grid shape ``(nz, ny, nx)``."""
        return tuple(self.alpha.shape)

    @property
    def dims(self) -> tuple[int, int, int]:
        """Grid dimensions in x, y, z order."""
        nz, ny, nx = self.alpha.shape
        return (nx, ny, nz)
