"""NumPy volumes: ``.npy`` (one array) and ``.npz`` (``data`` + optional geometry).

The array is taken as ``data[z, y, x]`` (the :class:`Volume` convention). In an ``.npz``
the volume is the array named ``data``, or the only array other than ``spacing`` and
``origin``; optional ``spacing`` and ``origin`` arrays of three numbers (x, y, z order)
give the geometry. Keyword arguments override both. Pickled (object) arrays are refused.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ._common import PathLike, to_native, vec3
from ._types import Volume
from .errors import HeaderError, TruncatedFileError, UnsupportedFormatError

_GEOMETRY_KEYS = ("spacing", "origin")


def _check_array(arr: np.ndarray, p: Path, what: str) -> np.ndarray:
    if arr.dtype.kind not in "uifb":
        raise UnsupportedFormatError(
            p,
            f"{what} has an unsupported data type",
            expected="integer, float or bool",
            found=str(arr.dtype),
        )
    if arr.ndim != 3:
        raise UnsupportedFormatError(
            p, f"{what} is not 3-D", expected="shape (nz, ny, nx)", found=f"shape {arr.shape}"
        )
    if arr.dtype.kind == "b":
        arr = arr.astype(np.uint8)
    return to_native(arr)


def read_npy(
    path: PathLike, *, spacing: Any = None, origin: Any = None, lazy: bool = False
) -> Volume:
    """Read a ``.npy`` array ``[z, y, x]``; ``spacing``/``origin`` default to 1 and 0.

    ``lazy=True``: memory-mapped read-only (``mmap_mode="r"``), never read whole (a
    Fortran-order or bool array is still read into memory)."""
    p = Path(path)
    try:
        arr = np.load(p, allow_pickle=False, mmap_mode="r" if lazy else None)
    except FileNotFoundError:
        raise
    except (EOFError, ValueError, OSError) as exc:
        msg = str(exc)
        if "pickle" in msg.lower():
            raise UnsupportedFormatError(p, "object arrays (pickles) are refused") from None
        raise TruncatedFileError(
            p, f".npy payload unreadable (truncated or corrupt): {msg}"
        ) from None
    if not isinstance(arr, np.ndarray):
        raise UnsupportedFormatError(
            p, "not a .npy array", expected="ndarray", found=type(arr).__name__
        )
    mapped = (
        lazy and isinstance(arr, np.memmap) and arr.flags.c_contiguous and arr.dtype.kind != "b"
    )
    data = (
        arr
        if mapped and arr.ndim == 3 and arr.dtype.kind in "uif"
        else _check_array(arr, p, "array")
    )
    sp = vec3(spacing if spacing is not None else (1, 1, 1), "spacing", p, positive=True)
    org = vec3(origin if origin is not None else (0, 0, 0), "origin", p)
    meta = {
        "format": "npy",
        "spacing_from": "keyword" if spacing is not None else "default, ASSUMED 1 1 1",
    }
    return Volume(data=data, spacing=sp, origin=org, source=f"npy {p.name}", meta=meta)


def read_npz(
    path: PathLike, *, key: str | None = None, spacing: Any = None, origin: Any = None
) -> Volume:
    """Read an ``.npz``: array ``key`` (default ``data`` or the only one) plus geometry."""
    p = Path(path)
    try:
        z = np.load(p, allow_pickle=False)
    except FileNotFoundError:
        raise
    except (zipfile.BadZipFile, EOFError, ValueError, OSError) as exc:
        raise TruncatedFileError(
            p, f".npz archive unreadable (truncated or corrupt): {exc}"
        ) from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise UnsupportedFormatError(
            p, "not an .npz archive", expected=".npz", found=type(z).__name__
        )
    with z:
        names = list(z.files)
        if key is None:
            if "data" in names:
                key = "data"
            else:
                cands = [n for n in names if n not in _GEOMETRY_KEYS]
                if len(cands) != 1:
                    raise HeaderError(
                        p,
                        "cannot tell which array is the volume; name it with --npz-key NAME "
                        "(key= in Python)",
                        expected="an array named 'data' or a single array",
                        found=names,
                    )
                key = cands[0]
        if key not in names:
            raise HeaderError(p, "array not in archive", expected=key, found=names)
        try:
            arr = z[key]
            geo = {k: z[k] for k in _GEOMETRY_KEYS if k in names}
        except (zipfile.BadZipFile, EOFError, ValueError, OSError) as exc:
            raise TruncatedFileError(p, f"array {key!r} unreadable: {exc}") from None
    data = _check_array(arr, p, f"array {key!r}")
    meta: dict[str, Any] = {"format": "npz", "array": key}
    if spacing is not None:
        sp_raw, meta["spacing_from"] = spacing, "keyword"
    elif "spacing" in geo:
        sp_raw, meta["spacing_from"] = np.ravel(geo["spacing"]).tolist(), "npz 'spacing'"
    else:
        sp_raw, meta["spacing_from"] = (1, 1, 1), "default, ASSUMED 1 1 1"
    if origin is not None:
        org_raw = origin
    elif "origin" in geo:
        org_raw = np.ravel(geo["origin"]).tolist()
    else:
        org_raw = (0, 0, 0)
    sp = vec3(sp_raw, "spacing", p, positive=True)
    org = vec3(org_raw, "origin", p)
    return Volume(data=data, spacing=sp, origin=org, source=f"npz {p.name}[{key}]", meta=meta)
