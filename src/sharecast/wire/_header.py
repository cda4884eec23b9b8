"""The fixed header, its validation, and the size arithmetic shared by encoder and decoder.

Fixed part (48 bytes, little-endian, ``struct`` format ``<6sHBBHHHBBBBH3IHQI``)::

    off size field
      0   6  magic          b"SHCAST"
      6   2  version        1
      8   1  kind           1 share volume, 2 share image
      9   1  scheme         the registered scheme's code (SR-MPVR 1, SR-MSSS 2, SR-RSS 3)
     10   2  x              share index (evaluation point), 1..n
     12   2  k              reconstruction threshold, 1..n (the scheme may ask more)
     14   2  n              number of shares
     16   1  channels       values per grid point, as the scheme's layout says
     17   1  bit_width      bits per value, 1..64
     18   1  value_enc      1 packed unsigned integer, 2 IEEE-754 float (raw bits, 32 or 64)
     19   1  opacity_enc    0 none, 1 uint8, 2 float32
     20   2  flags          0 (reserved)
     22  12  dims           volume (nz, ny, nx); image (H, W, 1); each >= 1
     34   2  param_len      length of the parameter block, <= 4096
     36   8  payload_len    bytes of payload (must equal the size computed from the fields)
     44   4  header_crc     CRC32 of bytes 0..43, the parameter block and its padding

then the parameter block (see ``_params``) and zero padding to a multiple of 8 bytes.

Reserved keys of the parameter block (the rest are the scheme's public parameters):
``volume_id`` (str, always), ``spacing``/``origin`` (volumes only), ``view_id`` and
``nonce`` (images: the caller's label and the request's nonce), and the binding fields
(issue 9.5) ``sharing_nonce`` (bytes, 16: the random nonce of one sharing, written by the
owner into every share volume of that sharing and copied by the datacenter into every
share image it renders from it) and ``view_hash`` (bytes, 16, images only: BLAKE2b-128 of
the camera and step the image was rendered for, :func:`sharecast.schemes.view_digest`).
They are optional TLV entries, so version 1 readers of older files still work; a client
that recovers refuses share images whose binding fields differ (or are missing in some).
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from ._errors import (
    BadMagic,
    BadParameter,
    ChecksumMismatch,
    TooLarge,
    Truncated,
    UnsupportedVersion,
)
from ._formats import Kind, ValueEncoding, ValueLayout, format_coded, format_named
from ._params import ParamValue, check_id, decode_params, encode_params, need

if TYPE_CHECKING:
    from typing_extensions import Buffer

MAGIC = b"SHCAST"
VERSION = 1
#: the sparse (bricked) share-volume version (``_sparse``): same fixed part, then an
#: 8-byte extension (brick edge u32, present bricks u32), the parameter block, and the
#: occupancy bitmap
SPARSE_VERSION = 2
VERSIONS = (VERSION, SPARSE_VERSION)
FIXED = struct.Struct("<6sHBBHHHBBBBH3IHQI")
FIXED_SIZE = FIXED.size  # 48
EXTENSION = struct.Struct("<II")  # version 2: brick_size, present bricks
SPARSE_FIXED_SIZE = FIXED_SIZE + EXTENSION.size  # 56
MAX_PARAM_LEN = 4096
MAX_HEADER_SIZE = FIXED_SIZE + MAX_PARAM_LEN + 8
#: largest occupancy bitmap a version-2 header may carry (8 M bricks: 64³ bricks of a
#: 2^15-voxel cube), and so the largest version-2 header
MAX_BITMAP_LEN = 1 << 20
MAX_SPARSE_HEADER_SIZE = SPARSE_FIXED_SIZE + MAX_PARAM_LEN + 8 + MAX_BITMAP_LEN
MAX_BRICK_SIZE = 1 << 12
DIGEST_SIZE = 16  # BLAKE2b-128 trailer
RESERVED = ("volume_id", "view_id", "nonce", "spacing", "origin", "sharing_nonce", "view_hash")
#: byte lengths of the binding fields
SHARING_NONCE_SIZE = 16
VIEW_HASH_SIZE = 16


class Opacity(StrEnum):
    NONE = "none"
    UINT8 = "uint8"
    FLOAT32 = "float32"


_KINDS: list[Kind | None] = [None, Kind.VOLUME, Kind.IMAGE]
_ENCODINGS: list[ValueEncoding | None] = [None, ValueEncoding.UINT, ValueEncoding.FLOAT]
_OPACITIES: list[Opacity | None] = [Opacity.NONE, Opacity.UINT8, Opacity.FLOAT32]
_OPACITY_BYTES = {Opacity.NONE: 0, Opacity.UINT8: 1, Opacity.FLOAT32: 4}

E = TypeVar("E", Kind, ValueEncoding, Opacity)


def _from_code(table: list[E | None], code: int, what: str) -> E:
    member = table[code] if 0 <= code < len(table) else None
    if member is None:
        valid = ", ".join(f"{i}={v.value}" for i, v in enumerate(table) if v is not None)
        raise BadParameter(f"unknown {what} code {code} (expected {valid})")
    return member


def as_enum(enum: type[E], value: object, what: str) -> E:
    """Coerce a user-supplied string or enum member to ``enum``, with a clear error."""
    try:
        if not isinstance(value, str):
            raise ValueError(value)
        return enum(value)
    except ValueError:
        raise BadParameter(
            f"{what} must be one of {[m.value for m in enum]}, found {value!r}"
        ) from None


@dataclass(frozen=True)
class WireHeader:
    """Everything the header says, validated, plus the sizes it implies.

    ``scheme`` is the registered scheme's name (``"mpvr"``, ...); ``shape`` is
    ``(nz, ny, nx)`` for a volume and ``(H, W)`` for an image; ``params`` holds the public
    scheme parameters (``q``, ``d``, ``f``, ``g``, ``coef_min``, ...), without the reserved
    keys, which have their own attributes.  ``layout`` is what the scheme said these
    parameters imply (set by validation).
    """

    kind: Kind
    scheme: str
    x: int
    k: int
    n: int
    shape: tuple[int, ...]
    channels: int
    bit_width: int
    value_encoding: ValueEncoding
    opacity: Opacity
    volume_id: str
    params: dict[str, ParamValue] = field(default_factory=dict)
    view_id: str | None = None
    nonce: bytes | None = None
    spacing: tuple[float, float, float] | None = None
    origin: tuple[float, float, float] | None = None
    sharing_nonce: bytes | None = None
    view_hash: bytes | None = None
    version: int = VERSION
    header_size: int = 0
    layout: ValueLayout | None = field(default=None, compare=False, repr=False)
    #: version 2 (sparse share volume) only: the brick edge B (a power of two), 0 = dense
    brick_size: int = 0
    #: version 2 only: the occupancy bitmap, brick ``f`` (C order) present iff bit
    #: ``f mod 8`` of byte ``f // 8`` is set; ``ceil(nbricks / 8)`` bytes, unused bits 0
    occupancy: bytes = field(default=b"", repr=False)

    @property
    def count(self) -> int:
        """Grid points (voxels or pixels); a sparse volume counts every voxel, present
        or not."""
        return math.prod(self.shape)

    @property
    def sparse(self) -> bool:
        """True for a version-2 (bricked, sparse) share volume."""
        return self.brick_size > 0

    @property
    def brick_counts(self) -> tuple[int, int, int]:
        """Bricks per axis ⌈n / B⌉ (a dense volume: as if B were 64)."""
        b = self.brick_size or 64
        nz, ny, nx = self.shape
        return (-(-nz // b), -(-ny // b), -(-nx // b))

    @property
    def nbricks(self) -> int:
        """Number of bricks in the grid, present or not."""
        return math.prod(self.brick_counts)

    def occupancy_array(self) -> np.ndarray:
        """bool ``brick_counts``: which bricks the file holds (all of them when dense)."""
        if not self.sparse:
            return np.ones(self.brick_counts, dtype=np.bool_)
        bits = np.unpackbits(np.frombuffer(self.occupancy, dtype=np.uint8), bitorder="little")
        return bits[: self.nbricks].astype(np.bool_).reshape(self.brick_counts)

    def present_flats(self) -> np.ndarray:
        """C-order numbers of the present bricks, increasing (int64)."""
        return np.flatnonzero(self.occupancy_array().reshape(-1)).astype(np.int64)

    @property
    def present(self) -> int:
        """Number of present bricks."""
        if not self.sparse:
            return self.nbricks
        return int(np.unpackbits(np.frombuffer(self.occupancy, dtype=np.uint8)).sum())

    def brick_voxels(self, flat: np.ndarray) -> np.ndarray:
        """Voxels of each brick ``flat`` (edge bricks are smaller), int64 array."""
        b = self.brick_size or 64
        nbz, nby, nbx = self.brick_counts
        f = np.asarray(flat, dtype=np.int64)
        bz, rest = np.divmod(f, nby * nbx)
        by, bx = np.divmod(rest, nbx)
        out = np.ones_like(f)
        for i, n in zip((bz, by, bx), self.shape, strict=True):
            out *= np.minimum((i + 1) * b, n) - i * b
        return out

    def brick_record_sizes(self, flat: np.ndarray) -> np.ndarray:
        """Bytes of each brick record ``flat``: ``ceil(m·C·b / 8)`` packed values, ``m``
        opacity bytes (none without opacity) and the 16-byte digest, ``m`` = its voxels."""
        m = self.brick_voxels(flat)
        vals = (m * self.channels * self.bit_width + 7) // 8
        out: np.ndarray = vals + m * _OPACITY_BYTES[self.opacity] + DIGEST_SIZE
        return out

    @property
    def values_size(self) -> int:
        """Bytes of packed share values: ``ceil(count * channels * bit_width / 8)``."""
        return (self.count * self.channels * self.bit_width + 7) // 8

    @property
    def opacity_offset(self) -> int:
        """Offset of the opacity bytes inside the payload (float32 is 4-byte aligned)."""
        pad = (-self.values_size) % 4 if self.opacity is Opacity.FLOAT32 else 0
        return self.values_size + pad

    @property
    def payload_size(self) -> int:
        """Payload bytes: values, alignment padding, opacity (version 2: the present
        bricks' records, each with its digest)."""
        if self.sparse:
            return int(self.brick_record_sizes(self.present_flats()).sum())
        return self.opacity_offset + self.count * _OPACITY_BYTES[self.opacity]

    @property
    def total_size(self) -> int:
        """Whole encoding: header, payload and the 16-byte BLAKE2b trailer."""
        return self.header_size + self.payload_size + DIGEST_SIZE

    def value_bound(self) -> tuple[int, str]:
        """Largest valid packed value and its name, e.g. ``(q - 1, "q - 1")``."""
        full = (1 << self.bit_width) - 1
        lay = self.layout
        if lay is None or lay.max_value is None:
            return full, f"2^{self.bit_width} - 1"
        return min(full, lay.max_value), lay.what or str(lay.max_value)


def _triple(
    params: Mapping[str, ParamValue], key: str, positive: bool
) -> tuple[float, float, float]:
    val = need(params, key, tuple, "a share volume")
    assert isinstance(val, tuple)
    if len(val) != 3 or (positive and not all(v > 0 for v in val)):
        rule = "three positive numbers" if positive else "three numbers"
        raise BadParameter(f"{key} must be {rule} (x, y, z), found {val}")
    return (float(val[0]), float(val[1]), float(val[2]))


def _check_scheme(h: WireHeader) -> ValueLayout:
    """The scheme's layout for the header's parameters, compared with the header's fields."""
    ctx = f"{h.scheme} share {h.kind.value}"
    lay = format_named(h.scheme).wire_layout(h.kind, h.k, h.n, h.params)
    b = h.bit_width
    if h.channels != lay.channels:
        raise BadParameter(f"{ctx}: expected {lay.channels} channels, found {h.channels}")
    if h.value_encoding is not lay.encoding:
        raise BadParameter(
            f"{ctx}: expected value encoding {lay.encoding.value}, found {h.value_encoding.value}"
        )
    if lay.encoding is ValueEncoding.FLOAT and b not in (32, 64):
        raise BadParameter(f"{ctx}: float precision must be 32 or 64 bits, found {b}")
    if lay.encoding is ValueEncoding.UINT and not 1 <= b <= 63:
        raise BadParameter(f"{ctx}: integer shares need 1..63 bits (int64), found {b}")
    if lay.bit_width is not None and b != lay.bit_width:
        raise BadParameter(f"{ctx}: bit width must be {lay.bit_width}, found {b}")
    return lay


def validate(h: WireHeader) -> WireHeader:
    """Check every field of ``h`` (used by encoder and decoder alike); return it."""
    if not 1 <= h.n <= 65535 or not 1 <= h.k <= h.n or not 1 <= h.x <= h.n:
        raise BadParameter(
            f"share indices need 1 <= k <= n <= 65535 and 1 <= x <= n, found x={h.x} k={h.k} "
            f"n={h.n}"
        )
    ndim = 3 if h.kind is Kind.VOLUME else 2
    if len(h.shape) != ndim or not all(1 <= d < 2**32 for d in h.shape):
        raise BadParameter(
            f"share {h.kind.value} shape must be {ndim} dimensions in 1..2^32-1, found {h.shape}"
        )
    if h.sparse or h.version == SPARSE_VERSION:
        _check_sparse(h)
    if h.sparse:
        want_op: tuple[Opacity, ...] = (Opacity.UINT8, Opacity.NONE)
    elif h.kind is Kind.VOLUME:
        want_op = (Opacity.UINT8, Opacity.FLOAT32)
    else:
        want_op = (Opacity.NONE, Opacity.UINT8)
    if h.opacity not in want_op:
        raise BadParameter(
            f"share {h.kind.value} opacity must be one of "
            f"{[o.value for o in want_op]}, found {h.opacity.value}"
        )
    check_id(h.volume_id, "volume id")
    if h.view_id is not None:
        check_id(h.view_id, "view id")
    if h.nonce is not None and len(h.nonce) > 64:
        raise BadParameter(f"nonce must be at most 64 bytes, found {len(h.nonce)}")
    if h.sharing_nonce is not None and len(h.sharing_nonce) != SHARING_NONCE_SIZE:
        raise BadParameter(
            f"sharing_nonce must be {SHARING_NONCE_SIZE} bytes, found {len(h.sharing_nonce)}"
        )
    if h.view_hash is not None and (h.kind is Kind.VOLUME or len(h.view_hash) != VIEW_HASH_SIZE):
        raise BadParameter(
            f"view_hash must be {VIEW_HASH_SIZE} bytes and only in a share image, found "
            f"{len(h.view_hash)} bytes in a share {h.kind.value}"
        )
    if (h.kind is Kind.VOLUME) != (h.spacing is not None and h.origin is not None):
        raise BadParameter(
            "spacing and origin are required for a share volume and "
            f"not allowed for a share image, found {h.spacing}, {h.origin}"
        )
    return replace(h, layout=_check_scheme(h))


def _check_sparse(h: WireHeader) -> None:
    """Version 2 fields: a share volume, a power-of-two brick edge, a bitmap of the
    grid's length with its unused bits zero."""
    b = h.brick_size
    if h.kind is not Kind.VOLUME or h.version != SPARSE_VERSION:
        raise BadParameter(
            f"bricks (version {SPARSE_VERSION}) are for share volumes only, found a "
            f"version {h.version} share {h.kind.value} with brick size {b}"
        )
    if not 2 <= b <= MAX_BRICK_SIZE or b & (b - 1):
        raise BadParameter(f"brick size must be a power of two in 2..{MAX_BRICK_SIZE}, found {b}")
    if len(h.shape) != 3:
        return  # reported by the shape check
    want = (h.nbricks + 7) // 8
    if want > MAX_BITMAP_LEN:
        raise BadParameter(
            f"{h.nbricks} bricks of {b} voxels need a {want}-byte occupancy bitmap, at most "
            f"{MAX_BITMAP_LEN}; use larger bricks"
        )
    if len(h.occupancy) != want:
        raise BadParameter(
            f"occupancy bitmap must be {want} bytes for {h.nbricks} bricks, found "
            f"{len(h.occupancy)}"
        )
    spare = h.nbricks % 8
    if spare and h.occupancy[-1] >> spare:
        raise BadParameter("unused bits at the end of the occupancy bitmap must be zero")


def bitmap_of(occupancy: np.ndarray) -> bytes:
    """The packed occupancy bitmap of a bool brick grid (C order, LSB-first)."""
    return np.packbits(
        np.asarray(occupancy, dtype=np.bool_).reshape(-1), bitorder="little"
    ).tobytes()


@dataclass(frozen=True)
class _Reserved:
    """The reserved keys of a decoded parameter block, and the scheme's own parameters."""

    params: dict[str, ParamValue]
    volume_id: str
    view_id: str | None
    nonce: bytes | None
    spacing: tuple[float, float, float] | None
    origin: tuple[float, float, float] | None
    sharing_nonce: bytes | None
    view_hash: bytes | None


def _opt_bytes(raw: dict[str, ParamValue], key: str) -> bytes | None:
    if key not in raw:
        return None
    val = need(raw, key, bytes, "header")
    assert isinstance(val, bytes)
    return val


def _split_params(raw: dict[str, ParamValue], kind: Kind) -> _Reserved:
    """Pull the reserved keys out of a decoded parameter block."""
    params = {k: v for k, v in raw.items() if k not in RESERVED}
    vid = need(raw, "volume_id", str, "header")
    view = need(raw, "view_id", str, "header") if "view_id" in raw else None
    nonce = need(raw, "nonce", bytes, "header") if "nonce" in raw else None
    assert isinstance(vid, str) and (view is None or isinstance(view, str))
    assert nonce is None or isinstance(nonce, bytes)
    spacing = origin = None
    if kind is Kind.VOLUME:
        spacing = _triple(raw, "spacing", positive=True)
        origin = _triple(raw, "origin", positive=False)
    elif "spacing" in raw or "origin" in raw:
        raise BadParameter("a share image carries no spacing/origin parameters")
    return _Reserved(
        params,
        vid,
        view,
        nonce,
        spacing,
        origin,
        _opt_bytes(raw, "sharing_nonce"),
        _opt_bytes(raw, "view_hash"),
    )


def _with_block(
    h: WireHeader, block: bytes, header_size: int, version: int = VERSION
) -> WireHeader:
    """``h``'s fixed fields with the parameters decoded from ``block``, validated."""
    r = _split_params(decode_params(block), h.kind)
    return validate(
        replace(
            h,
            params=r.params,
            volume_id=r.volume_id,
            view_id=r.view_id,
            nonce=r.nonce,
            spacing=r.spacing,
            origin=r.origin,
            sharing_nonce=r.sharing_nonce,
            view_hash=r.view_hash,
            version=version,
            header_size=header_size,
        )
    )


def build_header(h: WireHeader) -> tuple[WireHeader, bytes]:
    """Encode ``h`` (after validating it); return the normalised header and its bytes."""
    check_id(h.volume_id, "volume id")
    if h.view_id is not None:
        check_id(h.view_id, "view id")
    user = dict(h.params)
    clash = sorted(set(user) & set(RESERVED))
    if clash:
        raise BadParameter(f"parameter names {clash} are reserved; pass them as arguments")
    raw: dict[str, object] = {**user, "volume_id": h.volume_id}
    for key in ("view_id", "nonce", "spacing", "origin", "sharing_nonce", "view_hash"):
        if getattr(h, key) is not None:
            raw[key] = getattr(h, key)
    block = encode_params(raw)
    if len(block) > MAX_PARAM_LEN:
        raise BadParameter(f"parameter block is {len(block)} bytes, at most {MAX_PARAM_LEN}")
    version = SPARSE_VERSION if h.brick_size else VERSION
    start = SPARSE_FIXED_SIZE if h.brick_size else FIXED_SIZE
    pad = (-(start + len(block))) % 8
    bitmap = h.occupancy + bytes((-len(h.occupancy)) % 8) if h.brick_size else b""
    h = replace(h, version=version)
    norm = _with_block(h, block, start + len(block) + pad + len(bitmap), version)
    dims = norm.shape if norm.kind is Kind.VOLUME else (*norm.shape, 1)
    fixed = FIXED.pack(
        MAGIC,
        version,
        _KINDS.index(norm.kind),
        format_named(norm.scheme).wire_code,
        norm.x,
        norm.k,
        norm.n,
        norm.channels,
        norm.bit_width,
        _ENCODINGS.index(norm.value_encoding),
        _OPACITIES.index(norm.opacity),
        0,
        *dims,
        len(block),
        norm.payload_size,
        0,
    )
    ext = EXTENSION.pack(norm.brick_size, norm.present) if norm.sparse else b""
    rest = ext + block + bytes(pad) + bitmap
    crc = zlib.crc32(rest, zlib.crc32(fixed[:-4]))
    return norm, fixed[:-4] + struct.pack("<I", crc) + rest


def parse_header(buf: Buffer, *, max_total_size: int | None = None) -> WireHeader:
    """Parse and validate the header at the start of ``buf`` (bytes-like; may hold only it).

    Reads at most :data:`MAX_HEADER_SIZE` bytes.  Raises BadMagic, UnsupportedVersion,
    Truncated (``needed`` = header size), ChecksumMismatch (header CRC32), BadParameter or
    TooLarge (``total_size`` above ``max_total_size``).
    """
    mv = memoryview(buf).cast("B")
    head = bytes(mv[:8])
    if head[:6] != MAGIC[: len(head[:6])]:
        raise BadMagic(f"expected magic {MAGIC!r}, found {head[:6]!r}")
    if len(head) < 8:
        raise Truncated(
            f"header needs {FIXED_SIZE} bytes, found {len(mv)}", needed=FIXED_SIZE, found=len(mv)
        )
    version = struct.unpack_from("<H", head, 6)[0]
    if version not in VERSIONS:
        raise UnsupportedVersion(
            f"this code reads wire format versions {list(VERSIONS)}, found version {version}"
        )
    start = SPARSE_FIXED_SIZE if version == SPARSE_VERSION else FIXED_SIZE
    if len(mv) < start:
        raise Truncated(f"header needs {start} bytes, found {len(mv)}", needed=start, found=len(mv))
    (
        _,
        _,
        kind,
        scheme,
        x,
        k,
        n,
        channels,
        width,
        venc,
        oenc,
        flags,
        d0,
        d1,
        d2,
        plen,
        payload_len,
        crc,
    ) = FIXED.unpack_from(mv)
    if plen > MAX_PARAM_LEN:
        raise BadParameter(f"parameter block length must be <= {MAX_PARAM_LEN}, found {plen}")
    bsize, present, nbitmap = 0, 0, 0
    if version == SPARSE_VERSION:
        bsize, present = EXTENSION.unpack_from(mv, FIXED_SIZE)
        if kind != 1 or not 2 <= bsize <= MAX_BRICK_SIZE or bsize & (bsize - 1):
            raise BadParameter(
                f"a version {version} encoding must be a share volume with a power-of-two "
                f"brick size in 2..{MAX_BRICK_SIZE}, found kind {kind}, brick size {bsize}"
            )
        nb = (-(-d0 // bsize)) * (-(-d1 // bsize)) * (-(-d2 // bsize))
        nbitmap = (nb + 7) // 8
        if nbitmap > MAX_BITMAP_LEN:
            raise BadParameter(
                f"{nb} bricks need a {nbitmap}-byte occupancy bitmap, at most {MAX_BITMAP_LEN}"
            )
    pstart = start + plen + (-(start + plen)) % 8
    hsize = pstart + nbitmap + (-nbitmap) % 8
    if len(mv) < hsize:
        raise Truncated(f"header needs {hsize} bytes, found {len(mv)}", needed=hsize, found=len(mv))
    body = bytes(mv[:hsize])
    found_crc = zlib.crc32(body[: FIXED_SIZE - 4] + body[FIXED_SIZE:])
    if found_crc != crc:
        raise ChecksumMismatch(
            f"header CRC32 mismatch: header says {crc:#010x}, bytes give {found_crc:#010x}"
        )
    if flags != 0:
        raise BadParameter(f"header flags must be 0 in version {version}, found {flags:#x}")
    if any(body[start + plen : pstart]) or any(body[pstart + nbitmap :]):
        raise BadParameter("header padding after the parameter block must be zero")
    kind_e = _from_code(_KINDS, kind, "kind")
    if kind_e is Kind.IMAGE and d2 != 1:
        raise BadParameter(f"share image dims must be (H, W, 1), found ({d0}, {d1}, {d2})")
    fixed = WireHeader(
        kind=kind_e,
        scheme=format_coded(scheme).name,
        x=x,
        k=k,
        n=n,
        shape=(d0, d1, d2) if kind_e is Kind.VOLUME else (d0, d1),
        channels=channels,
        bit_width=width,
        value_encoding=_from_code(_ENCODINGS, venc, "value encoding"),
        opacity=_from_code(_OPACITIES, oenc, "opacity encoding"),
        volume_id="",
        brick_size=bsize,
        occupancy=body[pstart : pstart + nbitmap],
    )
    h = _with_block(fixed, body[start : start + plen], hsize, version)
    if h.sparse and h.present != present:
        raise BadParameter(
            f"header says {present} present bricks, its occupancy bitmap has {h.present}"
        )
    if payload_len != h.payload_size:
        raise BadParameter(
            f"payload length field says {payload_len} bytes, the header's "
            f"shape/width/opacity give {h.payload_size}"
        )
    if max_total_size is not None and h.total_size > max_total_size:
        raise TooLarge(f"encoding is {h.total_size} bytes, the limit is {max_total_size}")
    return h
