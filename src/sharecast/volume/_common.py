"""Helpers shared by the readers: data-type names, byte order, rescaling, 3-vectors."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from .errors import HeaderError, UnknownDtypeError, VolumeError

PathLike = str | os.PathLike[str]

# Accepted data-type spellings (numpy names, C names, VTK legacy names, NRRD names)
# mapped to the byte-order-free numpy code.
_DTYPE_NAMES: dict[str, str] = {}
for _code, _names in {
    "u1": ("uint8", "u1", "uchar", "unsigned_char", "unsigned char", "ubyte", "uint8_t"),
    "i1": ("int8", "i1", "char", "signed_char", "signed char", "byte", "int8_t"),
    "u2": ("uint16", "u2", "ushort", "unsigned_short", "unsigned short", "uint16_t"),
    "i2": ("int16", "i2", "short", "int16_t"),
    "u4": ("uint32", "u4", "uint", "unsigned_int", "unsigned int", "uint32_t"),
    "i4": ("int32", "i4", "int", "int32_t"),
    "u8": ("uint64", "u8", "unsigned_long", "uint64_t", "ulonglong"),
    "i8": ("int64", "i8", "long", "int64_t", "longlong"),
    "f2": ("float16", "f2", "half"),
    "f4": ("float32", "f4", "float", "single"),
    "f8": ("float64", "f8", "double"),
}.items():
    for _n in _names:
        _DTYPE_NAMES[_n] = _code

ACCEPTED_DTYPES = (
    "uint8",
    "int8",
    "uint16",
    "int16",
    "uint32",
    "int32",
    "uint64",
    "int64",
    "float16",
    "float32",
    "float64",
)

_ENDIAN_NAMES = {
    "little": "<",
    "le": "<",
    "<": "<",
    "l": "<",
    "big": ">",
    "be": ">",
    ">": ">",
    "b": ">",
}


def read_head(path: PathLike, n: int = 512) -> bytes:
    """The first ``n`` bytes of a file (fewer if it is shorter)."""
    with open(path, "rb") as f:
        return f.read(n)


def parse_endian(endian: str | None, path: PathLike | None = None) -> str | None:
    """``'little'|'le'|'<'`` -> ``'<'``, ``'big'|'be'|'>'`` -> ``'>'``, ``None`` -> ``None``."""
    if endian is None:
        return None
    key = str(endian).strip().lower()
    if key in ("native", "="):
        return "<" if np.little_endian else ">"
    if key not in _ENDIAN_NAMES:
        raise HeaderError(
            path, "unknown endianness", expected="'little' or 'big'", found=repr(endian)
        )
    return _ENDIAN_NAMES[key]


def parse_dtype(
    dtype: Any, endian: str | None = None, path: PathLike | None = None
) -> tuple[np.dtype, bool]:
    """Turn a data-type name (and optional endianness) into a numpy dtype with byte order.

    Returns ``(dtype, endian_assumed)``; ``endian_assumed`` is true for a multi-byte
    type whose byte order was given neither in the name (``'>u2'``) nor by ``endian``
    (little-endian is then assumed).
    """
    order_from_name: str | None = None
    if isinstance(dtype, np.dtype) or (isinstance(dtype, type) and issubclass(dtype, np.generic)):
        dt = np.dtype(dtype)
        code = f"{dt.kind}{dt.itemsize}"
        if dt.byteorder in "<>":
            order_from_name = dt.byteorder
        if code not in _DTYPE_NAMES:
            raise UnknownDtypeError(
                path, "unsupported data type", expected=ACCEPTED_DTYPES, found=str(dt)
            )
    else:
        name = str(dtype).strip().lower()
        if name[:1] in "<>=|" and len(name) > 1:
            order_from_name = {"<": "<", ">": ">"}.get(name[0])
            name = name[1:]
        if name not in _DTYPE_NAMES:
            raise UnknownDtypeError(
                path, "unknown data type", expected=ACCEPTED_DTYPES, found=repr(dtype)
            )
        code = _DTYPE_NAMES[name]
    order = parse_endian(endian, path)
    if order_from_name and order and order_from_name != order:
        raise HeaderError(
            path,
            "data type and endianness disagree",
            expected=f"byte order {order_from_name} (from {dtype!r})",
            found=f"endian={endian!r}",
        )
    order = order or order_from_name
    itemsize = int(code[1:])
    assumed = itemsize > 1 and order is None
    if itemsize == 1:
        return np.dtype(code), False
    return np.dtype((order or "<") + code), assumed


def to_native(arr: np.ndarray) -> np.ndarray:
    """A C-contiguous, writeable array in the machine's byte order (copies if needed)."""
    if arr.dtype.byteorder not in ("=", "|") and arr.dtype.byteorder != (
        "<" if np.little_endian else ">"
    ):
        arr = arr.astype(arr.dtype.newbyteorder("="))
    if not arr.flags.c_contiguous or not arr.flags.writeable:
        arr = np.array(arr, order="C", copy=True)
    return arr


_INT_LADDER = (np.uint8, np.int8, np.uint16, np.int16, np.uint32, np.int32, np.int64)


def apply_rescale(
    arr: np.ndarray,
    slope: float,
    intercept: float,
    *,
    stored_range: tuple[int, int] | None = None,
) -> np.ndarray:
    """Return ``slope * arr + intercept`` (DICOM RescaleSlope/Intercept, NIfTI scl_slope/inter).

    Identity (1, 0) returns ``arr`` unchanged. An integer slope and intercept on integer
    data give exact integers in the smallest integer type holding the result range
    (CT: slope 1, intercept -1024 gives int16 Hounsfield units); otherwise float32
    (float64 input stays float64).  ``stored_range``: the ``(min, max)`` of the whole
    volume when ``arr`` is a part of it (a lazily read slab gets the whole volume's type).
    """
    slope = float(slope)
    intercept = float(intercept)
    if slope == 1.0 and intercept == 0.0:
        return arr
    if arr.dtype.kind in "ui" and slope.is_integer() and intercept.is_integer():
        if stored_range is not None:
            lo, hi = int(stored_range[0]), int(stored_range[1])
        else:
            lo, hi = (int(arr.min()), int(arr.max())) if arr.size else (0, 0)
        ends = [lo * int(slope) + int(intercept), hi * int(slope) + int(intercept)]
        rlo, rhi = min(ends), max(ends)
        for t in _INT_LADDER:
            info = np.iinfo(t)
            if info.min <= rlo and rhi <= info.max:
                out = arr.astype(np.int64) * int(slope) + int(intercept)
                return out.astype(t)
    out_t = np.float64 if arr.dtype == np.float64 else np.float32
    return (arr.astype(np.float64) * slope + intercept).astype(out_t)


def xyz(values: Iterable[Any]) -> tuple[float, float, float]:
    """Three numbers (x, y, z) as a float triple (:class:`VolumeError` unless three)."""
    t = tuple(float(v) for v in values)
    if len(t) != 3:
        raise VolumeError(f"expected three numbers (x, y, z), got {len(t)}: {t}")
    return t[0], t[1], t[2]


def vec3(
    value: Any, what: str, path: PathLike | None = None, *, positive: bool = False
) -> tuple[float, float, float]:
    """Validate a 3-vector (spacing, origin) and return it as floats."""
    try:
        seq = [float(v) for v in (value if isinstance(value, Sequence | np.ndarray) else [value])]
    except (TypeError, ValueError):
        raise HeaderError(
            path, f"{what} must be three numbers", expected="3 numbers", found=repr(value)
        ) from None
    if (
        len(seq) != 3
        or not all(math.isfinite(v) for v in seq)
        or (positive and not all(v > 0 for v in seq))
    ):
        need = "3 positive finite numbers" if positive else "3 finite numbers"
        raise HeaderError(path, f"invalid {what}", expected=need, found=repr(value))
    return seq[0], seq[1], seq[2]


def dims3(value: Any, path: PathLike | None = None) -> tuple[int, int, int]:
    """Validate dims ``(nx, ny, nz)``: three positive integers."""
    try:
        seq = [int(v) for v in value]
        ok = len(seq) == 3 and all(
            v > 0 and float(v) == float(w) for v, w in zip(seq, value, strict=True)
        )
    except (TypeError, ValueError):
        ok, seq = False, []
    if not ok:
        raise HeaderError(
            path, "invalid dims", expected="3 positive integers (nx, ny, nz)", found=repr(value)
        )
    return seq[0], seq[1], seq[2]


#: ``diag(-1, -1, 1)``: RAS (NIfTI, nibabel) ↔ LPS (DICOM, ITK, the Volume) in both directions.
RAS_TO_LPS = np.diag([-1.0, -1.0, 1.0])


def split_linear(
    lin: Any, path: PathLike | None = None
) -> tuple[tuple[float, float, float], tuple[tuple[float, ...], ...]]:
    """Split a 3x3 voxel-to-world matrix ``M = D · diag(s)`` into spacing ``s`` (the column
    lengths) and the unit-column direction ``D`` (as rows, the form ``Volume.direction``
    takes)."""
    m = np.asarray(lin, dtype=np.float64)
    if m.shape != (3, 3) or not np.all(np.isfinite(m)):
        raise HeaderError(path, "invalid voxel-to-world matrix", expected="finite 3x3", found=m)
    norms = np.linalg.norm(m, axis=0)
    if not np.all(norms > 0) or abs(np.linalg.det(m / np.where(norms > 0, norms, 1))) < 1e-6:
        raise HeaderError(
            path, "singular voxel-to-world matrix", expected="independent axes", found=m.tolist()
        )
    d = m / norms
    spacing = (float(norms[0]), float(norms[1]), float(norms[2]))
    return spacing, tuple(tuple(float(v) for v in row) for row in d)
