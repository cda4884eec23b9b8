"""Patient orientation of a :class:`~sharecast.volume.Volume`: axis letters, handedness.

The patient frame is LPS (DICOM, ITK): +x towards the patient's **L**\\ eft, +y
**P**\\ osterior, +z **S**\\ uperior. ``Volume.direction`` ``D`` maps index axes to it (column
``a`` = the unit direction of index axis ``a``), see :mod:`sharecast.volume._types`.

* :func:`axis_codes` — the letters each index axis points *towards*, as 3D Slicer and
  nibabel write them (``"LPS"`` for DICOM's usual axial stack, ``"RAS"`` for a NIfTI in
  RAS+ order); the nearest anatomical direction of each column of ``D``.
* :func:`orientation_text` — the line ``sharecast info`` prints.
* :func:`right_handed` — the same patient geometry with a right-handed index frame
  (``det D > 0``): index axis x is reversed (data, origin and the x column of ``D``) when
  ``det D < 0``. The renderer's cameras live in the index-aligned frame
  ``origin + diag(spacing)·(i, j, k)``; a camera can rotate that frame onto the patient
  frame only when ``det D > 0`` (a mirror would need a mirrored image), so views in
  patient space are built on the right-handed volume (``sharecast.render.views``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ._types import Volume

__all__ = ["axis_codes", "orientation_text", "right_handed", "LPS_LETTERS"]

#: Letters of the positive and negative LPS axes: (+x, −x), (+y, −y), (+z, −z).
LPS_LETTERS = (("L", "R"), ("P", "A"), ("S", "I"))


def axis_codes(direction: np.ndarray | tuple[tuple[float, ...], ...] | None) -> str | None:
    """Towards-letters of the three index axes, e.g. ``"LPS"``, ``"RAS"``, ``"LIP"``.

    Each column of ``D`` gets the letter of its largest LPS component (its sign picks
    between the pair); ``None`` for an unknown orientation.
    """
    if direction is None:
        return None
    d = np.asarray(direction, dtype=np.float64)
    out = []
    for a in range(3):
        col = d[:, a]
        k = int(np.argmax(np.abs(col)))
        out.append(LPS_LETTERS[k][0 if col[k] > 0 else 1])
    return "".join(out)


def orientation_text(volume: Volume) -> str:
    """``"LPS (x→L, y→P, z→S)"``, with ``oblique`` when some axis is off the patient axes by
    more than 1e-3, or ``"orientation unknown (...)"``."""
    if volume.direction is None:
        return "orientation unknown (no direction in the file: index axes used as x, y, z)"
    d = volume.direction_matrix
    codes = axis_codes(d)
    assert codes is not None
    oblique = bool(np.any(np.abs(np.abs(d).max(axis=0) - 1.0) > 1e-3))
    extra = ", oblique" if oblique else ""
    if np.linalg.det(d) < 0:
        extra += ", left-handed index frame"
    return f"{codes} (x→{codes[0]}, y→{codes[1]}, z→{codes[2]}{extra}; patient frame LPS)"


def right_handed(volume: Volume) -> Volume:
    """``volume`` itself if ``det D > 0`` (or the orientation is unknown), else the same
    patient geometry with index axis x reversed: ``data[:, :, ::-1]``, origin moved to the
    old last column, ``D[:, 0]`` negated (recorded in ``meta["index_x_reversed"]``)."""
    if volume.direction is None:
        return volume
    d = volume.direction_matrix
    if np.linalg.det(d) > 0:
        return volume
    nx = volume.dims[0]
    origin = np.asarray(volume.origin) + d[:, 0] * (nx - 1) * volume.spacing[0]
    d2 = d.copy()
    d2[:, 0] = -d2[:, 0]
    meta = dict(volume.meta, index_x_reversed=True)
    return dataclasses.replace(
        volume,
        # a memory-mapped (lazy) volume stays mapped: a reversed view, not a copy
        data=_reversed_x(volume.data),
        origin=(float(origin[0]), float(origin[1]), float(origin[2])),
        direction=tuple(tuple(float(v) for v in row) for row in d2),
        meta=meta,
    )


def _reversed_x(data: Any) -> Any:
    """``data[:, :, ::-1]``: a view of a memory-mapped volume, a lazy DICOM volume still
    lazy (:meth:`~sharecast.volume.dicom_lazy.LazyDicomSlices.reversed_x`), else a copy."""
    from .dicom_lazy import LazyDicomSlices

    if isinstance(data, LazyDicomSlices):
        return data.reversed_x()
    if isinstance(data, np.memmap):
        return data[:, :, ::-1]
    return np.ascontiguousarray(data[:, :, ::-1])
