"""Share volumes and share images to and from the wire format (:mod:`sharecast.wire`).

The same bytes are written by the CLI (``sharecast share``, ``render-share``) and sent
over the network: the header carries the scheme, k, n, the share index and the public
parameters (the parameter class's :meth:`~sharecast.schemes.SchemeParams.to_wire`), so a
decoded share is self-describing.  Decoding validates the parameters once, in the
scheme's parameter class, through the wire format's scheme hook.

Binding (issue 9.5): a share volume carries its sharing nonce, a share image the sharing
nonce of the volume it was rendered from and the view hash of its camera and step (the
wire's ``sharing_nonce`` / ``view_hash`` fields, 16 bytes each, here 32 hex digits).
Files written before these fields existed decode with ``""`` (unbound).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import wire
from ._params import SchemeParams
from ._registry import get_scheme
from ._types import ShareImage, ShareVolume

if TYPE_CHECKING:
    from typing_extensions import Buffer

StrPath = str | os.PathLike[str]


def _hex_bytes(value: str, what: str) -> bytes | None:
    """The 16 bytes of a 32-hex-digit binding field, or None for ``""``."""
    if not value:
        return None
    try:
        raw = bytes.fromhex(value)
    except ValueError:
        raw = b""
    if len(raw) != 16:
        raise wire.BadParameter(f"{what} must be 32 hex digits, got {value!r}")
    return raw


def _hex(value: bytes | None) -> str:
    return value.hex() if value else ""


def wire_params(p: SchemeParams) -> dict[str, int]:
    """The scheme's public parameters as wire key/values."""
    return p.to_wire()


def params_from_header(h: wire.WireHeader) -> SchemeParams:
    """The scheme parameters a header carries (validated when the header was)."""
    parsed = h.layout.parsed if h.layout is not None else None
    if isinstance(parsed, SchemeParams):
        return parsed
    p: SchemeParams = get_scheme(h.scheme).params_type.from_wire(h.k, h.n, h.params)
    return p


def image_bit_width(p: SchemeParams) -> int:
    """Bits per share-image value on the wire (the float precision for float images)."""
    return p.image_value_bits


def encode_volume(sv: ShareVolume) -> bytes:
    """Bytes of a share volume (values at their bit width, opacity float32 exact)."""
    p = sv.params
    vals = sv.values[..., 0] if p.channels == 1 else sv.values
    # a scheme without opacity (xray) sends its all-zero alpha as one byte per voxel
    no_opacity = not get_scheme(p.scheme).pre_classified
    return wire.encode_share_volume(
        np.ascontiguousarray(vals),
        np.ascontiguousarray(sv.alpha, dtype=np.float32),
        opacity="uint8" if no_opacity else "float32",
        scheme=p.scheme,
        x=sv.x,
        k=p.k,
        n=p.n,
        volume_id=sv.volume_id,
        params=p.to_wire(),
        spacing=sv.spacing,
        origin=sv.origin,
        sharing_nonce=_hex_bytes(sv.sharing_nonce, "sharing nonce"),
    )


def _triple(v: tuple[float, float, float] | None) -> tuple[float, float, float]:
    if v is None:  # pragma: no cover - a validated volume header has both
        raise wire.BadParameter("share volume header without spacing/origin")
    return (float(v[0]), float(v[1]), float(v[2]))


def decode_volume(buf: Buffer, *, max_total_size: int | None = None) -> ShareVolume:
    """A share volume from its bytes (checksum verified), values in the scheme's dtype."""
    f = wire.decode_share_volume(buf, copy=True, max_total_size=max_total_size)
    h = f.header
    p = params_from_header(h)
    vals = f.shares.reshape(f.shares.shape[:3] + (p.channels,))
    dtype = get_scheme(p.scheme).volume_dtype(p)
    return ShareVolume(
        p,
        h.x,
        np.ascontiguousarray(vals, dtype=dtype),
        np.ascontiguousarray(f.alpha),
        _triple(h.spacing),
        _triple(h.origin),
        h.volume_id,
        _hex(h.sharing_nonce),
    )


def encode_image(im: ShareImage, *, with_opacity: bool = True, nonce: bytes | None = None) -> bytes:
    """Bytes of a share image (opacity as uint8, only if present and wanted; ``nonce``:
    the request's nonce, echoed so a client can match answer and request)."""
    p = im.params
    vals = im.values.astype(get_scheme(p.scheme).image_dtype(p), copy=False)
    if p.channels == 1:
        vals = vals[..., 0]
    return wire.encode_share_image(
        np.ascontiguousarray(vals),
        scheme=p.scheme,
        x=im.x,
        k=p.k,
        n=p.n,
        volume_id=im.volume_id,
        params=p.to_wire(),
        opacity=im.opacity if with_opacity else None,
        view_id=im.view_id or None,
        nonce=nonce,
        sharing_nonce=_hex_bytes(im.sharing_nonce, "sharing nonce"),
        view_hash=_hex_bytes(im.view_hash, "view hash"),
    )


def decode_image_with_header(
    buf: Buffer, *, max_total_size: int | None = None
) -> tuple[ShareImage, wire.WireHeader]:
    """A share image and its header (checksum verified, parameters validated)."""
    f = wire.decode_share_image(buf, copy=True, max_total_size=max_total_size)
    h = f.header
    p = params_from_header(h)
    vals = f.shares.reshape(f.shares.shape[:2] + (p.channels,))
    im = ShareImage(
        p,
        h.x,
        vals,
        f.opacity,
        h.volume_id,
        h.view_id or "",
        _hex(h.sharing_nonce),
        _hex(h.view_hash),
    )
    return im, h


def decode_image(buf: Buffer, *, max_total_size: int | None = None) -> ShareImage:
    """A share image from its bytes (checksum verified)."""
    return decode_image_with_header(buf, max_total_size=max_total_size)[0]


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
    """Exact bytes of the encoding of one share image (header, payload, trailer); the
    binding fields as hex (``""``: absent)."""
    return wire.encoded_size(
        "image",
        p.scheme,
        (height, width),
        volume_id=volume_id,
        params=p.to_wire(),
        opacity="uint8" if with_opacity else "none",
        x=x,
        k=p.k,
        n=p.n,
        view_id=view_id,
        nonce=nonce,
        sharing_nonce=_hex_bytes(sharing_nonce, "sharing nonce"),
        view_hash=_hex_bytes(view_hash, "view hash"),
    )


def write_volume(path: StrPath, sv: ShareVolume) -> Path:
    """Write a share volume file atomically (creating its folder)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    wire.write_file(path, encode_volume(sv))
    return Path(path)


def read_volume(path: StrPath) -> ShareVolume:
    """Read a share volume file."""
    return decode_volume(Path(path).read_bytes())


def write_image(path: StrPath, im: ShareImage, *, with_opacity: bool = True) -> Path:
    """Write a share image file atomically (creating its folder)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    wire.write_file(path, encode_image(im, with_opacity=with_opacity))
    return Path(path)


def read_image(path: StrPath) -> ShareImage:
    """Read a share image file."""
    return decode_image(Path(path).read_bytes())
