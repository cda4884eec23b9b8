"""VTK XML ImageData (``.vti``): a small reader of the one-piece files VTK writes.

Why not VTK itself: the reader needs only the XML header and one data array, while VTK
is a ~100 MB dependency (it stays in the optional ``bench`` extra, where the tests use it
as a cross-check when present). The format (VTK File Formats, "XML File Formats")::

    <VTKFile type="ImageData" byte_order="LittleEndian" header_type="UInt32"
             compressor="vtkZLibDataCompressor">
      <ImageData WholeExtent="x0 x1 y0 y1 z0 z1" Origin="x y z" Spacing="dx dy dz"
                 Direction="9 numbers, row-major">
        <Piece Extent="...">
          <PointData Scalars="name">
            <DataArray type="UInt8" Name="name" format="ascii|binary|appended" offset="N"/>
      ...
      <AppendedData encoding="raw|base64">_ ...bytes... </AppendedData>

Supported: ``ascii``, inline ``binary`` (base64) and ``appended`` (raw or base64) arrays,
``UInt32``/``UInt64`` block headers, both byte orders, no compression or zlib
(``vtkZLibDataCompressor``; LZ4 and LZMA are refused with a clear message), one piece,
one-component point scalars (the array ``PointData Scalars=`` names, else the first).
Binary arrays start with a header: uncompressed ``[nbytes]``; compressed ``[nblocks,
block_size, last_block_size, csize_1 … csize_n]`` followed by the zlib blocks.

Geometry: ``origin`` and ``spacing`` as written; point ``(i, j, k)`` of the extent is at
``Origin + Direction · ((i, j, k) · Spacing)`` (VTK ≥ 9 ``vtkImageData``), index 0 being
the extent's first point. Orientation: a ``Direction`` attribute makes the orientation
known, its world frame taken as LPS — the convention of ITK and 3D Slicer for the files
they exchange; without it the orientation is unknown, as for legacy ``.vtk``.
"""

from __future__ import annotations

import base64
import binascii
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from ._common import PathLike, split_linear, to_native, vec3
from ._types import Volume
from .errors import HeaderError, TruncatedFileError, UnknownDtypeError, UnsupportedFormatError

VTI_TYPES = {
    "int8": "i1",
    "uint8": "u1",
    "int16": "i2",
    "uint16": "u2",
    "int32": "i4",
    "uint32": "u4",
    "int64": "i8",
    "uint64": "u8",
    "float32": "f4",
    "float64": "f8",
    "char": "i1",
}


def _floats(text: str | None, n: int, what: str, p: Path) -> list[float] | None:
    if text is None:
        return None
    try:
        vals = [float(t) for t in text.split()]
    except ValueError:
        vals = []
    if len(vals) != n:
        raise HeaderError(p, f"bad {what}", expected=f"{n} numbers", found=text)
    return vals


def _split_xml(blob: bytes, p: Path) -> tuple[ET.Element, bytes | None, str]:
    """The XML tree (without the appended payload), the payload after ``_`` and its
    encoding."""
    at = blob.find(b"<AppendedData")
    appended, encoding = None, "raw"
    if at >= 0:
        close = blob.find(b">", at)
        tag = blob[at : close + 1].decode("latin-1")
        encoding = "base64" if 'encoding="base64"' in tag else "raw"
        us = blob.find(b"_", close)
        if close < 0 or us < 0:
            raise TruncatedFileError(p, "AppendedData without its '_' marker")
        appended = blob[us + 1 :]
        text = blob[:at] + b"</VTKFile>"
    else:
        text = blob
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise HeaderError(p, f"not well-formed VTK XML: {exc}") from None
    return root, appended, encoding


class _Decoder:
    """Binary array decoding for one file's byte order, header type and compressor."""

    def __init__(self, root: ET.Element, p: Path) -> None:
        self.p = p
        self.order = "<" if root.get("byte_order", "LittleEndian") == "LittleEndian" else ">"
        htype = root.get("header_type", "UInt32")
        if htype not in ("UInt32", "UInt64"):
            raise HeaderError(p, "bad header_type", expected="UInt32 or UInt64", found=htype)
        self.hdt = np.dtype(self.order + ("u4" if htype == "UInt32" else "u8"))
        comp = root.get("compressor")
        if comp not in (None, "", "vtkZLibDataCompressor"):
            raise UnsupportedFormatError(
                p,
                "unsupported VTK XML compressor",
                expected="none or vtkZLibDataCompressor",
                found=comp,
            )
        self.compressed = bool(comp)

    def _ints(self, raw: bytes, n: int) -> list[int]:
        need = n * self.hdt.itemsize
        if len(raw) < need:
            raise TruncatedFileError(self.p, "binary array header cut short")
        return [int(v) for v in np.frombuffer(raw[:need], dtype=self.hdt)]

    def _inflate(self, sizes: list[int], body: bytes) -> bytes:
        out, pos = [], 0
        for cs in sizes:
            chunk = body[pos : pos + cs]
            if len(chunk) < cs:
                raise TruncatedFileError(self.p, "compressed block cut short")
            try:
                out.append(zlib.decompress(chunk))
            except zlib.error as exc:
                raise HeaderError(self.p, f"corrupt zlib block: {exc}") from None
            pos += cs
        return b"".join(out)

    def raw(self, buf: bytes) -> bytes:
        """Payload of a raw (appended) array that starts at ``buf[0]``."""
        h = self.hdt.itemsize
        if not self.compressed:
            (nbytes,) = self._ints(buf, 1)
            data = buf[h : h + nbytes]
            if len(data) < nbytes:
                raise TruncatedFileError(self.p, "array data cut short", expected=nbytes)
            return data
        nb = self._ints(buf, 3)[0]
        head = self._ints(buf, 3 + nb)
        return self._inflate(head[3:], buf[(3 + nb) * h :])

    def b64(self, text: bytes) -> bytes:
        """Payload of a base64 array (inline ``binary`` or appended base64)."""
        t = b"".join(text.split())
        h = self.hdt.itemsize
        try:
            if not self.compressed:  # header and data encoded as one stream
                return self.raw(base64.b64decode(t[: ((len(t) + 3) // 4) * 4]))
            first = base64.b64decode(t[: 4 * h])  # the first 3 header integers
            nb = self._ints(first, 1)[0]
            hlen = ((3 + nb) * h + 2) // 3 * 4  # header encoded separately
            head = self._ints(base64.b64decode(t[:hlen]), 3 + nb)
            body = base64.b64decode(t[hlen:])
        except binascii.Error as exc:
            raise HeaderError(self.p, f"bad base64 data: {exc}") from None
        return self._inflate(head[3:], body)


def read_vti(path: PathLike) -> Volume:
    """Read a VTK XML ImageData file into a :class:`Volume` (see module docstring)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"VTI file not found: {p}")
    root, appended, app_enc = _split_xml(p.read_bytes(), p)
    if root.tag != "VTKFile" or root.get("type") != "ImageData":
        raise UnsupportedFormatError(
            p,
            "not a VTK XML ImageData file",
            expected='<VTKFile type="ImageData">',
            found=f"<{root.tag} type={root.get('type')!r}>",
        )
    image = root.find("ImageData")
    if image is None:
        raise HeaderError(p, "no <ImageData> element")
    pieces = image.findall("Piece")
    if len(pieces) != 1:
        raise UnsupportedFormatError(
            p, "multi-piece ImageData is not supported", expected="1 Piece", found=len(pieces)
        )
    piece = pieces[0]
    ext_text = piece.get("Extent") or image.get("WholeExtent")
    ext = [int(round(v)) for v in (_floats(ext_text, 6, "Extent", p) or [])]
    dims = (ext[1] - ext[0] + 1, ext[3] - ext[2] + 1, ext[5] - ext[4] + 1)
    if min(dims) < 1:
        raise HeaderError(p, "empty extent", expected="x1 >= x0 ...", found=ext_text)
    spacing = vec3(
        _floats(image.get("Spacing", "1 1 1"), 3, "Spacing", p), "Spacing", p, positive=True
    )
    origin0 = np.asarray(_floats(image.get("Origin", "0 0 0"), 3, "Origin", p))
    dtext = image.get("Direction")
    direction = None
    dmat = np.eye(3)
    if dtext is not None:
        dmat = np.asarray(_floats(dtext, 9, "Direction", p)).reshape(3, 3)
        _, direction = split_linear(dmat, p)
        dmat = np.asarray(direction)
    # index 0 is the extent's first point: move the origin there
    origin = origin0 + dmat @ (np.array(ext[0::2], dtype=np.float64) * np.asarray(spacing))

    pdata = piece.find("PointData")
    arrays = [] if pdata is None else pdata.findall("DataArray")
    if not arrays:
        raise UnsupportedFormatError(p, "no point data arrays", expected="<PointData><DataArray>")
    want = pdata.get("Scalars") if pdata is not None else None
    arr_el = next((a for a in arrays if want and a.get("Name") == want), arrays[0])
    ncomp = int(arr_el.get("NumberOfComponents", "1"))
    if ncomp != 1:
        raise UnsupportedFormatError(
            p, "multi-component point data is not supported", expected=1, found=ncomp
        )
    tname = str(arr_el.get("type", "")).lower()
    if tname not in VTI_TYPES:
        raise UnknownDtypeError(
            p, "unknown VTK XML data type", expected=sorted(VTI_TYPES), found=tname
        )
    dec = _Decoder(root, p)
    code = VTI_TYPES[tname]
    dt = np.dtype(code if code[1] == "1" else dec.order + code)
    count = dims[0] * dims[1] * dims[2]
    fmt = arr_el.get("format", "ascii")
    if fmt == "ascii":
        tokens = (arr_el.text or "").split()
        if len(tokens) < count:
            raise TruncatedFileError(p, "ASCII array too short", expected=count, found=len(tokens))
        try:
            vals = np.array(tokens[:count], dtype=np.float64 if dt.kind == "f" else np.int64)
        except ValueError as exc:
            raise HeaderError(p, f"non-numeric ASCII value: {exc}") from None
        flat = vals.astype(dt.newbyteorder("="))
    else:
        if fmt == "binary":
            payload = dec.b64((arr_el.text or "").encode("latin-1"))
        elif fmt == "appended":
            if appended is None:
                raise HeaderError(p, "appended array but no <AppendedData>")
            off = int(arr_el.get("offset", "0"))
            if app_enc == "base64":
                end = appended.find(b"</AppendedData>")
                payload = dec.b64(appended[off : end if end >= 0 else None])
            else:
                payload = dec.raw(appended[off:])
        else:
            raise UnsupportedFormatError(
                p, "unknown DataArray format", expected="ascii, binary, appended", found=fmt
            )
        if len(payload) < count * dt.itemsize:
            raise TruncatedFileError(
                p, "array data too short", expected=count * dt.itemsize, found=len(payload)
            )
        flat = np.frombuffer(payload[: count * dt.itemsize], dtype=dt)
    meta: dict[str, Any] = {
        "format": "vti",
        "scalars": arr_el.get("Name"),
        "stored_dtype": dt.str,
        "data_format": fmt if fmt != "appended" else f"appended {app_enc}",
        "compressor": root.get("compressor") or None,
    }
    nx, ny, nz = dims
    return Volume(
        data=to_native(flat.reshape(nz, ny, nx)),
        spacing=spacing,
        origin=(float(origin[0]), float(origin[1]), float(origin[2])),
        source=f"VTK XML ImageData {p.name} ({arr_el.get('Name')})",
        meta=meta,
        direction=direction,
    )
