"""MetaImage volumes (``.mha`` one file, ``.mhd`` header + data file) via SimpleITK.

SimpleITK (ITK's MetaImageIO) is the reference reader of the format: it handles every
``ElementType``, byte order, ``CompressedData``, ``ElementDataFile = LIST`` and the
header-only variants. ``sitk.GetArrayFromImage`` returns ``[z, y, x]`` (C order), the
Volume's order.

Geometry and orientation (MetaIO keys, read by ITK into LPS):

* ``ElementSpacing`` → ``spacing``; ``Offset`` (or ``Position``/``Origin``) → ``origin``;
* ``TransformMatrix`` (or ``Rotation``/``Orientation``), 9 numbers, row-major, column ``a``
  the direction of index axis ``a`` → ``direction`` (ITK's ``GetDirection()``);
* without a matrix, ``AnatomicalOrientation`` (three letters in ITK's *from* convention:
  ``RAI`` means x runs from Right to Left, y from Anterior to Posterior, z from Inferior to
  Superior — the identity in LPS, which is what ITK writes for it) gives the direction;
* with neither, the orientation is unknown (``direction = None``; ITK's identity is used).

Multi-component (vector, RGB) images and images of other than 3 dimensions are refused.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from ._common import PathLike, split_linear, to_native
from ._types import Volume
from .errors import HeaderError, UnsupportedFormatError

_MATRIX_KEYS = ("transformmatrix", "rotation", "orientation")
# ITK "from" letters -> the LPS direction the axis runs towards.
_FROM_LETTER = {
    "R": (1.0, 0.0, 0.0),
    "L": (-1.0, 0.0, 0.0),
    "A": (0.0, 1.0, 0.0),
    "P": (0.0, -1.0, 0.0),
    "I": (0.0, 0.0, 1.0),
    "S": (0.0, 0.0, -1.0),
}


def read_header_fields(path: PathLike, limit: int = 1 << 16) -> dict[str, str]:
    """The ``Key = Value`` lines of a MetaImage header, keys lower-cased, up to
    ``ElementDataFile`` (the last header line)."""
    with open(path, "rb") as f:
        head = f.read(limit)
    out: dict[str, str] = {}
    for raw in head.split(b"\n"):
        line = raw.decode("latin-1").strip()
        key, sep, val = line.partition("=")
        if not sep:
            if line:
                break  # binary data or a malformed line: the header ends
            continue
        k = key.strip().lower()
        out[k] = val.strip()
        if k == "elementdatafile":
            break
    return out


def direction_from_letters(code: str) -> np.ndarray | None:
    """Direction (columns) of ITK's ``AnatomicalOrientation`` letters, or ``None`` if the
    code is not three letters naming three different axes."""
    c = code.strip().upper()
    if not re.fullmatch(r"[RLAPIS]{3}", c):
        return None
    cols = np.array([_FROM_LETTER[ch] for ch in c]).T
    if abs(abs(np.linalg.det(cols)) - 1.0) > 1e-9:
        return None
    return cols


def read_metaimage(path: PathLike) -> Volume:
    """Read a ``.mha``/``.mhd`` file into a :class:`Volume` (see module docstring)."""
    import SimpleITK  # lazy: a large library

    sitk: Any = SimpleITK

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"MetaImage file not found: {p}")
    fields = read_header_fields(p)
    if "ndims" not in fields and "dimsize" not in fields:
        raise HeaderError(
            p, "not a MetaImage header", expected="'NDims = 3' and 'DimSize = ...'", found=fields
        )
    try:
        reader = sitk.ImageFileReader()
        reader.SetImageIO("MetaImageIO")
        reader.SetFileName(str(p))
        img = reader.Execute()
    except RuntimeError as exc:
        msg = str(exc).strip().splitlines()
        raise HeaderError(p, f"MetaImage unreadable: {msg[-1] if msg else exc}") from None
    if img.GetDimension() != 3:
        raise UnsupportedFormatError(
            p, "MetaImage is not 3-D", expected="NDims = 3", found=img.GetDimension()
        )
    if img.GetNumberOfComponentsPerPixel() != 1:
        raise UnsupportedFormatError(
            p,
            "multi-component MetaImage (vector/colour) is not supported",
            expected="ElementNumberOfChannels = 1",
            found=img.GetNumberOfComponentsPerPixel(),
        )
    data = to_native(np.ascontiguousarray(sitk.GetArrayFromImage(img)))
    spacing = tuple(float(v) for v in img.GetSpacing())
    origin = tuple(float(v) for v in img.GetOrigin())
    meta: dict[str, Any] = {
        "format": "metaimage",
        "stored_dtype": data.dtype.str,
        "element_type": fields.get("elementtype"),
    }
    direction = None
    if any(k in fields for k in _MATRIX_KEYS):
        lin = np.asarray(img.GetDirection(), dtype=np.float64).reshape(3, 3)
        _, direction = split_linear(lin, p)
        meta["orientation_from"] = "TransformMatrix"
    elif "anatomicalorientation" in fields:
        cols = direction_from_letters(fields["anatomicalorientation"])
        if cols is not None:
            direction = tuple(tuple(float(v) for v in row) for row in cols)
            meta["orientation_from"] = f"AnatomicalOrientation {fields['anatomicalorientation']}"
    if "anatomicalorientation" in fields:
        meta["anatomical_orientation"] = fields["anatomicalorientation"]
    try:
        return Volume(
            data=data,
            spacing=spacing,  # type: ignore[arg-type]
            origin=origin,  # type: ignore[arg-type]
            source=f"MetaImage {p.name}",
            meta=meta,
            direction=direction,
        )
    except ValueError as exc:
        raise HeaderError(p, f"invalid MetaImage geometry: {exc}") from None
