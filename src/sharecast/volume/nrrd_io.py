"""NRRD volumes (``.nrrd``, detached ``.nhdr``) via pynrrd.

Geometry: NRRD lists axes fastest first (x, y, z); pynrrd is asked for C order so the
array is ``data[z, y, x]`` directly. For each spatial axis ``a`` with direction vector
``v_a`` (``space directions``), ``spacing_a = |v_a|`` and the unit vector ``v_a / |v_a|``
is recorded in ``meta["direction"]`` (columns = x, y, z axes, in the file's ``space``).
Without ``space directions`` the per-axis ``spacings`` field is used, else 1 (recorded as
assumed). ``origin`` is ``space origin`` (else 0).

Orientation: when ``space`` names a patient frame — ``left-posterior-superior`` (LPS),
``right-anterior-superior`` (RAS) or ``left-anterior-superior`` (LAS), also their
``scanner-``/3-letter spellings — and ``space directions`` are given, the directions and
the origin are converted to LPS (``x → −x`` for R…, ``y → −y`` for …A…) and become
``Volume.direction`` / ``Volume.origin``. Any other ``space`` (``3D-right-handed``,
``scanner-xyz``) or none: orientation unknown, the origin as written.
Non-spatial axes of size 1 (``kinds: list ...``) are dropped; larger ones (vector or
colour data) are not supported.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ._common import PathLike, to_native, xyz
from ._types import Volume
from .errors import (
    HeaderError,
    SizeMismatchError,
    TruncatedFileError,
    UnknownDtypeError,
    UnsupportedFormatError,
)

NRRD_MAGIC = b"NRRD000"
_SPATIAL_KINDS = {"domain", "space"}
# NRRD patient spaces -> the sign flips that take their coordinates to LPS.
_LPS_FLIP: dict[str, tuple[float, float, float]] = {}
for _names, _flip in (
    (("left-posterior-superior", "scanner-left-posterior-superior", "lps"), (1, 1, 1)),
    (("right-anterior-superior", "scanner-right-anterior-superior", "ras"), (-1, -1, 1)),
    (("left-anterior-superior", "scanner-left-anterior-superior", "las"), (1, -1, 1)),
):
    for _n in _names:
        _LPS_FLIP[_n] = (float(_flip[0]), float(_flip[1]), float(_flip[2]))


def _spatial_axes(header: dict[str, Any], ndim: int) -> list[bool]:
    """Which file axes (fastest first) are spatial."""
    dirs = header.get("space directions")
    if dirs is not None:
        d = np.asarray(dirs, dtype=float)
        return [bool(np.all(np.isfinite(row))) for row in d]
    kinds = header.get("kinds")
    if kinds is not None:
        return [str(k).lower() in _SPATIAL_KINDS for k in kinds]
    return [True] * ndim


def _mapped_payload(p: Path, header: dict[str, Any]) -> np.ndarray | None:
    """The payload of an attached raw-encoded NRRD as a read-only memory map (C order:
    the header's sizes reversed), or None when it cannot be mapped (compressed, detached,
    skips, a size that does not match: the whole read reports those)."""
    from nrrd.reader import _determine_datatype

    if str(header.get("encoding", "")).lower() != "raw":
        return None
    if any(k in header for k in ("data file", "datafile", "line skip", "byte skip")):
        return None
    with p.open("rb") as fh:
        head = fh.read(1 << 16)
    end = head.find(b"\n\n")
    if end < 0:
        return None
    offset = end + 2
    try:
        dt = np.dtype(_determine_datatype(header))
    except Exception:  # noqa: BLE001 - the whole read reports the bad type
        return None
    sizes = [int(v) for v in header["sizes"]]
    if offset + math.prod(sizes) * dt.itemsize != p.stat().st_size:
        return None
    return np.memmap(p, dtype=dt, mode="r", offset=offset, shape=tuple(reversed(sizes)))


def read_nrrd(path: PathLike, *, lazy: bool = False) -> Volume:
    """Read a NRRD file into a :class:`Volume` (see module docstring for the geometry).

    ``lazy=True``: a raw-encoded payload in the same file is memory-mapped read-only
    (``Volume.data`` a ``numpy.memmap`` in the file's byte order); gzip/bz2 encodings,
    detached data and skips are read whole."""
    import nrrd  # lazy: keeps ``import sharecast.volume`` light

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"NRRD file not found: {p}")
    with p.open("rb") as fh:
        magic = fh.read(8)
    if not magic.startswith(NRRD_MAGIC):
        raise HeaderError(
            p, "not a NRRD file (bad magic line)", expected="'NRRD000x'", found=repr(magic)
        )
    try:
        with p.open("rb") as fh:
            header = nrrd.read_header(fh)
    except (nrrd.NRRDError, ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
        raise HeaderError(p, f"corrupt NRRD header: {exc}") from None
    for key in ("type", "sizes", "dimension"):
        if key not in header:
            raise HeaderError(p, f"NRRD header lacks required field '{key}'")
    mapped = _mapped_payload(p, header) if lazy else None
    try:
        if mapped is not None:
            data = mapped
        else:
            with p.open("rb") as fh:
                nrrd.read_header(fh)
                data = nrrd.read_data(header, fh, str(p), index_order="C")
    except nrrd.NRRDError as exc:
        msg = str(exc)
        if "Size of the data does not equal" in msg:
            sizes = [int(s) for s in header["sizes"]]
            # pynrrd reports "expected-found=difference"; a positive difference is missing data
            too_short = not msg.rstrip().split("=")[-1].strip().startswith("-")
            cls = TruncatedFileError if too_short else SizeMismatchError
            raise cls(
                p,
                "NRRD payload size does not match the header",
                expected=f"{math.prod(sizes)} elements of {header['type']}",
                found=msg.split(":")[-1].strip(),
            ) from None
        raise HeaderError(p, f"NRRD header/data inconsistent: {msg}") from None
    except KeyError:
        raise UnknownDtypeError(
            p,
            "unknown NRRD data type",
            expected="a NRRD type name (int8 ... uint64, float, double)",
            found=repr(header["type"]),
        ) from None
    except (ValueError, EOFError, OSError) as exc:
        raise TruncatedFileError(
            p, f"NRRD payload unreadable (truncated or corrupt): {exc}"
        ) from None

    ndim = data.ndim
    spatial = _spatial_axes(header, ndim)
    if len(spatial) != ndim:
        raise HeaderError(
            p,
            "NRRD axis metadata does not match dimension",
            expected=f"{ndim} axes",
            found=f"{len(spatial)}",
        )
    c_spatial = spatial[::-1]  # C order: slowest (z) first
    drop = [ax for ax, s in enumerate(c_spatial) if not s]
    for ax in drop:
        if data.shape[ax] != 1:
            raise UnsupportedFormatError(
                p,
                "multi-component NRRD (vector/colour axis) is not supported",
                expected="a scalar volume",
                found=f"non-spatial axis of size {data.shape[ax]}",
            )
    data = np.squeeze(data, axis=tuple(drop)) if drop else data
    if data.ndim != 3:
        raise UnsupportedFormatError(
            p, "NRRD is not a 3-D volume", expected="3 spatial axes", found=f"shape {data.shape}"
        )
    spatial_idx = [a for a, s in enumerate(spatial) if s]  # file axes x, y, z

    meta: dict[str, Any] = {
        "format": "nrrd",
        "stored_dtype": data.dtype.str,
        "encoding": header.get("encoding"),
    }
    if "space" in header:
        meta["space"] = header["space"]
    flip = _LPS_FLIP.get(str(header.get("space", "")).strip().lower())
    direction = None
    dirs = header.get("space directions")
    if dirs is not None:
        vecs = np.asarray(dirs, dtype=float)[spatial_idx]
        norms = np.linalg.norm(vecs, axis=1)
        if not np.all(norms > 0):
            raise HeaderError(
                p, "zero-length space direction", expected="non-zero vectors", found=vecs.tolist()
            )
        spacing = xyz(norms)
        meta["direction"] = (vecs / norms[:, None]).T.tolist()
        meta["spacing_from"] = "space directions"
    elif "spacings" in header:
        sp = [float(s) for s in np.asarray(header["spacings"], dtype=float)[spatial_idx]]
        if all(math.isfinite(s) and s > 0 for s in sp):
            spacing, meta["spacing_from"] = xyz(sp), "spacings"
        else:
            spacing, meta["spacing_from"] = (1.0, 1.0, 1.0), "default, ASSUMED 1 1 1"
    else:
        spacing, meta["spacing_from"] = (1.0, 1.0, 1.0), "default, ASSUMED 1 1 1"
    if "space origin" in header:
        org = np.asarray(header["space origin"], dtype=float)
        if org.shape != (3,) or not np.all(np.isfinite(org)):
            raise HeaderError(
                p, "invalid space origin", expected="3 finite numbers", found=org.tolist()
            )
        origin = xyz(org)
    else:
        origin = (0.0, 0.0, 0.0)
    if flip is not None and dirs is not None:
        f = np.asarray(flip, dtype=np.float64)
        unit = np.asarray(meta["direction"], dtype=np.float64)  # columns, file space
        direction = tuple(tuple(float(v) for v in row) for row in f[:, None] * unit)
        origin = xyz(float(o) * float(fi) for o, fi in zip(origin, f, strict=True))
    try:
        return Volume(
            data=data if isinstance(data, np.memmap) else to_native(data),
            spacing=spacing,
            origin=origin,
            source=f"NRRD {p.name}",
            meta=meta,
            direction=direction,
        )
    except ValueError as exc:
        raise HeaderError(p, f"invalid NRRD geometry: {exc}") from None
