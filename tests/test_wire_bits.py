"""LSB-first bit packing against a slow pure-Python reference (ints -> bit string -> bytes)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from sharecast.wire import BadParameter, Truncated
from sharecast.wire._bits import pack_bits, packed_nbytes, unpack_bits


def ref_pack(values: list[int], width: int) -> bytes:
    """Reference packer: each value's bits LSB first, concatenated, cut into bytes LSB first."""
    bits = "".join("".join("1" if (v >> j) & 1 else "0" for j in range(width)) for v in values)
    bits += "0" * (-len(bits) % 8)
    return bytes(int(bits[i : i + 8][::-1], 2) for i in range(0, len(bits), 8))


def ref_unpack(buf: bytes, width: int, count: int) -> list[int]:
    bits = "".join("".join("1" if (b >> j) & 1 else "0" for j in range(8)) for b in buf)
    return [int(bits[i * width : (i + 1) * width][::-1], 2) for i in range(count)]


def test_reference_known_answers():
    """Hand-computed: [1, 2, 3] at 2 bits puts bits 0, 3, 4, 5 -> 1 + 8 + 16 + 32 = 0x39."""
    assert ref_pack([1, 2, 3], 2) == b"\x39"
    assert pack_bits(np.array([1, 2, 3]), 2) == b"\x39"
    assert pack_bits(np.array([0x1234]), 16) == b"\x34\x12"  # little-endian at byte widths
    # 42 ones then 42 zeros: 5 bytes 0xFF, then bits 40, 41 -> 0x03, then 5 zero bytes.
    assert pack_bits(np.array([2**42 - 1, 0]), 42) == b"\xff" * 5 + b"\x03" + b"\x00" * 5
    assert pack_bits(np.array([1]), 1) == b"\x01"
    assert pack_bits(np.array([1, 0, 1, 1, 0, 0, 0, 0, 1]), 1) == b"\x0d\x01"


@pytest.mark.parametrize("width", range(1, 65))
def test_round_trip_every_width(width):
    rng = np.random.default_rng(width)
    top = 2**width - 1
    for count in (0, 1, 3, 8, 13, 67):
        rand = [int(v) for v in rng.integers(0, 2**62, count, dtype=np.uint64)]
        vals = [(v * 7 + 12345) & top for v in rand]
        if count >= 3:
            vals[0], vals[1], vals[-1] = 0, top, top  # edge values
        arr = np.array(vals, dtype=np.uint64)
        packed = pack_bits(arr, width)
        assert packed == ref_pack(vals, width)
        assert len(packed) == packed_nbytes(count, width) == -(-count * width // 8)
        out = unpack_bits(packed, width, count)
        assert out.dtype == np.uint64
        assert out.tolist() == vals == ref_unpack(packed, width, count)


def test_input_dtypes_give_the_same_bytes():
    vals = [0, 1, 200, 255]
    want = ref_pack(vals, 8)
    for dt in (np.uint8, np.uint16, np.int16, np.int32, np.int64, np.uint64, ">i8"):
        assert pack_bits(np.array(vals, dtype=dt), 8) == want
    want13 = ref_pack(vals, 13)
    for dt in (np.uint8, np.int32, np.int64, np.uint64):
        assert pack_bits(np.array(vals, dtype=dt).reshape(2, 2), 13) == want13


@pytest.mark.parametrize("width", [1, 7, 8, 16, 23, 42, 63])
def test_value_over_width_refused(width):
    vals = np.array([0, 2**width], dtype=np.uint64)
    with pytest.raises(BadParameter, match=f"value {2**width} at flat index 1"):
        pack_bits(vals, width)
    with pytest.raises(BadParameter, match="value -1"):
        pack_bits(np.array([1, -1], dtype=np.int64), width)


def test_negative_refused_at_64_bits():
    with pytest.raises(BadParameter, match="value -5 at flat index 2"):
        pack_bits(np.array([0, 1, -5], dtype=np.int64), 64)
    assert pack_bits(np.array([2**64 - 1], dtype=np.uint64), 64) == b"\xff" * 8


def test_bad_width_and_dtype():
    for w in (0, 65, -1, 2.0, True):
        with pytest.raises(BadParameter, match="bit width"):
            pack_bits(np.array([1]), w)
    with pytest.raises(BadParameter, match="integer array"):
        pack_bits(np.array([1.0]), 8)


def test_unpack_refuses_nonzero_padding():
    for width, count in ((3, 5), (42, 3), (60, 1), (63, 3)):  # 60: padding inside a full word
        packed = bytearray(pack_bits(np.zeros(count, dtype=np.uint64), width))
        packed[-1] |= 0x80
        with pytest.raises(BadParameter, match="padding bits"):
            unpack_bits(bytes(packed), width, count)


def test_unpack_short_buffer_before_allocating():
    tracemalloc.start()
    try:
        with pytest.raises(Truncated, match="need 5250000000000000 bytes, found 4") as e:
            unpack_bits(b"\x00" * 4, 42, 10**15)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert e.value.needed == 5250000000000000 and e.value.found == 4
    assert peak < 1 << 20


def test_unpack_from_readonly_unaligned_and_longer_buffers():
    vals = list(range(0, 3000, 7))
    packed = pack_bits(np.array(vals), 12)
    shifted = memoryview(b"\x00" + packed + b"\xaa\xbb")[1:]  # unaligned, trailing bytes ignored
    assert unpack_bits(shifted, 12, len(vals)).tolist() == vals
    assert unpack_bits(bytearray(packed), 12, len(vals)).tolist() == vals
