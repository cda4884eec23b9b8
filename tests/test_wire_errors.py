"""Every error path of sharecast.wire: truncation, corruption, bad fields, hostile headers."""

from __future__ import annotations

import hashlib
import struct
import tracemalloc
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sharecast.schemes  # noqa: F401  (registers the schemes' wire formats)
from sharecast import wire
from sharecast.wire import (
    BadMagic,
    BadParameter,
    ChecksumMismatch,
    TooLarge,
    Truncated,
    UnsupportedVersion,
    WireFormatError,
)
from sharecast.wire._bits import pack_bits
from sharecast.wire._codec import decode_share

Q = 2560000000013
MPVR = {"q": Q, "d": 4, "f": 6}
rng = np.random.default_rng(7)


def reseal(buf: bytes | bytearray) -> bytes:
    """Recompute the header CRC32 and the BLAKE2b-128 trailer after an edit (spec, §header)."""
    buf = bytearray(buf)
    plen = struct.unpack_from("<H", buf, 34)[0]
    hsize = 48 + plen + (-(48 + plen)) % 8
    struct.pack_into("<I", buf, 44, zlib.crc32(bytes(buf[:44]) + bytes(buf[48:hsize])))
    buf[-16:] = hashlib.blake2b(bytes(buf[:-16]), digest_size=16).digest()
    return bytes(buf)


def tlv(key: str, typ: int, raw: bytes) -> bytes:
    """An independent writer of one parameter entry: key_len, key, type, value_len, value."""
    return bytes([len(key)]) + key.encode() + struct.pack("<BH", typ, len(raw)) + raw


def forge(
    dims,
    *,
    kind=1,
    scheme=1,
    x=1,
    k=2,
    n=2,
    channels=3,
    width=42,
    venc=1,
    oenc=2,
    flags=0,
    block=None,
    payload_len=None,
    version=1,
) -> bytes:
    """A hand-made header (no payload) with a correct CRC."""
    if block is None:
        block = tlv("d", 1, struct.pack("<Q", 4)) + tlv("f", 1, struct.pack("<Q", 6))
        block += tlv("origin", 6, struct.pack("<3d", 0, 0, 0)) + tlv("q", 1, struct.pack("<Q", Q))
        block += tlv("spacing", 6, struct.pack("<3d", 1, 1, 1)) + tlv("volume_id", 4, b"big")
    count = int(np.prod(dims, dtype=object))
    if payload_len is None:
        vals = (count * channels * width + 7) // 8
        payload_len = vals + (-vals) % 4 + 4 * count
    fixed = struct.pack(
        "<6sHBBHHHBBBBH3IHQ",
        b"SHCAST",
        version,
        kind,
        scheme,
        x,
        k,
        n,
        channels,
        width,
        venc,
        oenc,
        flags,
        *dims,
        len(block),
        payload_len,
    )
    rest = block + bytes(-(48 + len(block)) % 8)
    return fixed + struct.pack("<I", zlib.crc32(fixed + rest)) + rest


def small_image(opacity=True) -> bytes:
    shares = rng.integers(0, Q, (2, 3, 3), dtype=np.int64)
    return wire.encode_share_image(
        shares,
        scheme="mpvr",
        x=1,
        k=3,
        n=5,
        volume_id="vol1",
        params=MPVR,
        opacity=rng.random((2, 3)) if opacity else None,
    )


def small_volume(**kw) -> bytes:
    shares = rng.integers(0, Q, (2, 2, 3, 3), dtype=np.int64)
    return wire.encode_share_volume(
        shares,
        rng.random((2, 2, 3), dtype=np.float32),
        scheme="mpvr",
        x=2,
        k=3,
        n=5,
        volume_id="vol1",
        params=MPVR,
        **kw,
    )


def test_forged_header_matches_encoder():
    """The hand-written layout (struct table + TLV) is exactly what the encoder writes."""
    buf = small_volume(spacing=(1.0, 1.0, 1.0))
    block = tlv("d", 1, struct.pack("<Q", 4)) + tlv("f", 1, struct.pack("<Q", 6))
    block += tlv("origin", 6, bytes(24)) + tlv("q", 1, struct.pack("<Q", Q))
    block += tlv("spacing", 6, struct.pack("<3d", 1, 1, 1)) + tlv("volume_id", 4, b"vol1")
    mine = forge((2, 2, 3), x=2, k=3, n=5, block=block)
    assert buf[: len(mine)] == mine


@pytest.mark.parametrize("make", [small_image, small_volume])
def test_truncated_at_every_offset(make):
    buf = make()
    for cut in range(len(buf)):
        with pytest.raises(Truncated):
            decode_share(buf[:cut])
    h = wire.peek_header(buf)
    with pytest.raises(Truncated, match=f"needs {len(buf)} bytes, found {len(buf) - 1}"):
        decode_share(buf[:-1])
    with pytest.raises(Truncated, match=f"needs {h.header_size} bytes"):
        wire.peek_header(buf[: h.header_size - 1])


@pytest.mark.parametrize("bit", [0x01, 0x80])
def test_flipped_byte_anywhere_is_detected(bit):
    buf = small_image()
    for i in range(len(buf)):
        bad = bytearray(buf)
        bad[i] ^= bit
        want = BadMagic if i < 6 else UnsupportedVersion if i < 8 else ChecksumMismatch
        if i in (34, 35):  # parameter block length: past the buffer or over the 4096 limit
            want = (ChecksumMismatch, Truncated, BadParameter)
        with pytest.raises(want):
            decode_share(bytes(bad))
    bad = bytearray(buf)
    bad[-40] ^= 1  # in the payload: the header is fine, the trailer is not
    assert wire.peek_header(bytes(bad)).total_size == len(buf)
    with pytest.raises(ChecksumMismatch, match="BLAKE2b-128 mismatch"):
        decode_share(bytes(bad))
    assert decode_share(bytes(bad), verify=False).shares.shape == (2, 3, 3)


def test_bad_magic_and_future_version():
    buf = small_image()
    with pytest.raises(BadMagic, match=r"expected magic b'SHCAST', found b'PNG\\r\\n\\x1a'"):
        decode_share(b"PNG\r\n\x1a" + buf[6:])
    with pytest.raises(BadMagic):
        wire.peek_header(b"SHX")
    with pytest.raises(Truncated):
        wire.peek_header(b"SHC")
    for v in (0, 3, 65535):
        future = reseal(buf[:6] + struct.pack("<H", v) + buf[8:])
        with pytest.raises(
            UnsupportedVersion, match=rf"reads wire format versions \[1, 2\], found version {v}"
        ):
            decode_share(future)
    # version 2 (sparse bricks) exists, but only for share volumes
    with pytest.raises(BadParameter, match="share volume"):
        decode_share(reseal(buf[:6] + struct.pack("<H", 2) + buf[8:]))
    with pytest.raises(UnsupportedVersion):
        wire.peek_header(forge((1, 1, 1), version=3)[:10])  # before the fixed part is complete


def test_value_over_width_or_bound_refused_on_encode():
    shares = np.zeros((1, 1, 2, 3), dtype=np.int64)
    alpha = np.zeros((1, 1, 2), dtype=np.float32)
    kw = dict(scheme="mpvr", x=1, k=2, n=3, volume_id="v", params=MPVR)
    for bad, msg in ((Q, "q - 1"), (2**42, "q - 1"), (-1, "value -1")):
        shares[0, 0, 1, 2] = bad
        with pytest.raises(BadParameter, match=msg):
            wire.encode_share_volume(shares, alpha, **kw)
    rss = np.array([[[0, 65536]]], dtype=np.int64)
    with pytest.raises(BadParameter, match="value 65536 at flat index 1"):
        wire.encode_share_volume(rss, alpha, scheme="rss", x=1, k=4, n=5, volume_id="v")
    msss = np.full((1, 1, 2, 3), 1000, dtype=np.int64)
    with pytest.raises(BadParameter, match="value 1000 .* 9-bit"):
        wire.encode_share_volume(
            msss, alpha, scheme="msss", x=1, k=3, n=5, volume_id="v", bit_width=9
        )
    with pytest.raises(BadParameter, match="bit width must be 42"):
        wire.encode_share_volume(shares * 0, alpha, bit_width=40, **kw)


def test_value_over_bound_refused_on_decode():
    buf = bytearray(small_image(opacity=False))
    h = wire.peek_header(bytes(buf))
    vals = np.zeros(18, dtype=np.uint64)
    vals[5] = Q
    buf[h.header_size : h.header_size + h.values_size] = pack_bits(vals, 42)
    with pytest.raises(BadParameter, match=f"value {Q} at index 5 .*q - 1"):
        decode_share(reseal(buf))
    buf[-17] |= 0x80  # padding bit of the last packed byte (18 * 42 = 756 bits)
    with pytest.raises(BadParameter, match="padding bits"):
        decode_share(reseal(buf))


@pytest.mark.parametrize(
    "bad_id", ["", "a/b", "..", ".hidden", "-rf", "x" * 65, "é", "a b", "ok\n", 7]
)
def test_bad_volume_and_view_ids(bad_id):
    with pytest.raises(BadParameter, match="volume id"):
        small_volume_with_id(bad_id)
    with pytest.raises(BadParameter, match="view id"):
        wire.encode_share_image(
            np.zeros((1, 1, 3), dtype=np.int64),
            scheme="mpvr",
            x=1,
            k=2,
            n=2,
            volume_id="ok",
            view_id=bad_id,
            params=MPVR,
        )


def small_volume_with_id(vid):
    return wire.encode_share_volume(
        np.zeros((1, 1, 1), dtype=np.uint16),
        np.zeros((1, 1, 1), dtype=np.float32),
        scheme="rss",
        x=1,
        k=4,
        n=5,
        volume_id=vid,
    )


def test_forged_bad_volume_id_refused_on_decode():
    ok = small_volume_with_id("x" * 64)
    assert wire.decode_share_volume(ok).volume_id == "x" * 64
    evil = ok.replace(b"x" * 64, b"../" + b"x" * 61)
    with pytest.raises(BadParameter, match="volume id must be"):
        decode_share(reseal(evil))


def test_oversized_shape_claim_in_short_buffer_allocates_nothing():
    head = forge((65535, 65535, 65535))
    h = wire.peek_header(head)
    assert h.total_size > 5 * 10**15
    tracemalloc.start()
    try:
        with pytest.raises(Truncated, match=f"needs {h.total_size} bytes, found {len(head) + 9}"):
            decode_share(head + bytes(9))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20
    with pytest.raises(TooLarge):
        decode_share(head, max_total_size=10**9)
    # dims whose payload cannot even be expressed in the u64 length field
    with pytest.raises(BadParameter, match="payload length field says 1 bytes"):
        wire.peek_header(forge((2**32 - 1,) * 3, payload_len=1))


@pytest.mark.parametrize(
    "field, value, msg",
    [
        ("x", 0, "1 <= x <= n"),
        ("k", 9, "k <= n"),
        ("n", 0, "k <= n"),
        ("kind", 7, "unknown kind code 7"),
        ("scheme", 0, "unknown scheme code 0"),
        ("venc", 2, "expected value encoding uint"),
        ("oenc", 0, "opacity must be one of"),
        ("oenc", 9, "unknown opacity encoding code 9"),
        ("flags", 1, "flags must be 0"),
        ("channels", 1, "expected 3 channels"),
        ("width", 41, "bit width must be 42"),
        ("width", 0, "1..63 bits"),
    ],
)
def test_inconsistent_header_fields(field, value, msg):
    args = dict(x=1, k=2, n=2)
    args[field] = value
    with pytest.raises(BadParameter, match=msg):
        wire.peek_header(forge((2, 2, 2), **args))


def test_bad_parameter_blocks():
    q = tlv("q", 1, struct.pack("<Q", Q))
    origin = tlv("origin", 6, bytes(24))
    spacing = tlv("spacing", 6, struct.pack("<3d", 1, 1, 1))
    geo = origin + spacing
    vid = tlv("volume_id", 4, b"v")
    d, f = tlv("d", 1, struct.pack("<Q", 4)), tlv("f", 1, struct.pack("<Q", 6))
    cases = [
        (geo + vid, "needs parameter 'q'"),
        (q + q + geo + vid, "'q' appears twice"),
        (geo + vid + tlv("q", 9, bytes(8)), "unknown value type 9"),
        (geo + vid + tlv("q", 1, bytes(4)), "needs 8 bytes, found 4"),
        (geo + vid + d + f + tlv("q", 3, struct.pack("<d", 1.5)), "'q' must be int"),
        (geo + vid + tlv("Q", 1, bytes(8)), "invalid name"),
        (geo + vid + q + b"\x05ab", "overrun"),
        (geo + vid + q + f + tlv("d", 1, struct.pack("<Q", 2**64 - 1)), "need 1 <= d <= 9"),
        (geo + vid + d + f + tlv("q", 1, struct.pack("<Q", 2**63)), "prime below 2\\^62"),
        (geo + vid + d + f + tlv("q", 2, struct.pack("<q", -5)), "q = -5 must exceed"),
        (geo + vid + q + f, "needs parameter 'd'"),
        (tlv("origin", 6, bytes(16)) + q + vid + spacing, "origin must be three numbers"),
        (origin + tlv("spacing", 6, struct.pack("<3d", 1, 0, 1)) + q + vid, "three positive"),
        (geo + q + tlv("volume_id", 4, b"v\xff"), "not printable ASCII"),
        (geo + q + tlv("volume_id", 5, b"v"), "'volume_id' must be str"),
        (geo + q + vid + tlv("f", 3, struct.pack("<d", float("nan"))), "finite"),
        (geo + q + vid + tlv("nonce", 5, bytes(65)), "nonce must be at most 64"),
    ]
    for block, msg in cases:
        with pytest.raises(BadParameter, match=msg):
            wire.peek_header(forge((1, 1, 1), block=block))
    with pytest.raises(BadParameter, match="<= 4096"):
        wire.peek_header(forge((1, 1, 1), block=bytes(5000)))


def test_bad_payload_contents_after_reseal():
    buf = bytearray(small_volume())
    h = wire.peek_header(bytes(buf))
    at = h.header_size + h.opacity_offset
    for val in (float("nan"), 1.5, -0.25):
        bad = bytearray(buf)
        struct.pack_into("<f", bad, at + 4, val)
        with pytest.raises(BadParameter, match="alpha must be finite and in \\[0, 1\\]"):
            decode_share(reseal(bad))
    assert h.opacity_offset > h.values_size  # 36 * 42 bits = 189 bytes, padded to 192
    bad = bytearray(buf)
    bad[h.header_size + h.values_size] = 1
    with pytest.raises(BadParameter, match="alignment padding"):
        decode_share(reseal(bad))
    msss = bytearray(
        wire.encode_share_image(
            np.ones((1, 2, 3), np.float32),
            scheme="msss",
            x=1,
            k=3,
            n=5,
            volume_id="v",
            params={"precision": 32},
        )
    )
    struct.pack_into("<f", msss, wire.peek_header(bytes(msss)).header_size, float("inf"))
    with pytest.raises(BadParameter, match="finite"):
        decode_share(reseal(msss))


def test_encoder_argument_errors():
    sh, al = np.zeros((1, 2, 2, 3), np.int64), np.zeros((1, 2, 2), np.float32)
    kw = dict(scheme="mpvr", x=1, k=2, n=3, volume_id="v", params=MPVR)
    cases = [
        (dict(scheme="shamir"), "scheme must be one of"),
        (dict(params={**MPVR, "volume_id": "x"}), "reserved"),
        (dict(params={**MPVR, "flag": True}), "booleans"),
        (dict(params={"q": Q, "d": 6, "f": 6}), "must exceed the largest reconstructed colour"),
        (dict(params={}), "needs parameter 'q'"),
        (dict(x=4), "1 <= x <= n"),
        (dict(x=1.0), "x must be an integer"),
        (dict(opacity="none"), "opacity must be one of"),
        (dict(spacing=(1.0, -1.0, 1.0)), "three positive"),
    ]
    for extra, msg in cases:
        with pytest.raises(BadParameter, match=msg):
            wire.encode_share_volume(sh, al, **{**kw, **extra})
    with pytest.raises(BadParameter, match="alpha must be float32"):
        wire.encode_share_volume(sh, al.astype(np.float64), **kw)
    with pytest.raises(BadParameter, match="shape \\(1, 2, 2, 3\\)"):
        wire.encode_share_volume(sh[..., :1], al, **kw)
    with pytest.raises(BadParameter, match="shares must be integers"):
        wire.encode_share_volume(sh.astype(float), al, **kw)
    with pytest.raises(BadParameter, match="needs parameter 'd'"):
        wire.encode_share_image(sh[0], **{**kw, "params": {"q": Q, "f": 6}})
    with pytest.raises(BadParameter, match="image opacity must be finite"):
        wire.encode_share_image(sh[0], **{**kw, "params": MPVR}, opacity=np.full((2, 2), 2.0))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=400))
def test_random_bytes_only_raise_wire_errors(data):
    for buf in (data, b"SHCAST\x01\x00" + data):
        try:
            decode_share(buf)
        except WireFormatError:
            pass


_VALID = [
    small_image(),
    small_volume(),
    wire.encode_share_image(np.ones((2, 2, 3)), scheme="msss", x=2, k=3, n=5, volume_id="v"),
    wire.encode_share_image(
        np.ones((2, 2), np.int64),
        scheme="rss",
        x=2,
        k=4,
        n=5,
        volume_id="v",
        params={"g": 2},
        opacity=np.ones((2, 2)),
    ),
]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(_VALID),
    st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=6),
    st.booleans(),
)
def test_resealed_mutations_only_raise_wire_errors(buf, edits, cut):
    """Edits with valid checksums reach the deep validation paths; still only WireFormatError."""
    bad = bytearray(buf)
    for pos, val in edits:
        bad[pos % len(bad)] = val
    bad = reseal(bad)
    if cut:
        bad = bad[: edits[0][0] % len(bad)]
    try:
        decode_share(bad)
    except WireFormatError:
        pass
