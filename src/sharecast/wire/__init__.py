"""sharecast.wire — the one versioned binary format for share volumes and share images.

Used by the CLI (owner writes share files) and by ``sharecast.net`` (uploads, share images),
so it imports neither.  Everything is little-endian.  Layout of one encoding::

    header   48-byte fixed part + typed key/value parameter block + zero pad to 8 bytes
    payload  packed share values | zero pad to 4 bytes (float32 opacity only) | opacity
    trailer  16-byte BLAKE2b-128 digest of header + payload

Header (field table in ``_header``): magic ``b"SHCAST"``, version (u16, = 1), kind
(volume/image), scheme (mpvr/msss/rss), share index x, k, n, channels, bit width, value
encoding (packed uint / IEEE float), opacity encoding (none / uint8 / float32), dims, the
parameter block length, the payload length and a CRC32 of the header (so
:func:`peek_header` can trust a header before the payload arrives).  The parameter block
(TLV, ``_params``) holds ``volume_id`` (1..64 of ``[A-Za-z0-9._-]``, first alphanumeric),
``spacing``/``origin`` (volumes, x-y-z order), optional ``view_id`` and ``nonce`` (images),
and the public scheme parameters: ``q`` (SR-MPVR), ``d``, ``f`` (SR-MPVR images), ``g``
(SR-RSS images), ``coef_min``/``coef_max``, ``share_max`` (SR-RSS, default 65535) and any
caller keys (``[a-z][a-z0-9_]*``; u64 / i64 / f64 / str / bytes / f64 array values).

What each kind carries (DESIGN §1, "Data overhead"):

==============  ==========================================  ===========================
kind / scheme   values (C order, channels innermost)        opacity
==============  ==========================================  ===========================
volume  mpvr    3 × [0, q) at b = ceil(log2 q) (42 bits)     float32 exact (or uint8
volume  msss    3 × non-negative ints at bitlen(max)         when every alpha is k/255)
volume  rss     1 × [0, 65535] at 16 bits
image   mpvr    3 × [0, q) at b bits                         uint8 round(A·255), or none
image   msss    3 × IEEE float32 or float64 (raw bits)       (sent by one datacenter)
image   rss     1 × round(C_p·10^g) at bitlen(65535·10^g)
==============  ==========================================  ===========================

Bit packing is LSB-first (see :func:`pack_bits`): value i occupies stream bits
[i·b, (i+1)·b), stream bit s is bit s mod 8 of byte s // 8, the last byte's unused bits are
zero.  Values that do not fit the width or the scheme's bound (q − 1, 65535·10^g) are
refused on encode and on decode, never truncated.

Integrity: the CRC32 and BLAKE2b-128 digests detect transport corruption and truncation.
They are **not authentication** — anyone can recompute them; authenticity comes from the
transport (TLS, bearer tokens) or the robust decoding of DESIGN §1.  Decoders validate
every size field against the buffer before allocating, and raise only the
:class:`WireFormatError` family on bad input.
"""

from ._bits import pack_bits, packed_nbytes, unpack_bits
from ._codec import (
    ShareImageFile,
    ShareVolumeFile,
    decode_share,
    decode_share_image,
    decode_share_volume,
    default_bit_width,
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
from ._header import (
    DIGEST_SIZE,
    FIXED_SIZE,
    MAGIC,
    MAX_HEADER_SIZE,
    VERSION,
    Kind,
    Opacity,
    Scheme,
    ValueEncoding,
    WireHeader,
)
from ._io import (
    encoded_size,
    payload_size,
    peek_header,
    plan_header,
    read_file,
    write_file,
    write_share_image,
    write_share_volume,
)

__all__ = [
    "BadMagic",
    "BadParameter",
    "ChecksumMismatch",
    "DIGEST_SIZE",
    "FIXED_SIZE",
    "Kind",
    "MAGIC",
    "MAX_HEADER_SIZE",
    "Opacity",
    "Scheme",
    "ShareImageFile",
    "ShareVolumeFile",
    "TooLarge",
    "Truncated",
    "UnsupportedVersion",
    "VERSION",
    "ValueEncoding",
    "WireFormatError",
    "WireHeader",
    "decode_share",
    "decode_share_image",
    "decode_share_volume",
    "default_bit_width",
    "encode_share_image",
    "encode_share_volume",
    "encoded_size",
    "pack_bits",
    "packed_nbytes",
    "payload_size",
    "peek_header",
    "plan_header",
    "read_file",
    "unpack_bits",
    "write_file",
    "write_share_image",
    "write_share_volume",
]
