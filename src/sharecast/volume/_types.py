"""The one volume type every reader returns.

Axis order (documented once, used everywhere):

* ``Volume.data`` is a C-order numpy array indexed ``data[z, y, x]`` — X varies
  fastest in memory, exactly as raw volume files are stored.
* ``spacing`` and ``origin`` are given in **x, y, z** order (world units, mm for
  medical data), as NRRD, NIfTI and DICOM state them.
* The world position of voxel centre ``data[k, j, i]`` is
  ``origin + (i * spacing[0], j * spacing[1], k * spacing[2])``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import VolumeError


@dataclass(frozen=True)
class Volume:
    """A scalar volume with its geometry.

    Attributes:
        data: scalar array, shape ``(nz, ny, nx)``, C order.
        spacing: voxel size ``(dx, dy, dz)`` in world units, all > 0.
        origin: world position ``(x, y, z)`` of voxel ``data[0, 0, 0]``.
        source: human-readable description of where the data came from.
        meta: free-form extra metadata (modality, units, rescale, ...).
    """

    data: np.ndarray
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.data.ndim != 3:
            raise VolumeError(f"Volume data must be 3-D (z, y, x), got shape {self.data.shape}")
        sp = tuple(float(s) for s in self.spacing)
        if len(sp) != 3 or not all(np.isfinite(s) and s > 0 for s in sp):
            raise VolumeError(f"spacing must be three positive finite numbers, got {self.spacing}")
        org = tuple(float(o) for o in self.origin)
        if len(org) != 3 or not all(np.isfinite(o) for o in org):
            raise VolumeError(f"origin must be three finite numbers, got {self.origin}")
        object.__setattr__(self, "spacing", sp)
        object.__setattr__(self, "origin", org)

    @property
    def dims(self) -> tuple[int, int, int]:
        """Dimensions in x, y, z order: ``(nx, ny, nz)``."""
        nz, ny, nx = self.data.shape
        return (nx, ny, nz)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Array shape ``(nz, ny, nx)``."""
        return tuple(self.data.shape)

    @property
    def extent(self) -> tuple[float, float, float]:
        """World size ``((nx-1)dx, (ny-1)dy, (nz-1)dz)`` between first and last voxel centres."""
        return tuple((n - 1) * s for n, s in zip(self.dims, self.spacing, strict=True))  # type: ignore[return-value]
