"""Encoding and decoding of share volumes and share images (layout: package docstring)."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._bits import pack_values, unpack_values
from ._brickrec import sparse_payload_to_dense
from ._errors import BadParameter, ChecksumMismatch, Truncated
from ._formats import Kind, ValueEncoding, ValueLayout, format_named
from ._header import (
    DIGEST_SIZE,
    Opacity,
    WireHeader,
    as_enum,
    build_header,
    parse_header,
)
from ._params import ParamValue, normalise

if TYPE_CHECKING:
    from typing_extensions import Buffer

Part = bytes | memoryview


class _HeaderFields:
    """Shortcuts to the header's fields."""

    header: WireHeader

    @property
    def scheme(self) -> str:
        return self.header.scheme

    @property
    def x(self) -> int:
        return self.header.x

    @property
    def k(self) -> int:
        return self.header.k

    @property
    def n(self) -> int:
        return self.header.n

    @property
    def shape(self) -> tuple[int, ...]:
        return self.header.shape

    @property
    def params(self) -> dict[str, ParamValue]:
        return self.header.params

    @property
    def volume_id(self) -> str:
        return self.header.volume_id


@dataclass(frozen=True)
class ShareVolumeFile(_HeaderFields):
    """A decoded share volume (owner → datacenter ``header.x``).

    Attributes:
        header: the validated header (scheme, x, k, n, params, spacing, origin, volume id).
        shares: colour shares, ``(nz, ny, nx, C)``, or ``(nz, ny, nx)`` for one channel;
            uint16 at <= 16 bits, int64 above.
        alpha: opacity, float32 ``(nz, ny, nx)``, bit-identical to what was encoded.

    Arrays may be read-only views into the decoded buffer (``copy=True`` gives own arrays).
    """

    header: WireHeader
    shares: np.ndarray
    alpha: np.ndarray

    @property
    def spacing(self) -> tuple[float, float, float] | None:
        return self.header.spacing

    @property
    def origin(self) -> tuple[float, float, float] | None:
        return self.header.origin


@dataclass(frozen=True)
class ShareImageFile(_HeaderFields):
    """A decoded share image (datacenter ``header.x`` → client).

    Attributes:
        header: the validated header (scheme, x, k, n, params, volume id, view id, nonce).
        shares: ``(H, W, C)``, or ``(H, W)`` for one channel: int64 for integer values,
            float32/float64 for float values.
        opacity: ``(H, W)`` uint8 = round(A · 255), or ``None`` when it was not sent.
    """

    header: WireHeader
    shares: np.ndarray
    opacity: np.ndarray | None

    @property
    def view_id(self) -> str | None:
        return self.header.view_id

    @property
    def nonce(self) -> bytes | None:
        return self.header.nonce

    @property
    def alpha(self) -> np.ndarray | None:
        """Pixel opacity as float32 ``opacity / 255``, or ``None``."""
        return None if self.opacity is None else self.opacity.astype(np.float32) / np.float32(255)


def layout_for(
    kind: Kind, scheme: str, k: int, n: int, params: Mapping[str, ParamValue]
) -> ValueLayout:
    """The registered scheme's value layout for these parameters (BadParameter if none)."""
    return format_named(scheme).wire_layout(kind, k, n, params)


def index(value: object, what: str) -> int:
    """An exact integer argument (int or numpy integer, not bool/float), else BadParameter."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise BadParameter(f"{what} must be an integer, found {value!r}")
    return int(value)


def _grid_values(shares: np.ndarray, grid: tuple[int, ...], channels: int, what: str) -> None:
    ok = shares.shape == (*grid, channels) or (channels == 1 and shares.shape == grid)
    if not ok:
        want = f"{(*grid, channels)}" + (f" or {grid}" if channels == 1 else "")
        raise BadParameter(f"{what} shares must have shape {want}, found {shares.shape}")


def _int_values(shares: np.ndarray, what: str) -> None:
    if shares.dtype.kind not in "iu":
        raise BadParameter(f"{what} shares must be integers, found dtype {shares.dtype}")


def _in_unit(a: np.ndarray, what: str) -> None:
    bad = ~((a >= 0) & (a <= 1))
    if bad.any():
        i = int(np.argmax(bad.reshape(-1)))
        raise BadParameter(
            f"{what} must be finite and in [0, 1], found {float(a.reshape(-1)[i])} "
            f"at flat index {i}"
        )


def _alpha_u8(alpha: np.ndarray) -> np.ndarray:
    """uint8 opacity for a volume, only if it decodes back bit-identically (u8 / 255 in f32)."""
    u8 = np.rint(alpha.astype(np.float64) * 255.0).astype(np.uint8)
    back = u8.astype(np.float32) / np.float32(255)
    bad = back.view(np.uint32) != alpha.view(np.uint32)
    if bad.any():
        i = int(np.argmax(bad.reshape(-1)))
        found = float(alpha.reshape(-1)[i])
        raise BadParameter(
            f"opacity='uint8' needs every alpha to be a float32 k/255; alpha at "
            f"flat index {i} is {found!r}; use opacity='float32'"
        )
    return u8


def _parts(header: WireHeader, values: np.ndarray, opacity: np.ndarray | None) -> list[Part]:
    """Header bytes, packed values, padding and opacity bytes, and the BLAKE2b trailer."""
    norm, head = build_header(header)
    vals: Part
    if norm.value_encoding is ValueEncoding.FLOAT:
        arr = np.ascontiguousarray(values, dtype=f"<f{norm.bit_width // 8}")
        vals = arr.reshape(-1).view(np.uint8).data
    else:
        bound, what = norm.value_bound()
        vals = pack_values(values, norm.bit_width, max_value=bound, what=what)
    parts: list[Part] = [head, vals]
    if opacity is not None:
        parts.append(bytes(norm.opacity_offset - norm.values_size))
        dt = "<f4" if norm.opacity is Opacity.FLOAT32 else "u1"
        parts.append(np.ascontiguousarray(opacity, dtype=dt).reshape(-1).view(np.uint8).data)
    h = hashlib.blake2b(digest_size=DIGEST_SIZE)
    for part in parts:
        h.update(part)
    parts.append(h.digest())
    if sum(len(p) for p in parts) != norm.total_size:  # pragma: no cover - internal invariant
        raise RuntimeError("wire encoder produced a size different from its header")
    return parts


def _width(lay: ValueLayout, requested: int | None, shares: np.ndarray) -> int:
    """The bit width to write: requested, fixed by the scheme, or from the data's maximum."""
    width = lay.width(requested)
    if width is None:
        width = max(1, int(shares.max(initial=0)).bit_length())
    return index(width, "bit_width")


def volume_parts(
    shares: np.ndarray,
    alpha: np.ndarray,
    *,
    scheme: str,
    x: int,
    k: int,
    n: int,
    volume_id: str,
    params: Mapping[str, object] | None = None,
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    bit_width: int | None = None,
    opacity: Opacity | str = "float32",
    sharing_nonce: bytes | None = None,
) -> list[Part]:
    """The pieces of :func:`encode_share_volume`'s output, for streaming writes."""
    op = as_enum(Opacity, opacity, "volume opacity")
    shares, alpha = np.asarray(shares), np.asarray(alpha)
    if alpha.ndim != 3 or alpha.dtype != np.float32:
        raise BadParameter(f"alpha must be float32 (nz, ny, nx), found {alpha.dtype} {alpha.shape}")
    xi, ki, ni = index(x, "x"), index(k, "k"), index(n, "n")
    norm = normalise(params)
    lay = layout_for(Kind.VOLUME, scheme, ki, ni, norm)
    _grid_values(shares, alpha.shape, lay.channels, "volume")
    _int_values(shares, "volume")
    _in_unit(alpha, "alpha")
    op_arr = _alpha_u8(alpha) if op is Opacity.UINT8 else alpha
    header = WireHeader(
        kind=Kind.VOLUME,
        scheme=scheme,
        x=xi,
        k=ki,
        n=ni,
        shape=tuple(int(d) for d in alpha.shape),
        channels=lay.channels,
        bit_width=_width(lay, bit_width, shares),
        value_encoding=ValueEncoding.UINT,
        opacity=op,
        volume_id=volume_id,
        params=norm,
        spacing=(float(spacing[0]), float(spacing[1]), float(spacing[2])),
        origin=(float(origin[0]), float(origin[1]), float(origin[2])),
        sharing_nonce=None if sharing_nonce is None else bytes(sharing_nonce),
    )
    return _parts(header, shares, op_arr)


def encode_share_volume(
    shares: np.ndarray,
    alpha: np.ndarray,
    *,
    scheme: str,
    x: int,
    k: int,
    n: int,
    volume_id: str,
    params: Mapping[str, object] | None = None,
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    bit_width: int | None = None,
    opacity: Opacity | str = "float32",
    sharing_nonce: bytes | None = None,
) -> bytes:
    """Encode share volume ``x`` of a (k, n) scheme for datacenter ``x``.

    Args:
        shares: integer colour shares, shape ``(nz, ny, nx, C)`` (or ``(nz, ny, nx)`` for
            one channel), within the bound the scheme's layout gives.
        alpha: float32 ``(nz, ny, nx)`` opacity in [0, 1], stored exactly.
        scheme: a registered scheme's name (``"mpvr"``, ``"msss"``, ``"rss"``, ...).
        x, k, n: share index and threshold.
        volume_id: 1..64 chars of ``[A-Za-z0-9._-]``, starting alphanumeric.
        params: the scheme's public parameters (its ``to_wire()``), plus any own keys.
        spacing, origin: the grid geometry in x, y, z order.
        bit_width: default the scheme's (e.g. ceil(log2 q) for SR-MPVR).
        opacity: ``"float32"`` (default) or ``"uint8"`` when every alpha is k/255 exactly
            (refused otherwise).
        sharing_nonce: the sharing's random 16-byte nonce (binds images to this sharing).

    Raises:
        BadParameter: a value does not fit the width or bound (e.g. ``>= q``), bad id/shape.
    """
    return b"".join(
        volume_parts(
            shares,
            alpha,
            scheme=scheme,
            x=x,
            k=k,
            n=n,
            volume_id=volume_id,
            params=params,
            spacing=spacing,
            origin=origin,
            bit_width=bit_width,
            opacity=opacity,
            sharing_nonce=sharing_nonce,
        )
    )


def image_parts(
    shares: np.ndarray,
    *,
    scheme: str,
    x: int,
    k: int,
    n: int,
    volume_id: str,
    params: Mapping[str, object] | None = None,
    opacity: np.ndarray | None = None,
    view_id: str | None = None,
    nonce: bytes | None = None,
    bit_width: int | None = None,
    sharing_nonce: bytes | None = None,
    view_hash: bytes | None = None,
) -> list[Part]:
    """The pieces of :func:`encode_share_image`'s output, for streaming writes."""
    shares = np.asarray(shares)
    xi, ki, ni = index(x, "x"), index(k, "k"), index(n, "n")
    norm = normalise(params)
    lay = layout_for(Kind.IMAGE, scheme, ki, ni, norm)
    if shares.ndim < 2:
        raise BadParameter(f"image shares must be (H, W[, C]), found shape {shares.shape}")
    grid = tuple(int(d) for d in shares.shape[:2])
    _grid_values(shares, grid, lay.channels, "image")
    if lay.encoding is ValueEncoding.FLOAT:
        if shares.dtype.kind != "f":
            raise BadParameter(f"{scheme} image shares must be floats, found {shares.dtype}")
        width = index(lay.width(bit_width) or shares.dtype.itemsize * 8, "bit_width")
        if width not in (32, 64):
            raise BadParameter(f"{scheme} float precision must be 32 or 64 bits, found {width}")
        with np.errstate(over="ignore"):  # float64 -> float32 overflow is refused below
            shares = shares.astype(f"<f{width // 8}", copy=False)
        if not np.isfinite(shares).all():
            raise BadParameter(f"{scheme} image shares must be finite (at the chosen precision)")
    else:
        _int_values(shares, "image")
        width = _width(lay, bit_width, shares)
    op, op_arr = Opacity.NONE, None
    if opacity is not None:
        op_arr = np.asarray(opacity)
        if op_arr.shape != grid:
            raise BadParameter(f"image opacity must have shape {grid}, found {op_arr.shape}")
        if op_arr.dtype != np.uint8:
            if op_arr.dtype.kind != "f":
                raise BadParameter(
                    f"image opacity must be uint8 or float in [0, 1], found {op_arr.dtype}"
                )
            _in_unit(op_arr, "image opacity")
            op_arr = np.rint(op_arr.astype(np.float64) * 255.0).astype(np.uint8)
        op = Opacity.UINT8
    header = WireHeader(
        kind=Kind.IMAGE,
        scheme=scheme,
        x=xi,
        k=ki,
        n=ni,
        shape=grid,
        channels=lay.channels,
        bit_width=width,
        value_encoding=lay.encoding,
        opacity=op,
        volume_id=volume_id,
        params=norm,
        view_id=view_id,
        nonce=None if nonce is None else bytes(nonce),
        sharing_nonce=None if sharing_nonce is None else bytes(sharing_nonce),
        view_hash=None if view_hash is None else bytes(view_hash),
    )
    return _parts(header, shares, op_arr)


def encode_share_image(
    shares: np.ndarray,
    *,
    scheme: str,
    x: int,
    k: int,
    n: int,
    volume_id: str,
    params: Mapping[str, object] | None = None,
    opacity: np.ndarray | None = None,
    view_id: str | None = None,
    nonce: bytes | None = None,
    bit_width: int | None = None,
    sharing_nonce: bytes | None = None,
    view_hash: bytes | None = None,
) -> bytes:
    """Encode the share image rendered by datacenter ``x``.

    Args:
        shares: ``(H, W, C)`` (or ``(H, W)`` for one channel): integers within the scheme's
            bound, or floats when the scheme's layout says so (SR-MSSS).
        scheme, x, k, n, volume_id, params: as :func:`encode_share_volume`.
        opacity: ``None`` (not sent: the client needs it from one datacenter only), a uint8
            ``(H, W)`` array, or floats A in [0, 1] sent as round(A · 255) (half to even).
        view_id, nonce: optional request identification (id charset as volume ids,
            nonce <= 64 bytes).
        bit_width: default the scheme's (it follows from the parameters).
        sharing_nonce, view_hash: the binding fields (16 bytes each): the sharing the image
            was rendered from and the digest of its view.
    """
    return b"".join(
        image_parts(
            shares,
            scheme=scheme,
            x=x,
            k=k,
            n=n,
            volume_id=volume_id,
            params=params,
            opacity=opacity,
            view_id=view_id,
            nonce=nonce,
            bit_width=bit_width,
            sharing_nonce=sharing_nonce,
            view_hash=view_hash,
        )
    )


def _view(mv: memoryview, offset: int, dtype: str, count: int, copy: bool) -> np.ndarray:
    arr = np.frombuffer(mv, dtype=dtype, count=count, offset=offset)
    if copy or not arr.flags.aligned or not arr.dtype.isnative:
        arr = arr.astype(arr.dtype.newbyteorder("="), copy=True)
    return arr


def _decode(
    buf: Buffer, want: Kind | None, verify: bool, copy: bool, max_total_size: int | None
) -> tuple[WireHeader, np.ndarray, np.ndarray | None]:
    mv = memoryview(buf).cast("B")
    h = parse_header(mv, max_total_size=max_total_size)
    if want is not None and h.kind is not want:
        raise BadParameter(f"expected a share {want.value}, found a share {h.kind.value}")
    if len(mv) < h.total_size:
        raise Truncated(
            f"share {h.kind.value} needs {h.total_size} bytes, found {len(mv)}",
            needed=h.total_size,
            found=len(mv),
        )
    if len(mv) > h.total_size:
        raise BadParameter(
            f"{len(mv) - h.total_size} trailing bytes after the "
            f"{h.total_size}-byte share {h.kind.value}"
        )
    if h.sparse:
        sv, sa = sparse_payload_to_dense(h, mv, verify=verify)
        return h, sv if h.channels > 1 else sv[..., 0], sa
    if verify:
        digest = hashlib.blake2b(mv[:-DIGEST_SIZE], digest_size=DIGEST_SIZE).digest()
        if digest != bytes(mv[-DIGEST_SIZE:]):
            raise ChecksumMismatch(
                f"BLAKE2b-128 mismatch: trailer {mv[-DIGEST_SIZE:].hex()}, "
                f"content gives {digest.hex()}"
            )
    start, nval = h.header_size, h.count * h.channels
    grid = h.shape + ((h.channels,) if h.channels > 1 else ())
    if h.value_encoding is ValueEncoding.FLOAT:
        vals = _view(mv, start, f"<f{h.bit_width // 8}", nval, copy)
        if not np.isfinite(vals).all():
            raise BadParameter(f"{h.scheme} share values must be finite, found NaN or infinity")
    else:
        bound, what = h.value_bound()
        if h.kind is Kind.VOLUME and h.bit_width == 16:
            vals = _view(mv, start, "<u2", nval, copy)
            if nval and int(vals.max()) > bound:
                raise BadParameter(f"share value {int(vals.max())} exceeds {what} = {bound}")
        else:
            raw = unpack_values(
                mv[start : start + h.values_size], h.bit_width, nval, max_value=bound, what=what
            )
            small = h.kind is Kind.VOLUME and h.bit_width < 16
            vals = raw.astype(np.uint16) if small else raw.view(np.int64)
    op_at, op = start + h.opacity_offset, None
    if h.opacity_offset > h.values_size and any(mv[start + h.values_size : op_at]):
        raise BadParameter("alignment padding before the opacity must be zero")
    if h.opacity is Opacity.FLOAT32:
        op = _view(mv, op_at, "<f4", h.count, copy)
        _in_unit(op, "alpha")
    elif h.opacity is Opacity.UINT8:
        op = _view(mv, op_at, "u1", h.count, copy)
        if h.kind is Kind.VOLUME:
            op = op.astype(np.float32) / np.float32(255)
    return h, vals.reshape(grid), None if op is None else op.reshape(h.shape)


def decode_share_volume(
    buf: Buffer, *, verify: bool = True, copy: bool = False, max_total_size: int | None = None
) -> ShareVolumeFile:
    """Decode a share volume from bytes, bytearray, memoryview or mmap.

    Args:
        verify: check the BLAKE2b-128 trailer (on by default; transport integrity only).
        copy: return own, writable arrays (default: zero-copy views where the layout allows).
        max_total_size: refuse (TooLarge) an encoding whose header declares more bytes.

    Raises:
        WireFormatError: any subclass, with what was expected and what was found.
    """
    h, vals, op = _decode(buf, Kind.VOLUME, verify, copy, max_total_size)
    assert op is not None  # a volume always carries its opacity (validated)
    return ShareVolumeFile(header=h, shares=vals, alpha=op)


def decode_share_image(
    buf: Buffer, *, verify: bool = True, copy: bool = False, max_total_size: int | None = None
) -> ShareImageFile:
    """Decode a share image; arguments as :func:`decode_share_volume`."""
    h, vals, op = _decode(buf, Kind.IMAGE, verify, copy, max_total_size)
    return ShareImageFile(header=h, shares=vals, opacity=op)


def decode_share(
    buf: Buffer, *, verify: bool = True, copy: bool = False, max_total_size: int | None = None
) -> ShareVolumeFile | ShareImageFile:
    """Decode either kind, as the header says."""
    h, vals, op = _decode(buf, None, verify, copy, max_total_size)
    if h.kind is Kind.VOLUME:
        assert op is not None
        return ShareVolumeFile(header=h, shares=vals, alpha=op)
    return ShareImageFile(header=h, shares=vals, opacity=op)
