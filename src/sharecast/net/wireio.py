"""Share images on the wire, with the request's nonce echoed in the header.

The bytes are those of :mod:`sharecast.schemes.files` / :mod:`sharecast.wire` (no JSON, no
base64); this module only adds the ``nonce`` a client puts in its render request, so a
client can tell that an answer belongs to its request, and the exact expected size, so it
can refuse an oversized answer before reading it.
"""

from __future__ import annotations

import numpy as np

from .. import wire
from ..schemes import SchemeParams, ShareImage
from ..schemes.files import params_from_header, wire_params

#: media type of wire-format bodies (share volumes up, share images down)
MEDIA_TYPE = "application/vnd.sharecast.share"


def _bit_width(p: SchemeParams) -> int:
    return p.precision if p.scheme == "msss" else p.image_value_bits


def encode_image(im: ShareImage, *, with_opacity: bool = True, nonce: bytes | None = None
                 ) -> bytes:
    """Bytes of a share image (as :func:`sharecast.schemes.files.encode_image`) plus nonce."""
    p = im.params
    vals = im.values
    if p.scheme == "msss":
        vals = vals.astype(np.float32 if p.precision == 32 else np.float64, copy=False)
    return wire.encode_share_image(
        np.ascontiguousarray(vals), scheme=p.scheme, x=im.x, k=p.k, n=p.n,
        volume_id=im.volume_id, params=wire_params(p),
        opacity=im.opacity if with_opacity else None, view_id=im.view_id or None,
        nonce=nonce, bit_width=_bit_width(p))


def decode_image(buf, *, max_total_size: int | None = None
                 ) -> tuple[ShareImage, wire.WireHeader]:
    """A share image and its header (checksum verified, parameters re-validated)."""
    f = wire.decode_share_image(buf, copy=True, max_total_size=max_total_size)
    h = f.header
    p = params_from_header(h)
    vals = f.shares
    if vals.ndim == 2:
        vals = vals[..., None]
    return ShareImage(p, h.x, vals, f.opacity, h.volume_id, h.view_id or ""), h


def image_size(p: SchemeParams, width: int, height: int, *, x: int, volume_id: str,
               with_opacity: bool, view_id: str | None = None, nonce: bytes | None = None
               ) -> int:
    """Exact bytes of the share image a datacenter must answer (header, payload, trailer)."""
    return wire.encoded_size("image", p.scheme, (height, width), volume_id=volume_id,
                             params=wire_params(p), bit_width=_bit_width(p),
                             opacity="uint8" if with_opacity else "none", x=x, k=p.k, n=p.n,
                             view_id=view_id, nonce=nonce)
