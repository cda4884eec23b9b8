"""Raw volumes (``.raw``, ``.bin``, and their gzip'd ``.gz`` forms).

A raw file is the bare voxel payload, X fastest (``np.frombuffer(b, dt).reshape(nz, ny, nx)``),
optionally after ``header_bytes`` of header to skip. Gzip is detected from the magic bytes
``1f 8b``, not from the name. The geometry comes from, in order of precedence:

1. keyword arguments of :func:`read_raw`;
2. a JSON sidecar beside the file, the first that exists of ``FILE.json`` (e.g.
   ``head.raw.json``, ``head.raw.gz.json``) and ``FILE``-minus-extensions ``.json``
   (``head.json``).  Keys (all optional, unknown keys are an error)::

       {"dims": [nx, ny, nz],             # X varies fastest
        "dtype": "uint16",                # numpy / C / VTK name, or "<u2", ">i2", ...
        "endian": "little" | "big",       # for multi-byte types
        "spacing": [dx, dy, dz],          # world units (mm)
        "origin": [x, y, z],              # world position of voxel [0, 0, 0]
        "header_bytes": 0,                # bytes to skip before the payload
        "meta": {"modality": "CT", ...}}  # merged into Volume.meta

3. the file-name convention of the shared data sets,
   ``NAME_NXxNYxNZ_DTYPE[_le|_be].raw[.gz]`` (``cthead_256x256x113_uint16_be.raw.gz``);
4. for spacing only, a built-in table of the data sets in ``shared/data/README.md``
   (matched on name *and* dims), then 1 mm, which is then recorded as assumed.

``Volume.meta["provenance"]`` records where each of dims, dtype, endian, spacing and
origin came from; a multi-byte type with no stated byte order is read little-endian and
recorded as assumed.
"""

from __future__ import annotations

import gzip
import json
import re
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from ._common import PathLike, dims3, parse_dtype, to_native, vec3
from ._types import Volume
from .errors import (
    HeaderError,
    MissingMetadataError,
    SizeMismatchError,
    TruncatedFileError,
    VolumeFormatError,
)

GZIP_MAGIC = b"\x1f\x8b"

_NAME_RE = re.compile(
    r"^(?P<name>.+?)_(?P<nx>\d+)x(?P<ny>\d+)x(?P<nz>\d+)_(?P<dtype>(?:u?int|float)\d+)"
    r"(?:_(?P<endian>le|be))?\.(?:raw|bin)(?:\.gz)?$",
    re.IGNORECASE,
)

# Spacings stated in shared/data/README.md, keyed by (name, dims); "assumed" marks a value
# the README itself only quotes as usual, not as known.
KNOWN_SPACINGS: dict[tuple[str, tuple[int, int, int]], tuple[tuple[float, float, float], str]] = {
    ("headsq", (64, 64, 93)): ((3.2, 3.2, 1.5), "stated"),
    ("headmrvolume", (48, 62, 42)): ((4.0, 4.0, 4.0), "stated"),
    ("cthead", (256, 256, 113)): ((1.0, 1.0, 2.0), "assumed"),
    ("bucky", (32, 32, 32)): ((1.0, 1.0, 1.0), "stated"),
    ("ironprot", (68, 68, 68)): ((1.0, 1.0, 1.0), "stated"),
    ("bonsai", (256, 256, 256)): ((1.0, 1.0, 1.0), "stated"),
    ("engine", (256, 256, 128)): ((1.0, 1.0, 1.0), "stated"),
    ("tooth", (103, 94, 161)): ((1.0, 1.0, 1.0), "stated"),
    ("neghip", (64, 64, 64)): ((1.0, 1.0, 1.0), "stated"),
    ("nucleon", (41, 41, 41)): ((1.0, 1.0, 1.0), "stated"),
    ("fuel", (64, 64, 64)): ((1.0, 1.0, 1.0), "stated"),
    ("hydrogen_atom", (128, 128, 128)): ((1.0, 1.0, 1.0), "stated"),
}

#: The command-line options that give a raw file's missing geometry (for messages).
_FLAGS = {"dims": "--dims NX NY NZ", "dtype": "--dtype TYPE"}
SIDECAR_KEYS = ("dims", "dtype", "endian", "spacing", "origin", "header_bytes", "meta")


def parse_raw_name(path: PathLike) -> dict[str, Any] | None:
    """Geometry from a ``NAME_NXxNYxNZ_DTYPE[_le|_be].raw[.gz]`` file name, or ``None``.

    >>> parse_raw_name("cthead_256x256x113_uint16_be.raw.gz")["dims"]
    (256, 256, 113)
    """
    m = _NAME_RE.match(Path(path).name)
    if not m:
        return None
    out: dict[str, Any] = {
        "name": m["name"],
        "dims": (int(m["nx"]), int(m["ny"]), int(m["nz"])),
        "dtype": m["dtype"].lower(),
    }
    if m["endian"]:
        out["endian"] = "little" if m["endian"].lower() == "le" else "big"
    return out


def known_spacing(
    name: str, dims: tuple[int, int, int]
) -> tuple[tuple[float, float, float], str] | None:
    """Spacing of a shared data set from the built-in table (``name`` may carry a suffix)."""
    name = name.lower()
    for (key, kdims), value in KNOWN_SPACINGS.items():
        if kdims == tuple(dims) and (name == key or name.startswith(key + "_")):
            return value
    return None


def sidecar_candidates(path: PathLike) -> list[Path]:
    """Sidecar paths tried for ``path``, in order: ``FILE.json``, then shorter stems."""
    p = Path(path)
    out = [p.with_name(p.name + ".json")]
    stem = p.name
    while "." in stem:
        stem = stem.rsplit(".", 1)[0]
        out.append(p.with_name(stem + ".json"))
    return out


def read_sidecar(path: PathLike) -> tuple[dict[str, Any], Path | None]:
    """Load the first sidecar that exists for ``path`` (``({}, None)`` if there is none)."""
    for cand in sidecar_candidates(path):
        if cand.is_file():
            try:
                obj = json.loads(cand.read_text(encoding="utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise HeaderError(cand, f"sidecar is not valid JSON: {exc}") from None
            if not isinstance(obj, dict):
                raise HeaderError(
                    cand,
                    "sidecar must be a JSON object",
                    expected="{...}",
                    found=type(obj).__name__,
                )
            unknown = sorted(set(obj) - set(SIDECAR_KEYS))
            if unknown:
                raise HeaderError(
                    cand, "unknown sidecar keys", expected=list(SIDECAR_KEYS), found=unknown
                )
            if "meta" in obj and not isinstance(obj["meta"], dict):
                raise HeaderError(
                    cand,
                    "sidecar 'meta' must be an object",
                    expected="{...}",
                    found=type(obj["meta"]).__name__,
                )
            return obj, cand
    return {}, None


def _read_payload(
    path: Path, offset: int, dt: np.dtype, count: int, lazy: bool = False
) -> tuple[np.ndarray, bool]:
    """The ``count`` elements after ``offset`` header bytes; checks the exact total size.
    ``lazy``: an uncompressed payload is memory-mapped read-only (never read whole)."""
    nbytes = count * dt.itemsize
    with path.open("rb") as f:
        magic = f.read(2)
    compressed = magic == GZIP_MAGIC
    if compressed:
        try:
            with gzip.open(path, "rb") as g:
                blob = bytearray(g.read())  # writeable, so the array needs no copy
        except EOFError:
            raise TruncatedFileError(path, "gzip stream ends early (truncated .gz file)") from None
        except (gzip.BadGzipFile, zlib.error) as exc:
            raise VolumeFormatError(path, f"corrupt gzip data: {exc}") from None
        total = len(blob)
    else:
        total = path.stat().st_size
        blob = bytearray()
    expected = offset + nbytes
    what = "decompressed size" if compressed else "file size"
    if total < expected:
        raise TruncatedFileError(
            path,
            f"raw {what} too small (truncated?)",
            expected=f"{expected} bytes",
            found=f"{total} bytes",
        )
    if total > expected:
        hint = ""
        if offset == 0:
            extra = total - expected
            hint = (
                f"; if it starts with a {extra}-byte header, skip it with --header-bytes "
                f"{extra} (header_bytes={extra} in Python)"
            )
        raise SizeMismatchError(
            path,
            f"raw {what} does not match dims x itemsize{hint}",
            expected=f"{expected} bytes",
            found=f"{total} bytes",
        )
    if compressed:
        return np.frombuffer(blob, dtype=dt, count=count, offset=offset), True
    if lazy:
        return np.memmap(path, dtype=dt, mode="r", offset=offset, shape=(count,)), False
    return np.fromfile(path, dtype=dt, count=count, offset=offset), False


def read_raw(
    path: PathLike,
    *,
    dims: tuple[int, int, int] | None = None,
    dtype: Any = None,
    endian: str | None = None,
    spacing: tuple[float, float, float] | None = None,
    origin: tuple[float, float, float] | None = None,
    header_bytes: int | None = None,
    sidecar: bool = True,
    lazy: bool = False,
) -> Volume:
    """Read a raw (or gzip'd raw) volume; see the module docstring for where geometry comes from.

    ``lazy=True``: an uncompressed file is memory-mapped read-only (``Volume.data`` is a
    ``numpy.memmap`` in the file's byte order; readers of slabs touch only those pages);
    a gzip'd one is read whole (it cannot be mapped).

    Args:
        path: the ``.raw``/``.bin``/``.gz`` file.
        dims: ``(nx, ny, nz)``, X fastest in the file.
        dtype: element type (``"uint16"``, ``"<i2"``, ``np.float32``, VTK names ...).
        endian: ``"little"``/``"big"`` for multi-byte types.
        spacing: voxel size ``(dx, dy, dz)``; origin: world position of voxel ``[0,0,0]``.
        header_bytes: bytes to skip before the payload.
        sidecar: look for a JSON sidecar (see module docstring).

    Returns:
        A :class:`Volume` in native byte order, ``data[z, y, x]``.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"raw volume not found: {p}")
    side, side_path = read_sidecar(p) if sidecar else ({}, None)
    from_name = parse_raw_name(p) or {}
    prov: dict[str, str] = {}
    side_src = f"sidecar {side_path.name}" if side_path else ""

    def pick(key: str, kw: Any) -> Any:
        if kw is not None:
            prov[key] = "keyword"
            return kw
        if key in side:
            prov[key] = side_src
            return side[key]
        if key in from_name:
            prov[key] = "file name"
            return from_name[key]
        return None

    dims_v = pick("dims", dims)
    dtype_v = pick("dtype", dtype)
    if dims_v is None or dtype_v is None:
        missing = [k for k, v in (("dims", dims_v), ("dtype", dtype_v)) if v is None]
        flags = " and ".join(_FLAGS[m] for m in missing)
        keywords = ", ".join(f"{m}=" for m in missing)
        raise MissingMetadataError(
            p,
            f"raw file without {' and '.join(missing)}: give {flags} ({keywords} in Python), "
            f"write a "
            f"sidecar {sidecar_candidates(p)[0].name}, or name the file "
            "NAME_NXxNYxNZ_DTYPE[_le|_be].raw",
        )
    nx, ny, nz = dims3(dims_v, side_path if prov["dims"].startswith("sidecar") else p)
    endian_v = pick("endian", endian)
    dt, assumed = parse_dtype(dtype_v, endian_v, p)
    if dt.itemsize > 1:
        prov["endian"] = "assumed little-endian" if assumed else prov.get("endian", "dtype")
    else:
        prov.pop("endian", None)
    hb = pick("header_bytes", header_bytes)
    hb = 0 if hb is None else hb
    if not isinstance(hb, int | np.integer) or isinstance(hb, bool) or hb < 0:
        raise HeaderError(p, "invalid header_bytes", expected="an integer >= 0", found=repr(hb))

    sp = pick("spacing", spacing)
    if sp is None:
        known = known_spacing(from_name.get("name", ""), (nx, ny, nz)) if from_name else None
        if known:
            sp, how = known
            prov["spacing"] = (
                "built-in table (README of shared/data)"
                if how == "stated"
                else "built-in table, ASSUMED (usually quoted; true spacing unknown)"
            )
        else:
            sp, prov["spacing"] = (1.0, 1.0, 1.0), "default, ASSUMED 1 1 1"
    spacing_v = vec3(sp, "spacing", p, positive=True)
    org = pick("origin", origin)
    if org is None:
        org, prov["origin"] = (0.0, 0.0, 0.0), "default 0 0 0"
    origin_v = vec3(org, "origin", p)

    flat, compressed = _read_payload(p, int(hb), dt, nx * ny * nz, lazy)
    data = flat.reshape(nz, ny, nx)
    data = data if isinstance(flat, np.memmap) else to_native(data)
    meta: dict[str, Any] = dict(side.get("meta", {}))
    meta.update(
        {
            "format": "raw.gz" if compressed else "raw",
            "stored_dtype": dt.str,
            "header_bytes": int(hb),
            "provenance": prov,
        }
    )
    parts = [
        f"raw{' (gzip)' if compressed else ''} {p.name}",
        f"{nx}x{ny}x{nz} {dt.str}",
        f"spacing {spacing_v} from {prov['spacing']}",
    ]
    return Volume(data=data, spacing=spacing_v, origin=origin_v, source="; ".join(parts), meta=meta)
