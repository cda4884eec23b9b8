"""Legacy VTK ``STRUCTURED_POINTS`` files (``.vtk``), ASCII or BINARY.

Layout (VTK File Formats, "Simple Legacy Formats")::

    # vtk DataFile Version x.x
    title line
    ASCII | BINARY
    DATASET STRUCTURED_POINTS
    DIMENSIONS nx ny nz
    SPACING dx dy dz          (version 1 files: ASPECT_RATIO)
    ORIGIN x y z
    POINT_DATA n              (n = nx*ny*nz)
    SCALARS name type [1]
    LOOKUP_TABLE name         (optional)
    <payload: n values, X fastest; binary payloads are big-endian>

The first ``SCALARS`` array of ``POINT_DATA`` is read; later sections are ignored.
Cell data, multi-component scalars and other dataset types are not supported.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ._common import PathLike, to_native, vec3
from ._types import Volume
from .errors import HeaderError, TruncatedFileError, UnknownDtypeError, UnsupportedFormatError

VTK_MAGIC = b"# vtk DataFile"

# VTK legacy type names -> numpy codes (binary payloads are big-endian).
VTK_TYPES = {
    "unsigned_char": "u1",
    "char": "i1",
    "unsigned_short": "u2",
    "short": "i2",
    "unsigned_int": "u4",
    "int": "i4",
    "unsigned_long": "u8",
    "long": "i8",
    "float": "f4",
    "double": "f8",
    "vtktypeint8": "i1",
    "vtktypeuint8": "u1",
    "vtktypeint16": "i2",
    "vtktypeuint16": "u2",
    "vtktypeint32": "i4",
    "vtktypeuint32": "u4",
    "vtktypeint64": "i8",
    "vtktypeuint64": "u8",
    "vtktypefloat32": "f4",
    "vtktypefloat64": "f8",
}


def _numbers(tokens: list[str], n: int, kind: type, p: Path, what: str) -> list[Any]:
    if len(tokens) != n:
        raise HeaderError(p, f"bad {what} line", expected=f"{n} numbers", found=tokens)
    try:
        return [kind(t) for t in tokens]
    except ValueError:
        raise HeaderError(p, f"bad {what} line", expected=f"{n} numbers", found=tokens) from None


def read_vtk(path: PathLike) -> Volume:
    """Read a legacy VTK STRUCTURED_POINTS file into a :class:`Volume`."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"VTK file not found: {p}")
    with p.open("rb") as f:
        first = f.readline()
        if not first.startswith(VTK_MAGIC):
            raise HeaderError(
                p,
                "not a legacy VTK file",
                expected="'# vtk DataFile Version'",
                found=repr(first[:30]),
            )
        version = first.decode("latin-1").split()[-1] if first.split() else "?"
        title = f.readline().decode("latin-1").strip()
        mode = ""
        while not mode:  # VTK's own reader skips blank lines before the file type
            line = f.readline()
            if not line:
                break
            mode = line.decode("latin-1").strip().upper()
        if mode not in ("ASCII", "BINARY"):
            raise HeaderError(p, "bad file-type line", expected="ASCII or BINARY", found=repr(mode))
        fields: dict[str, Any] = {}
        scalars: tuple[str, str, int] | None = None
        while True:
            line_start = f.tell()
            raw = f.readline()
            if not raw and scalars is not None:
                break  # nothing after SCALARS: an empty payload, reported below
            if not raw:
                raise TruncatedFileError(
                    p,
                    "header ends before the scalar data",
                    expected="SCALARS name type",
                    found="end of file",
                )
            tok = raw.decode("latin-1").split()
            if not tok:
                continue
            kw = tok[0].upper()
            if scalars is not None:
                if kw != "LOOKUP_TABLE":
                    f.seek(line_start)  # optional LOOKUP_TABLE absent: payload starts here
                break
            if kw == "DATASET":
                if len(tok) < 2 or tok[1].upper() != "STRUCTURED_POINTS":
                    raise UnsupportedFormatError(
                        p,
                        "unsupported VTK dataset type",
                        expected="STRUCTURED_POINTS",
                        found=" ".join(tok[1:]) or "none",
                    )
                fields["dataset"] = True
            elif kw == "DIMENSIONS":
                fields["dims"] = _numbers(tok[1:], 3, int, p, "DIMENSIONS")
            elif kw in ("SPACING", "ASPECT_RATIO"):
                fields["spacing"] = _numbers(tok[1:], 3, float, p, kw)
            elif kw == "ORIGIN":
                fields["origin"] = _numbers(tok[1:], 3, float, p, "ORIGIN")
            elif kw == "POINT_DATA":
                fields["n"] = _numbers(tok[1:], 1, int, p, "POINT_DATA")[0]
            elif kw == "SCALARS":
                if len(tok) < 3:
                    raise HeaderError(
                        p, "bad SCALARS line", expected="SCALARS name type", found=" ".join(tok)
                    )
                ncomp = int(tok[3]) if len(tok) > 3 else 1
                scalars = (tok[1], tok[2].lower(), ncomp)
            elif kw in (
                "CELL_DATA",
                "FIELD",
                "COLOR_SCALARS",
                "VECTORS",
                "TENSORS",
                "NORMALS",
                "TEXTURE_COORDINATES",
            ):
                raise UnsupportedFormatError(
                    p,
                    f"VTK {kw} before point SCALARS not supported",
                    expected="POINT_DATA + SCALARS",
                    found=kw,
                )
            else:
                raise HeaderError(
                    p,
                    "unexpected VTK header line",
                    expected="a STRUCTURED_POINTS keyword",
                    found=" ".join(tok),
                )
        offset = f.tell()
        for need, keyword in (
            ("dataset", "DATASET STRUCTURED_POINTS"),
            ("dims", "DIMENSIONS"),
            ("n", "POINT_DATA"),
        ):
            if need not in fields:
                raise HeaderError(p, f"VTK header lacks {keyword}")
        nx, ny, nz = fields["dims"]
        if min(nx, ny, nz) < 1 or fields["n"] != nx * ny * nz:
            raise HeaderError(
                p,
                "POINT_DATA count does not match DIMENSIONS",
                expected=f"{nx}*{ny}*{nz} = {nx * ny * nz}",
                found=fields["n"],
            )
        name, tname, ncomp = scalars
        if ncomp != 1:
            raise UnsupportedFormatError(
                p, "multi-component SCALARS not supported", expected=1, found=ncomp
            )
        if tname not in VTK_TYPES:
            raise UnknownDtypeError(
                p, "unknown or unsupported VTK scalar type", expected=sorted(VTK_TYPES), found=tname
            )
        code = VTK_TYPES[tname]
        count = nx * ny * nz
        if mode == "BINARY":
            dt = np.dtype((">" if code[1] != "1" else "|") + code)
            blob = f.read(count * dt.itemsize)
            if len(blob) < count * dt.itemsize:
                raise TruncatedFileError(
                    p,
                    "binary VTK payload too short",
                    expected=f"{count * dt.itemsize} bytes from byte {offset}",
                    found=f"{len(blob)} bytes",
                )
            arr = np.frombuffer(blob, dtype=dt)
        else:
            dt = np.dtype(code)
            tokens = f.read().split(maxsplit=count)[:count]
            if len(tokens) < count:
                raise TruncatedFileError(
                    p, "ASCII VTK payload too short", expected=f"{count} values", found=len(tokens)
                )
            try:
                arr = np.array(tokens, dtype=np.float64 if dt.kind == "f" else np.int64)
            except ValueError as exc:
                raise HeaderError(p, f"non-numeric value in ASCII payload: {exc}") from None
            arr = arr.astype(dt)
    spacing = vec3(fields.get("spacing", (1.0, 1.0, 1.0)), "SPACING", p, positive=True)
    origin = vec3(fields.get("origin", (0.0, 0.0, 0.0)), "ORIGIN", p)
    meta = {
        "format": "vtk",
        "vtk_version": version,
        "title": title,
        "mode": mode,
        "scalars": name,
        "stored_dtype": dt.str,
        "payload_offset": offset,
    }
    return Volume(
        data=to_native(arr.reshape(nz, ny, nx)),
        spacing=spacing,
        origin=origin,
        source=f"VTK legacy {mode.lower()} {p.name} ({name})",
        meta=meta,
    )
