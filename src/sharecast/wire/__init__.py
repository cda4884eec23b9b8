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

Sparse share volumes (version 2, ``_stream`` / ``_brickrec``; issue 12): a share volume
cut into bricks of B³ voxels (B a power of two, default 64, edge bricks at their true
size), of which only the *present* bricks are stored.  Which bricks are present is public
(it follows from the opacity: ``sharecast.volume.bricks.BrickGrid.occupancy``)::

    header   the 48-byte fixed part with version = 2 (payload_len = the records' bytes,
             header_crc over the whole header), an 8-byte extension (brick size u32,
             present bricks u32), the parameter block as in version 1, zero pad to 8,
             the occupancy bitmap (ceil(nbricks / 8) bytes: brick f in C order present
             iff bit f mod 8 of byte f // 8 is set, unused bits zero), zero pad to 8
    records  one per present brick, in C order: its values packed at the bit width
             (ceil(m·C·b / 8) bytes, m = its voxels), its m uint8 opacities (none for a
             volume without opacity: X-ray), a 16-byte BLAKE2b-128 digest of
             u64le(brick number) ‖ values ‖ opacity (person b"sharecast-brick")
    trailer  BLAKE2b-128 (person b"sharecast-v2") of the header bytes and every record
             digest in order

Version-2 volumes carry opacity as ``uint8`` (A = u8 / 255, what every renderer then
uses) or ``none``.  Version-1 (dense) files still decode, and read as "every brick
present".  :func:`decode_share_volume` and :func:`read_file` decode either version into
whole arrays (absent bricks: colour 0, opacity 0, which render identically, see
``sharecast.volume.bricks``).  Streaming API::

    with ShareVolumeWriter(path_or_writable, scheme=..., x=..., k=..., n=...,
                           shape=(nz, ny, nx), volume_id=..., params=...,
                           spacing=..., origin=..., sharing_nonce=...,
                           opacity="uint8", brick_size=64,
                           occupancy=occ_or_None) as w:
        w.write_brick((bz, by, bx), values_bzbybxC, alpha_u8_bzbybx)   # C order
        # or: enc = w.encode_brick(...) in a worker thread (an EncodedBrick), then
        #     w.write_encoded(enc) in order
    header = w.header            # final (occupancy=None: the bricks written; seekable)

    with open_share_volume(path) as r:          # ShareVolumeReader; header only so far
        r.header.sparse, r.brick_size, r.occupancy, r.header.present
        for b in r.iter_bricks():               # ShareBrick, lazily, each verified
            b.index, b.flat, b.origin, b.slices, b.values, b.alpha_u8, b.alpha
        r.read_brick((bz, by, bx))              # random access; None when absent

    dec = ShareVolumeDecoder(max_total_size=cap)  # an HTTP body in pieces
    for chunk in body:
        for b in dec.feed(chunk):               # bricks completed by this chunk
            store(b)                            # dec.header is known by now
    dec.finish()                                # Truncated unless the trailer came and matched

plus :func:`encode_sparse_share_volume` (whole arrays → bytes), :func:`sparse_header`
(the header a writer would write, and its bytes), :data:`SPARSE_VERSION` (= 2),
:data:`DEFAULT_BRICK` (= 64), :data:`SYNC_EVERY` (a writer to a path hands its bytes to
the disk in the background every this many) and :data:`MAX_SPARSE_HEADER_SIZE` (the
largest version-2 header: its bitmap is at most 1 MiB).  :class:`WireHeader` gains
``brick_size`` (0 = dense), ``occupancy`` (the bitmap bytes), ``sparse``,
``brick_counts``, ``nbricks``, ``present``, ``occupancy_array()``, ``present_flats()``,
``brick_voxels()``, ``brick_record_sizes()``; ``total_size`` and ``payload_size`` hold
for both versions.

Public API: :func:`encode_share_volume`, :func:`encode_share_image`,
:func:`decode_share_volume`, :func:`decode_share_image` (→ :class:`ShareVolumeFile`,
:class:`ShareImageFile`), :func:`read_file`, :func:`write_file`, :func:`peek_header` and
:func:`encoded_size`; the header :class:`WireHeader` with :class:`Kind`,
:class:`ValueEncoding`, :class:`Opacity`, :data:`VERSION` and :data:`MAX_HEADER_SIZE`; the
scheme hook :class:`SchemeFormat`, :class:`ValueLayout`, :func:`register_format`; and the
error tree :class:`WireFormatError`, :class:`BadMagic`, :class:`UnsupportedVersion`,
:class:`Truncated`, :class:`ChecksumMismatch`, :class:`BadParameter`, :class:`TooLarge`.
"""

from ._brickrec import ShareBrick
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
from ._header import (
    MAX_HEADER_SIZE,
    MAX_SPARSE_HEADER_SIZE,
    SPARSE_VERSION,
    VERSION,
    Opacity,
    WireHeader,
)
from ._io import encoded_size, peek_header, read_file, write_file
from ._stream import (
    DEFAULT_BRICK,
    SYNC_EVERY,
    EncodedBrick,
    ShareVolumeDecoder,
    ShareVolumeReader,
    ShareVolumeWriter,
    encode_sparse_share_volume,
    open_share_volume,
    sparse_header,
)

__all__ = [
    "DEFAULT_BRICK",
    "MAX_HEADER_SIZE",
    "MAX_SPARSE_HEADER_SIZE",
    "SPARSE_VERSION",
    "SYNC_EVERY",
    "EncodedBrick",
    "ShareBrick",
    "ShareVolumeDecoder",
    "ShareVolumeReader",
    "ShareVolumeWriter",
    "encode_sparse_share_volume",
    "open_share_volume",
    "sparse_header",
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
