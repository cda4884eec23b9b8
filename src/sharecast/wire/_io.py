"""Files, streams and size prediction: ``peek_header``, ``read_file``, ``write_*``, sizes."""

from __future__ import annotations

import io
import mmap as _mmap
import os
import secrets
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, cast

import numpy as np

from ._codec import (
    Part,
    ShareImageFile,
    ShareVolumeFile,
    decode_share,
    image_parts,
    index,
    layout_for,
    volume_parts,
)
from ._errors import BadParameter, Truncated
from ._formats import Kind
from ._header import (
    FIXED_SIZE,
    MAX_SPARSE_HEADER_SIZE,
    Opacity,
    WireHeader,
    as_enum,
    build_header,
    parse_header,
)
from ._params import normalise

if TYPE_CHECKING:
    from typing_extensions import Buffer

StrPath = str | os.PathLike[str]


def peek_header(source: Buffer | IO[bytes], *, max_total_size: int | None = None) -> WireHeader:
    """Parse and validate only the header, before the payload is read.

    Args:
        source: a bytes-like object holding at least the header (the first bytes of an
            upload will do), or a binary file object; a file is read from its current
            position for exactly the header's length (at most 4152 bytes) and, if seekable,
            put back where it was.
        max_total_size: raise TooLarge when the header declares more bytes than this.

    Returns:
        The header, with ``total_size`` telling how many bytes the whole encoding has.

    Raises:
        Truncated: ``source`` ends inside the header; ``needed`` says how many bytes are needed.
        BadMagic, UnsupportedVersion, ChecksumMismatch, BadParameter, TooLarge.
    """
    if not isinstance(source, io.IOBase) and not hasattr(source, "read"):
        return parse_header(source, max_total_size=max_total_size)
    stream = cast(IO[bytes], source)
    pos = stream.tell() if stream.seekable() else None
    try:
        head = stream.read(FIXED_SIZE)
        while True:  # the fixed part, then (version 2) its extension, then the rest
            try:
                return parse_header(head, max_total_size=max_total_size)
            except Truncated as e:
                if e.needed is None or e.needed <= len(head) or e.needed > MAX_SPARSE_HEADER_SIZE:
                    raise
                more = stream.read(e.needed - len(head))
                if not more:
                    raise
                head += more
    finally:
        if pos is not None:
            stream.seek(pos)


def read_file(
    path: StrPath,
    *,
    mmap: bool = False,
    verify: bool = True,
    copy: bool = False,
    max_total_size: int | None = None,
) -> ShareVolumeFile | ShareImageFile:
    """Read and decode a share volume or share image file.

    The header is validated (and ``max_total_size`` enforced) before the rest is read.  With
    ``mmap=True`` the file is memory-mapped read-only and byte-aligned arrays (float32
    opacity, 16-bit SR-RSS shares, MSSS floats) are zero-copy views into the mapping.
    """
    with open(path, "rb") as f:
        h = peek_header(f, max_total_size=max_total_size)
        size = os.fstat(f.fileno()).st_size
        if size < h.total_size:
            raise Truncated(
                f"{path}: file has {size} bytes, its header declares {h.total_size}",
                needed=h.total_size,
                found=size,
            )
        if size > h.total_size:
            raise BadParameter(
                f"{path}: {size - h.total_size} trailing bytes after the "
                f"{h.total_size}-byte encoding"
            )
        buf: _mmap.mmap | bytearray
        if mmap:
            buf = _mmap.mmap(f.fileno(), 0, access=_mmap.ACCESS_READ)
        else:
            buf = bytearray(size)
            if f.readinto(buf) != size:
                raise Truncated(f"{path}: file shrank while reading", needed=size)
    return decode_share(buf, verify=verify, copy=copy, max_total_size=max_total_size)


def write_file(path: StrPath, data: bytes | bytearray | memoryview | Iterable[Part]) -> int:
    """Write an encoding (bytes-like, or the list of parts) atomically; return bytes written.

    Writes a temporary file beside ``path``, fsyncs it and renames it over ``path``, so a
    reader never sees a half-written share file.
    """
    parts: list[Part | bytearray]
    parts = [data] if isinstance(data, bytes | bytearray | memoryview) else list(data)
    target = Path(path)
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(6)}.tmp")
    written = 0
    try:
        with open(tmp, "wb") as f:
            for part in parts:
                written += f.write(part)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return written


def write_share_volume(path: StrPath, shares: np.ndarray, alpha: np.ndarray, **kw: Any) -> int:
    """Encode (as :func:`encode_share_volume`) and write without joining a copy in memory."""
    return write_file(path, volume_parts(shares, alpha, **kw))


def write_share_image(path: StrPath, shares: np.ndarray, **kw: Any) -> int:
    """Encode (as :func:`encode_share_image`) and write atomically."""
    return write_file(path, image_parts(shares, **kw))


def plan_header(
    kind: Kind | str,
    scheme: str,
    shape: tuple[int, ...],
    *,
    volume_id: str = "v",
    params: Mapping[str, object] | None = None,
    bit_width: int | None = None,
    opacity: Opacity | str | None = None,
    x: int = 1,
    k: int = 2,
    n: int = 2,
    view_id: str | None = None,
    nonce: bytes | None = None,
    sharing_nonce: bytes | None = None,
    view_hash: bytes | None = None,
) -> WireHeader:
    """The validated header an encoder would write for these parameters (no data needed).

    ``opacity`` defaults to float32 for a volume and uint8 for an image; ``bit_width`` to
    the scheme's (required when the scheme leaves it to the data).  Spacing and origin do
    not change the size.
    """
    kd = as_enum(Kind, kind, "kind")
    xi, ki, ni = index(x, "x"), index(k, "k"), index(n, "n")
    norm = normalise(params)
    lay = layout_for(kd, scheme, ki, ni, norm)
    width = lay.width(bit_width)
    if width is None:
        raise BadParameter(f"{scheme} share {kd.value}: give bit_width (data dependent)")
    if opacity is None:
        opacity = Opacity.FLOAT32 if kd is Kind.VOLUME else Opacity.UINT8
    vol = kd is Kind.VOLUME
    h = WireHeader(
        kind=kd,
        scheme=scheme,
        x=xi,
        k=ki,
        n=ni,
        shape=tuple(index(d, "shape") for d in shape),
        channels=lay.channels,
        bit_width=index(width, "bit_width"),
        value_encoding=lay.encoding,
        opacity=as_enum(Opacity, opacity, "opacity"),
        volume_id=volume_id,
        params=norm,
        view_id=view_id,
        nonce=nonce,
        sharing_nonce=sharing_nonce,
        view_hash=view_hash,
        spacing=(1.0, 1.0, 1.0) if vol else None,
        origin=(0.0, 0.0, 0.0) if vol else None,
    )
    return build_header(h)[0]


def encoded_size(kind: Kind | str, scheme: str, shape: tuple[int, ...], **kw: Any) -> int:
    """Exact bytes of an encoding (header + payload + 16-byte trailer); args: plan_header.

    Known sizes (DESIGN §1, "Data overhead"): payload of an SR-MPVR share image without
    opacity = ceil(3·b·H·W / 8), b = ceil(log2 q); the uint8 opacity adds H·W bytes, so k
    share images with one opacity cost 3bk + 8 bits per pixel (SR-RSS: 1 channel, k = 4:
    4b + 8) plus a fixed header and trailer per image.
    """
    return plan_header(kind, scheme, shape, **kw).total_size


def payload_size(kind: Kind | str, scheme: str, shape: tuple[int, ...], **kw: Any) -> int:
    """Payload bytes only (values and opacity), as :func:`encoded_size` without overheads."""
    return plan_header(kind, scheme, shape, **kw).payload_size
