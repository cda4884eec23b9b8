"""Share volumes and share images to and from the wire format (:mod:`sharecast.wire`).

The same bytes are written by the CLI (``sharecast share``, ``render-share``) and sent
over the network: the header carries the scheme, k, n, the share index and the public
parameters, so a decoded share is self-describing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import wire
from ._params import SchemeParams
from ._types import ShareImage, ShareVolume

#: public parameters each scheme puts on the wire
_KEYS = {
    "mpvr": ("q", "d", "f"),
    "msss": ("coef_min", "coef_max", "precision"),
    "rss": ("g", "coef_min", "coef_max"),
}


def wire_params(p: SchemeParams) -> dict:
    """The scheme's public parameters as wire key/values."""
    out = {key: int(getattr(p, key)) for key in _KEYS[p.scheme]}
    if p.scheme == "rss":
        out["share_max"] = int(p.volume_share_max)
    return out


def params_from_header(h: wire.WireHeader) -> SchemeParams:
    """Rebuild (and re-validate) the scheme parameters a header carries."""
    kw = {key: int(h.params[key]) for key in _KEYS[h.scheme.value] if key in h.params}
    return SchemeParams(h.scheme.value, h.k, h.n, **kw)


def encode_volume(sv: ShareVolume) -> bytes:
    """Bytes of a share volume (values at their bit width, opacity float32 exact)."""
    p = sv.params
    vals = sv.values[..., 0] if p.scheme == "rss" else sv.values
    width = None if p.scheme != "msss" else max(1, int(p.volume_share_max).bit_length())
    return wire.encode_share_volume(
        np.ascontiguousarray(vals),
        np.ascontiguousarray(sv.alpha, dtype=np.float32),
        scheme=p.scheme,
        x=sv.x,
        k=p.k,
        n=p.n,
        volume_id=sv.volume_id,
        params=wire_params(p),
        spacing=sv.spacing,
        origin=sv.origin,
        bit_width=width,
    )


def decode_volume(buf, *, max_total_size: int | None = None) -> ShareVolume:
    """A share volume from its bytes (checksum verified)."""
    f = wire.decode_share_volume(buf, copy=True, max_total_size=max_total_size)
    h = f.header
    p = params_from_header(h)
    vals = f.shares
    if p.scheme == "rss":
        vals = vals[..., None]
    elif vals.dtype != np.int64:
        vals = vals.astype(np.int64)
    return ShareVolume(
        p,
        h.x,
        np.ascontiguousarray(vals),
        np.ascontiguousarray(f.alpha),
        tuple(h.spacing),
        tuple(h.origin),
        h.volume_id,
    )


def image_bit_width(p: SchemeParams) -> int:
    """Bits per share-image value on the wire (float bits for SR-MSSS)."""
    return p.precision if p.scheme == "msss" else p.image_value_bits


def encode_image(im: ShareImage, *, with_opacity: bool = True, nonce: bytes | None = None) -> bytes:
    """Bytes of a share image (opacity as uint8, only if present and wanted; ``nonce``:
    the request's nonce, echoed so a client can match answer and request)."""
    p = im.params
    vals = im.values
    if p.scheme == "msss":
        vals = vals.astype(np.float32 if p.precision == 32 else np.float64, copy=False)
    op = im.opacity if with_opacity else None
    return wire.encode_share_image(
        np.ascontiguousarray(vals),
        scheme=p.scheme,
        x=im.x,
        k=p.k,
        n=p.n,
        volume_id=im.volume_id,
        params=wire_params(p),
        opacity=op,
        view_id=im.view_id or None,
        nonce=nonce,
        bit_width=image_bit_width(p),
    )


def decode_image_with_header(
    buf, *, max_total_size: int | None = None
) -> tuple[ShareImage, wire.WireHeader]:
    """A share image and its header (checksum verified, parameters re-validated)."""
    f = wire.decode_share_image(buf, copy=True, max_total_size=max_total_size)
    h = f.header
    p = params_from_header(h)
    vals = f.shares
    if vals.ndim == 2:
        vals = vals[..., None]
    return ShareImage(p, h.x, vals, f.opacity, h.volume_id, h.view_id or ""), h


def decode_image(buf, *, max_total_size: int | None = None) -> ShareImage:
    """A share image from its bytes (checksum verified)."""
    return decode_image_with_header(buf, max_total_size=max_total_size)[0]


def write_volume(path: str | Path, sv: ShareVolume) -> Path:
    """Write a share volume file atomically (creating its folder)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    wire.write_file(path, encode_volume(sv))
    return Path(path)


def read_volume(path: str | Path) -> ShareVolume:
    """Read a share volume file."""
    return decode_volume(Path(path).read_bytes())


def write_image(path: str | Path, im: ShareImage, *, with_opacity: bool = True) -> Path:
    """Write a share image file atomically (creating its folder)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    wire.write_file(path, encode_image(im, with_opacity=with_opacity))
    return Path(path)


def read_image(path: str | Path) -> ShareImage:
    """Read a share image file."""
    return decode_image(Path(path).read_bytes())
