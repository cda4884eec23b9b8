"""Share images on the wire, with the request's nonce echoed in the header.

The bytes are those of :mod:`sharecast.schemes.files` / :mod:`sharecast.wire` (no JSON, no
base64); this module only adds the ``nonce`` a client puts in its render request, so a
client can tell that an answer belongs to its request, and the exact expected size, so it
can refuse an oversized answer before reading it.
"""

from __future__ import annotations

from .. import wire
from ..schemes import SchemeParams, ShareImage, files

#: media type of wire-format bodies (share volumes up, share images down)
MEDIA_TYPE = "application/vnd.sharecast.share"


def encode_image(im: ShareImage, *, with_opacity: bool = True, nonce: bytes | None = None) -> bytes:
    """Bytes of a share image (:func:`sharecast.schemes.files.encode_image`) plus nonce."""
    return files.encode_image(im, with_opacity=with_opacity, nonce=nonce)


def decode_image(
    buf: bytes | bytearray | memoryview, *, max_total_size: int | None = None
) -> tuple[ShareImage, wire.WireHeader]:
    """A share image and its header (checksum verified, parameters re-validated)."""
    return files.decode_image_with_header(buf, max_total_size=max_total_size)


def image_size(
    p: SchemeParams,
    width: int,
    height: int,
    *,
    x: int,
    volume_id: str,
    with_opacity: bool,
    view_id: str | None = None,
    nonce: bytes | None = None,
    sharing_nonce: str = "",
    view_hash: str = "",
) -> int:
    """Exact bytes of the share image a datacenter must answer (header, payload, trailer)."""
    return files.image_size(
        p,
        width,
        height,
        x=x,
        volume_id=volume_id,
        with_opacity=with_opacity,
        view_id=view_id,
        nonce=nonce,
        sharing_nonce=sharing_nonce,
        view_hash=view_hash,
    )
