"""NIfTI-1/2 volumes (``.nii``, ``.nii.gz``, ``.hdr``/``.img`` pairs) via nibabel.

* Axis order: NIfTI stores ``i`` fastest, nibabel returns ``arr[i, j, k]``; the Volume is
  ``arr.transpose(2, 1, 0)`` made C-contiguous, i.e. ``data[k, j, i]`` = ``data[z, y, x]``.
* Spacing: the header zooms ``pixdim[1:4]`` (absolute values), converted to mm from
  ``xyzt_units`` (metre x 1000, micron / 1000; "unknown" is taken as mm).
* Values: ``scl_slope``/``scl_inter`` applied, ``v = slope * stored + inter``
  (NIfTI-1 standard; exact integers kept when slope and intercept are integers, see
  :func:`~sharecast.volume._common.apply_rescale`). A 4-D file is accepted only with a
  single volume (t = 1).
* Orientation: the image affine (sform if ``sform_code > 0``, else qform, as nibabel
  picks) maps voxel ``(i, j, k)`` to RAS+ mm; the Volume's LPS transform is
  ``diag(-1, -1, 1) · affine``: ``origin`` = its translation, ``direction`` = its unit
  columns, ``spacing`` = its column lengths (the header zooms when both codes are 0).
  With ``qform_code == sform_code == 0`` the file states no orientation: ``direction`` is
  ``None`` and ``origin`` is the translation of nibabel's fallback affine, as before. The
  RAS affine is kept in ``meta["affine"]``.
"""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from ._common import RAS_TO_LPS, PathLike, apply_rescale, read_head, split_linear, to_native, xyz
from ._types import Volume
from .errors import HeaderError, TruncatedFileError, UnsupportedFormatError

_UNIT_TO_MM = {"mm": 1.0, "meter": 1000.0, "micron": 0.001, "unknown": 1.0}


def _gzip_truncated(p: Path) -> bool:
    try:
        with gzip.open(p, "rb") as g:
            while g.read(1 << 20):
                pass
    except EOFError:
        return True
    except (OSError, zlib.error):
        return False
    return False


def read_nifti(path: PathLike, *, lazy: bool = False) -> Volume:
    """Read a NIfTI file into a :class:`Volume` (see module docstring).

    ``lazy=True``: an uncompressed file without value scaling (slope 1, intercept 0) keeps
    nibabel's memory map of the payload (``Volume.data`` a read-only ``numpy.memmap``
    view, never read whole); ``.nii.gz`` and scaled files are read whole."""
    import nibabel as nib  # lazy import
    from nibabel.filebasedimages import ImageFileError
    from nibabel.spatialimages import HeaderDataError

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"NIfTI file not found: {p}")
    compressed = read_head(p, 2) == b"\x1f\x8b"
    try:
        img = nib.load(str(p))
    except (ImageFileError, HeaderDataError, ValueError, EOFError, OSError) as exc:
        if compressed and _gzip_truncated(p):
            raise TruncatedFileError(p, "gzip stream ends early (truncated .nii.gz)") from None
        raise HeaderError(p, f"not a readable NIfTI header: {exc}") from None
    if not isinstance(img, nib.Nifti1Pair):  # NIfTI-1/2 single files and pairs
        raise UnsupportedFormatError(
            p, "not a NIfTI image", expected="NIfTI-1 or NIfTI-2", found=type(img).__name__
        )
    shape = img.shape
    if len(shape) < 3 or any(s != 1 for s in shape[3:]):
        raise UnsupportedFormatError(
            p,
            "NIfTI is not a single 3-D volume",
            expected="shape (nx, ny, nz) or (nx, ny, nz, 1)",
            found=f"shape {shape}",
        )
    hdr: Any = img.header  # nibabel's header and array proxy are only partly typed
    dataobj: Any = img.dataobj
    try:
        raw = np.asanyarray(dataobj.get_unscaled())
    except (OSError, EOFError, ValueError) as exc:
        expect = int(np.prod(shape)) * hdr.get_data_dtype().itemsize
        raise TruncatedFileError(
            p,
            f"NIfTI payload unreadable: {exc}".rstrip(),
            expected=f"{expect} data bytes",
            found="fewer",
        ) from None
    raw = raw.reshape(shape[:3])
    slope = float(getattr(dataobj, "slope", 1.0))
    inter = float(getattr(dataobj, "inter", 0.0))
    if not np.isfinite(slope) or slope == 0.0:
        slope, inter = 1.0, 0.0  # NIfTI-1: scl_slope == 0 means "no scaling"
    values = apply_rescale(raw, slope, inter)
    data: np.ndarray
    if lazy and isinstance(values, np.memmap) and values.transpose(2, 1, 0).flags.c_contiguous:
        data = values.transpose(2, 1, 0)
        data.flags.writeable = False  # a view of the file: never written
    else:
        data = to_native(np.ascontiguousarray(values.transpose(2, 1, 0)))

    space_unit = hdr.get_xyzt_units()[0]
    scale = _UNIT_TO_MM.get(space_unit, 1.0)
    zooms = [abs(float(z)) * scale for z in hdr.get_zooms()[:3]]
    affine = np.asarray(img.affine, dtype=float)
    oriented = int(hdr["qform_code"]) > 0 or int(hdr["sform_code"]) > 0
    direction = None
    if oriented:
        lps = RAS_TO_LPS @ affine[:3, :]
        spacing, direction = split_linear(lps[:3, :3] * scale, p)
        zooms = list(spacing)
        origin = xyz(float(v) * scale for v in lps[:3, 3])
    else:
        origin = xyz(float(v) * scale for v in affine[:3, 3])
    meta: dict[str, Any] = {
        "format": "nifti",
        "stored_dtype": hdr.get_data_dtype().str,
        "scl_slope": slope,
        "scl_inter": inter,
        "affine": affine.tolist(),
        "qform_code": int(hdr["qform_code"]),
        "sform_code": int(hdr["sform_code"]),
        "spatial_unit": space_unit,
    }
    try:
        return Volume(
            data=data,
            spacing=xyz(zooms),
            origin=origin,
            source=f"NIfTI {p.name}",
            meta=meta,
            direction=direction,
        )
    except ValueError as exc:
        raise HeaderError(
            p,
            f"invalid NIfTI geometry: {exc}",
            expected="pixdim[1:4] > 0",
            found=hdr.get_zooms()[:3],
        ) from None
