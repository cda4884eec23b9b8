"""sharecast.wire — the one versioned binary format for share volumes and share images.

Used by the CLI (owner writes share files) and by ``sharecast.net`` (uploads, share images),
so it imports neither.  Everything is little-endian.  Layout of one encoding::

    header   48-byte fixed part + typed key/value parameter block + zero pad to 8 bytes
    payload  packed share values | zero pad to 4 bytes (float32 opacity only) | opacity
    trailer  16-byte BLAKE2b-128 digest of header + payload

Header (field table in ``_header``): magic ``b"SHCAST"``, version (u16, = 1), kind
(volume/image), the scheme's code, share index x, k, n, channels, bit width, value
encoding (packed uint / IEEE float), opacity encoding (none / uint8 / float32), dims, the
parameter block length, the payload length and a CRC32 of the header (so
:func:`peek_header` can trust a header before the payload arrives).  The parameter block
(TLV, ``_params``) holds ``volume_id`` (1..64 of ``[A-Za-z0-9._-]``, first alphanumeric),
``spacing``/``origin`` (volumes, x-y-z order), optional ``view_id`` and ``nonce`` (images),
the optional binding fields ``sharing_nonce`` (16 bytes, volumes and images) and
``view_hash`` (16 bytes, images),
the scheme's public parameters and any caller keys (``[a-z][a-z0-9_]*``; u64 / i64 / f64 /
str / bytes / f64 array values), so new fields can join without a format change.

The container knows no scheme.  Each scheme registers a :class:`SchemeFormat`
(:func:`register_format`; importing :mod:`sharecast.schemes` registers SR-MPVR, SR-MSSS
and SR-RSS with codes 1, 2, 3): given kind, k, n and the parameter block it builds (and so
validates, once) its own parameters and answers the :class:`ValueLayout` they imply:
channels, encoding, bit width and the largest valid value.  The header's fields must
match it.  The three schemes' layouts (DESIGN §1, "Data overhead"):

==============  ==========================================  ===========================
kind / scheme   values (C order, channels innermost)        opacity
==============  ==========================================  ===========================
volume  mpvr    3 × [0, q) at b = ceil(log2 q) (42 bits)     float32 exact (or uint8
volume  msss    3 × [0, share max] at bitlen(share max)      when every alpha is k/255)
volume  rss     1 × [0, share max] at 16 bits (3, 4, 5)
image   mpvr    3 × [0, q) at b bits                         uint8 round(A·255), or none
image   msss    3 × IEEE float32 or float64 (raw bits)       (sent by one datacenter)
image   rss     1 × round(C_p·10^g) at bitlen(65535·10^g)
==============  ==========================================  ===========================

Bit packing is LSB-first (see :func:`pack_bits`): value i occupies stream bits
[i·b, (i+1)·b), stream bit s is bit s mod 8 of byte s // 8, the last byte's unused bits are
zero.  Values that do not fit the width or the scheme's bound (q − 1, 65535·10^g) are
refused on encode and on decode, never truncated.  Volume values of at most 16 bits
decode as uint16, others as int64 (floats as float32/float64).

Integrity: the CRC32 and BLAKE2b-128 digests detect transport corruption and truncation.
They are **not authentication** — anyone can recompute them; authenticity comes from the
transport (TLS, bearer tokens) or the robust decoding of DESIGN §1.  Decoders validate
every size field against the buffer before allocating, and raise only the
:class:`WireFormatError` family on bad input.

Public API: :func:`encode_share_volume`, :func:`encode_share_image`,
:func:`decode_share_volume`, :func:`decode_share_image` (→ :class:`ShareVolumeFile`,
:class:`ShareImageFile`), :func:`read_file`, :func:`write_file`, :func:`peek_header` and
:func:`encoded_size`; the header :class:`WireHeader` with :class:`Kind`,
:class:`ValueEncoding`, :class:`Opacity`, :data:`VERSION` and :data:`MAX_HEADER_SIZE`; the
scheme hook :class:`SchemeFormat`, :class:`ValueLayout`, :func:`register_format`; and the
error tree :class:`WireFormatError`, :class:`BadMagic`, :class:`UnsupportedVersion`,
:class:`Truncated`, :class:`ChecksumMismatch`, :class:`BadParameter`, :class:`TooLarge`.
"""

from ._codec import (
    ShareImageFile,
    ShareVolumeFile,
    decode_share_image,
    decode_share_volume,
    encode_share_image,
    encode_share_volume,
)
from ._errors import (
    BadMagic,
    BadParameter,
    ChecksumMismatch,
    TooLarge,
    Truncated,
    UnsupportedVersion,
    WireFormatError,
)
from ._formats import Kind, SchemeFormat, ValueEncoding, ValueLayout, register_format
from ._header import MAX_HEADER_SIZE, VERSION, Opacity, WireHeader
from ._io import encoded_size, peek_header, read_file, write_file

__all__ = [
    "MAX_HEADER_SIZE",
    "VERSION",
    "BadMagic",
    "BadParameter",
    "ChecksumMismatch",
    "Kind",
    "Opacity",
    "SchemeFormat",
    "ShareImageFile",
    "ShareVolumeFile",
    "TooLarge",
    "Truncated",
    "UnsupportedVersion",
    "ValueEncoding",
    "ValueLayout",
    "WireFormatError",
    "WireHeader",
    "decode_share_image",
    "decode_share_volume",
    "encode_share_image",
    "encode_share_volume",
    "encoded_size",
    "peek_header",
    "read_file",
    "register_format",
    "write_file",
]
