"""Brick records of a version-2 (sparse) share volume, and the digests that seal them.

One record per present brick, in C order of the brick grid, edge bricks at their true
size ``m = bz·by·bx`` voxels::

    values   m·C values packed LSB-first at the header's bit width: ceil(m·C·b / 8) bytes
             (C order over (z, y, x), channels innermost: the brick's own sub-array)
    opacity  m bytes uint8 (C order), or nothing when the header's opacity is ``none``
    digest   16 bytes BLAKE2b-128, person ``b"sharecast-brick"``, over
             u64le(flat brick number) ‖ values ‖ opacity

The trailer of the file is BLAKE2b-128, person ``b"sharecast-v2"``, over the header bytes
followed by every record's digest in order (a two-level hash: each record's digest covers
its bytes, the trailer covers the header and the digests, so it covers the whole file
without hashing the payload twice). Like version 1's, these detect corruption and
truncation; they are not authentication.
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np

from ._bits import pack_values, unpack_values
from ._errors import BadParameter, ChecksumMismatch
from ._header import DIGEST_SIZE, Opacity, WireHeader

BrickIndex = tuple[int, int, int]
_BRICK_PERSON = b"sharecast-brick"
_FILE_PERSON = b"sharecast-v2"


@dataclass(frozen=True)
class ShareBrick:
    """One brick of a share volume.

    Attributes:
        index: ``(bz, by, bx)``, the brick's place in the grid of bricks of edge B.
        flat: its C-order number ``(bz·nby + by)·nbx + bx``.
        origin: ``(z0, y0, x0)``, its first voxel in the volume.
        values: share values ``(bz, by, bx, C)`` (uint16 at <= 16 bits, int64 above).
        alpha_u8: opacity ``(bz, by, bx)`` uint8, A = alpha_u8 / 255 (zeros for X-ray).
        alpha_f32: only for bricks cut from a version-1 (dense) file whose opacity is
            float32: that exact opacity (then ``alpha_u8`` is its rounding); else None.
    """

    index: BrickIndex
    flat: int
    origin: tuple[int, int, int]
    values: np.ndarray
    alpha_u8: np.ndarray
    alpha_f32: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        """Voxels per axis (B, or less at the far edges)."""
        z, y, x = self.alpha_u8.shape
        return (z, y, x)

    @property
    def slices(self) -> tuple[slice, slice, slice]:
        """Where the brick lies in a ``(nz, ny, nx, …)`` array."""
        return tuple(slice(o, o + s) for o, s in zip(self.origin, self.shape, strict=True))  # type: ignore[return-value]

    @property
    def alpha(self) -> np.ndarray:
        """float32 opacity: ``alpha_f32`` if known, else ``alpha_u8 / 255`` (float32)."""
        if self.alpha_f32 is not None:
            return self.alpha_f32
        out: np.ndarray = self.alpha_u8.astype(np.float32) / np.float32(255)
        return out


def brick_geometry(
    h: WireHeader, flat: int
) -> tuple[BrickIndex, tuple[int, int, int], tuple[int, int, int]]:
    """``(index, origin, shape)`` of brick ``flat`` of ``h``'s grid."""
    b = h.brick_size or 64
    _, nby, nbx = h.brick_counts
    bz, rest = divmod(int(flat), nby * nbx)
    by, bx = divmod(rest, nbx)
    idx = (bz, by, bx)
    org = (bz * b, by * b, bx * b)
    shp = tuple(min(o + b, n) - o for o, n in zip(org, h.shape, strict=True))
    return idx, org, (shp[0], shp[1], shp[2])


def brick_digest(flat: int, values: bytes | memoryview, opacity: bytes | memoryview) -> bytes:
    """The 16-byte digest that ends a brick record (module docstring)."""
    d = hashlib.blake2b(struct.pack("<Q", int(flat)), digest_size=DIGEST_SIZE, person=_BRICK_PERSON)
    d.update(values)
    d.update(opacity)
    return d.digest()


def file_hasher(header_bytes: bytes) -> hashlib.blake2b:
    """The trailer's hash, fed with the header; update it with each record's digest."""
    return hashlib.blake2b(header_bytes, digest_size=DIGEST_SIZE, person=_FILE_PERSON)


def values_nbytes(h: WireHeader, voxels: int) -> int:
    """Bytes of a record's packed values."""
    return (voxels * h.channels * h.bit_width + 7) // 8


def encode_record(
    h: WireHeader, flat: int, values: np.ndarray, alpha_u8: np.ndarray | None
) -> tuple[list[bytes | memoryview], bytes]:
    """The parts of brick ``flat``'s record (values, opacity, digest) and its digest.

    ``values`` must have the brick's shape (with or without a trailing channel axis of
    length C), ``alpha_u8`` its shape in uint8 (ignored, and may be None, when the header
    has no opacity).
    """
    idx, _, shp = brick_geometry(h, flat)
    vals = np.asarray(values)
    want = shp + (h.channels,)
    if vals.shape not in (want, shp if h.channels == 1 else want):
        raise BadParameter(f"brick {idx} values must have shape {want}, found {vals.shape}")
    bound, what = h.value_bound()
    packed = pack_values(vals, h.bit_width, max_value=bound, what=what)
    if h.opacity is Opacity.UINT8:
        a = np.asarray(alpha_u8) if alpha_u8 is not None else None
        if a is None or a.shape != shp or a.dtype != np.uint8:
            found = None if a is None else f"{a.dtype} {a.shape}"
            raise BadParameter(f"brick {idx} opacity must be uint8 {shp}, found {found}")
        op: bytes | memoryview = np.ascontiguousarray(a).reshape(-1).data
    else:
        op = b""
    dig = brick_digest(flat, packed, op)
    return [packed, op, dig], dig


def decode_record(
    h: WireHeader, flat: int, rec: memoryview, *, verify: bool = True
) -> tuple[ShareBrick, bytes]:
    """Brick ``flat`` from its record bytes ``rec`` (exactly its size); and its digest."""
    idx, org, shp = brick_geometry(h, flat)
    m = shp[0] * shp[1] * shp[2]
    nval = values_nbytes(h, m)
    nop = m if h.opacity is Opacity.UINT8 else 0
    if len(rec) != nval + nop + DIGEST_SIZE:  # pragma: no cover - callers slice exactly
        raise BadParameter(f"brick {idx} record is {len(rec)} bytes, expected {nval + nop + 16}")
    vals_b, op_b, dig = rec[:nval], rec[nval : nval + nop], bytes(rec[nval + nop :])
    if verify:
        found = brick_digest(flat, vals_b, op_b)
        if found != dig:
            raise ChecksumMismatch(
                f"brick {idx} (number {flat}): BLAKE2b-128 mismatch, record says {dig.hex()}, "
                f"its bytes give {found.hex()}"
            )
    bound, what = h.value_bound()
    count = m * h.channels
    if h.bit_width == 16:
        raw16 = np.frombuffer(vals_b, dtype="<u2", count=count).astype(np.uint16)
        if count and int(raw16.max()) > bound:
            raise BadParameter(f"brick {idx}: share value {int(raw16.max())} exceeds {what}")
        vals: np.ndarray = raw16
    else:
        raw = unpack_values(vals_b, h.bit_width, count, max_value=bound, what=what)
        vals = raw.astype(np.uint16) if h.bit_width < 16 else raw.view(np.int64)
    if nop:
        alpha = np.frombuffer(op_b, dtype=np.uint8, count=m).copy().reshape(shp)
    else:
        alpha = np.zeros(shp, dtype=np.uint8)
    brick = ShareBrick(idx, int(flat), org, vals.reshape(shp + (h.channels,)), alpha)
    return brick, dig


def iter_dense_bricks(
    h: WireHeader, shares: np.ndarray, alpha: np.ndarray, *, brick_size: int = 64
) -> Iterator[ShareBrick]:
    """A decoded version-1 (dense) volume cut into bricks of ``brick_size``, every brick
    present; ``alpha_u8`` = round(255·A) (half to even), and for a float32 opacity the
    exact values in ``alpha_f32``."""
    g = replace(h, brick_size=brick_size)
    vals = shares.reshape(h.shape + (h.channels,))
    exact = h.opacity is Opacity.FLOAT32
    for flat in range(g.nbricks):
        idx, org, shp = brick_geometry(g, flat)
        sl = tuple(slice(o, o + s) for o, s in zip(org, shp, strict=True))
        a = np.ascontiguousarray(alpha[sl])
        a8 = np.rint(a.astype(np.float64) * 255.0).astype(np.uint8)
        yield ShareBrick(idx, flat, org, np.ascontiguousarray(vals[sl]), a8, a if exact else None)


def sparse_payload_to_dense(
    h: WireHeader, mv: memoryview, *, verify: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Values and float32 opacity of a whole version-2 encoding ``mv`` (exactly
    ``h.total_size`` bytes), absent bricks zero (colour 0, opacity 0)."""
    dtype = np.uint16 if h.bit_width <= 16 else np.int64
    vals = np.zeros(h.shape + (h.channels,), dtype=dtype)
    alpha = np.zeros(h.shape, dtype=np.float32)
    hasher = file_hasher(bytes(mv[: h.header_size]))
    pos = h.header_size
    flats = h.present_flats()
    for flat, size in zip(flats.tolist(), h.brick_record_sizes(flats).tolist(), strict=True):
        brick, dig = decode_record(h, flat, mv[pos : pos + size], verify=verify)
        hasher.update(dig)
        vals[brick.slices] = brick.values
        alpha[brick.slices] = brick.alpha
        pos += size
    check_trailer(hasher, bytes(mv[pos : pos + DIGEST_SIZE]), verify)
    return vals, alpha


def check_trailer(hasher: hashlib.blake2b, trailer: bytes, verify: bool = True) -> None:
    """Compare the file trailer with the hash of the header and the record digests."""
    found = hasher.digest()
    if verify and found != trailer:
        raise ChecksumMismatch(
            f"BLAKE2b-128 mismatch: trailer {trailer.hex()}, header and bricks give {found.hex()}"
        )
