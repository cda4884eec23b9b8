"""The one volume type every reader returns.

Axis order (documented once, used everywhere):

* ``Volume.data`` is a C-order numpy array indexed ``data[z, y, x]`` — X varies
  fastest in memory, exactly as raw volume files are stored.
* ``spacing`` and ``origin`` are given in **x, y, z** order (world units, mm for
  medical data), as NRRD, NIfTI and DICOM state them.
* Patient frame: **LPS** (x to the patient's Left, y to Posterior, z to Superior), as
  DICOM and ITK use (NIfTI's RAS affines are converted: x and y negated). When the file
  states an orientation, ``direction`` is the 3x3 matrix ``D`` whose column ``a`` is the
  unit LPS direction of index axis ``a`` (x, y, z), and the patient position of voxel
  centre ``data[k, j, i]`` is

      P = origin + D · (i · spacing[0], j · spacing[1], k · spacing[2])

  (``affine`` is this map as a 4x4 matrix on ``(i, j, k, 1)``). ``origin`` is the LPS
  position of voxel ``data[0, 0, 0]``.
* Without an orientation (raw, ``.npy``, legacy VTK, a NRRD without ``space``)
  ``direction`` is ``None``: the index axes are taken as the world axes (``D = I``), as
  before, and :attr:`Volume.orientation_known` is false (``sharecast info`` says
  "orientation unknown").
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
        direction: ``D``, 3x3 (rows of the matrix; column ``a`` = the unit LPS direction
            of index axis ``a``), or ``None`` when the file states no orientation.
    """

    data: np.ndarray
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    direction: tuple[tuple[float, ...], ...] | None = None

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
        if self.direction is not None:
            d = np.asarray(self.direction, dtype=np.float64)
            if d.shape != (3, 3) or not np.all(np.isfinite(d)):
                raise VolumeError(f"direction must be a finite 3x3 matrix, got {self.direction}")
            norms = np.linalg.norm(d, axis=0)
            if not np.all(norms > 0) or abs(np.linalg.det(d / norms)) < 1e-6:
                raise VolumeError(f"direction must be non-singular, got {d.tolist()}")
            d = d / norms  # unit columns
            object.__setattr__(self, "direction", tuple(tuple(float(v) for v in row) for row in d))

    @property
    def orientation_known(self) -> bool:
        """Whether the file stated the voxel-to-patient orientation (``direction``)."""
        return self.direction is not None

    @property
    def direction_matrix(self) -> np.ndarray:
        """``D`` as a float64 3x3 array (the identity when the orientation is unknown)."""
        return np.eye(3) if self.direction is None else np.array(self.direction, dtype=np.float64)

    @property
    def affine(self) -> np.ndarray:
        """Voxel index ``(i, j, k, 1)`` → LPS position, 4x4: ``[[D·diag(spacing), origin],
        [0, 0, 0, 1]]`` (with ``D = I`` when the orientation is unknown)."""
        a = np.eye(4)
        a[:3, :3] = self.direction_matrix * np.asarray(self.spacing)[None, :]
        a[:3, 3] = self.origin
        return a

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
