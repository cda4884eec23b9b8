"""Round trips, exact sizes and the bits-per-pixel accounting of sharecast.wire."""

from __future__ import annotations

import io
import math
import struct

import numpy as np
import pytest

import sharecast.schemes  # noqa: F401  (registers the schemes' wire formats)
from sharecast import wire
from sharecast.wire import BadParameter, Truncated
from sharecast.wire._codec import decode_share
from sharecast.wire._header import FIXED_SIZE
from sharecast.wire._io import payload_size, plan_header, write_share_image, write_share_volume

Q = 2560000000013  # a prime above 2.55e12 (DESIGN §1 errata), ceil(log2 q) = 42
MPVR = {"q": Q, "d": 4, "f": 6}
rng = np.random.default_rng(20240611)


def mpvr_volume(shape=(3, 4, 5)):
    shares = rng.integers(0, Q, (*shape, 3), dtype=np.int64)
    shares.reshape(-1)[:2] = (0, Q - 1)
    alpha = rng.random(shape, dtype=np.float32)
    alpha.reshape(-1)[:3] = (0.0, 1.0, np.float32(1e-30))
    return shares, alpha


def vol_kw(scheme="mpvr", **kw):
    base = dict(
        scheme=scheme,
        x=2,
        k=3,
        n=5,
        volume_id="CT.head_01-a",
        spacing=(0.5, 0.625, 1.25),
        origin=(-10.0, 0.0, 3.5),
    )
    if scheme == "mpvr":
        base["params"] = dict(MPVR)
    return {**base, **kw}


def img_kw(scheme="mpvr", **kw):
    base = dict(
        scheme=scheme,
        x=4,
        k=3,
        n=5,
        volume_id="CT.head_01-a",
        view_id="az30-el10",
        nonce=b"\x00\x01nonce",
    )
    base["params"] = {"mpvr": dict(MPVR), "rss": {"g": 2}, "msss": {}}[scheme]
    return {**base, **kw}


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def test_mpvr_volume_round_trip():
    shares, alpha = mpvr_volume()
    buf = wire.encode_share_volume(shares, alpha, **vol_kw(params={**MPVR, "tag": "x1"}))
    out = wire.decode_share_volume(buf)
    assert out.shares.dtype == np.int64 and np.array_equal(out.shares, shares)
    assert out.alpha.dtype == np.float32 and same_bits(out.alpha, alpha)  # opacity exact
    assert (out.scheme, out.x, out.k, out.n) == ("mpvr", 2, 3, 5)
    assert out.spacing == (0.5, 0.625, 1.25) and out.origin == (-10.0, 0.0, 3.5)
    assert out.params == {**MPVR, "tag": "x1"} and out.volume_id == "CT.head_01-a"
    assert out.header.bit_width == 42 and out.shape == (3, 4, 5)
    assert len(buf) == wire.encoded_size(
        "volume", "mpvr", (3, 4, 5), volume_id="CT.head_01-a", params={**MPVR, "tag": "x1"}
    )
    h = out.header
    assert h.header_size % 8 == 0 and (h.header_size + h.opacity_offset) % 4 == 0
    assert h.values_size == math.ceil(3 * 42 * 60 / 8) and h.payload_size == h.opacity_offset + 240


def test_msss_volume_round_trip_and_default_width():
    shares = rng.integers(0, 255 + 30 * 10**6, (2, 3, 4, 3), dtype=np.int64)
    shares.reshape(-1)[0] = 255 + 30 * 10**6
    alpha = rng.random((2, 3, 4), dtype=np.float32)
    buf = wire.encode_share_volume(
        shares, alpha, **vol_kw("msss", params={"coef_min": 257, "coef_max": 10**6})
    )
    out = wire.decode_share_volume(buf)
    assert out.header.bit_width == (255 + 30 * 10**6).bit_length() == 25
    assert np.array_equal(out.shares, shares) and same_bits(out.alpha, alpha)
    assert out.params == {"coef_min": 257, "coef_max": 10**6}
    # the width follows from the coefficient range: 255 + 10^6·(5 + 25) needs 25 bits
    assert len(buf) == wire.encoded_size(
        "volume", "msss", (2, 3, 4), k=3, n=5, volume_id="CT.head_01-a", params=out.params
    )
    assert len(buf) == wire.encoded_size(
        "volume", "msss", (2, 3, 4), bit_width=25, volume_id="CT.head_01-a", params=out.params
    )


@pytest.mark.parametrize("as_channel", [False, True])
def test_rss_volume_round_trip_zero_copy(as_channel):
    shares = rng.integers(0, 65536, (3, 4, 5), dtype=np.uint16)
    shares.reshape(-1)[:2] = (0, 65535)
    alpha = rng.random((3, 4, 5), dtype=np.float32)
    arg = shares[..., None] if as_channel else shares
    buf = wire.encode_share_volume(arg, alpha, **vol_kw("rss", k=4))
    out = wire.decode_share_volume(buf)
    assert out.header.bit_width == 16 and out.shares.dtype == np.uint16
    assert np.array_equal(out.shares, shares) and same_bits(out.alpha, alpha)
    assert not out.shares.flags.writeable and not out.alpha.flags.writeable  # views into buf
    own = wire.decode_share_volume(buf, copy=True)
    assert own.shares.flags.writeable and own.alpha.flags.writeable
    assert len(buf) == wire.encoded_size(
        "volume", "rss", (3, 4, 5), k=4, n=5, volume_id="CT.head_01-a"
    )
    # 16-bit shares: payload = 2 bytes + 4 bytes of float32 opacity per voxel, no padding.
    assert out.header.payload_size == 60 * 6


def test_volume_uint8_opacity_exact_or_refused():
    shares, _ = mpvr_volume()
    levels = rng.integers(0, 256, (3, 4, 5))
    alpha = levels.astype(np.float32) / np.float32(255)
    buf = wire.encode_share_volume(shares, alpha, **vol_kw(opacity="uint8"))
    out = wire.decode_share_volume(buf)
    assert out.header.opacity == "uint8" and same_bits(out.alpha, alpha)
    assert out.header.payload_size == math.ceil(3 * 42 * 60 / 8) + 60
    alpha[1, 1, 1] = np.float32(0.5)  # 127.5 / 255: not a multiple of 1/255
    with pytest.raises(BadParameter, match="flat index 26 is 0.5;"):
        wire.encode_share_volume(shares, alpha, **vol_kw(opacity="uint8"))


@pytest.mark.parametrize("with_opacity", [False, True])
def test_mpvr_image_round_trip_and_payload_formula(with_opacity):
    H, W, b = 7, 9, 42
    shares = rng.integers(0, Q, (H, W, 3), dtype=np.int64)
    shares[0, 0] = (0, Q - 1, 1)
    alpha = rng.random((H, W))
    alpha[0, :3] = (0.0, 1.0, 0.5)
    buf = wire.encode_share_image(shares, **img_kw(opacity=alpha if with_opacity else None))
    out = wire.decode_share_image(buf)
    assert np.array_equal(out.shares, shares) and out.shares.dtype == np.int64
    assert (out.view_id, out.nonce, out.x) == ("az30-el10", b"\x00\x01nonce", 4)
    assert out.params == MPVR
    want_payload = math.ceil(3 * b * H * W / 8) + (H * W if with_opacity else 0)
    assert out.header.payload_size == want_payload
    assert len(buf) == out.header.header_size + want_payload + 16
    assert len(buf) == wire.encoded_size(
        "image",
        "mpvr",
        (H, W),
        volume_id="CT.head_01-a",
        params=MPVR,
        view_id="az30-el10",
        nonce=b"\x00\x01nonce",
        opacity="uint8" if with_opacity else "none",
    )
    if with_opacity:
        assert out.opacity.dtype == np.uint8
        assert np.array_equal(out.opacity, np.rint(alpha * 255).astype(np.uint8))
        assert out.opacity[0, :3].tolist() == [0, 255, 128]  # 127.5 rounds half to even
        assert out.alpha.dtype == np.float32
    else:
        assert out.opacity is None and out.alpha is None and out.header.opacity == "none"


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_msss_image_raw_ieee_bits(dtype):
    shares = (rng.random((5, 6, 3)) * 3e4).astype(dtype)
    shares[0, 0] = (-0.0, np.finfo(dtype).smallest_subnormal, np.finfo(dtype).max)
    op = rng.integers(0, 256, (5, 6), dtype=np.uint8)
    bits = np.dtype(dtype).itemsize * 8
    buf = wire.encode_share_image(shares, **img_kw("msss", opacity=op, params={"precision": bits}))
    out = wire.decode_share_image(buf)
    assert out.header.bit_width == bits and out.shares.dtype == dtype
    assert same_bits(out.shares, shares) and np.array_equal(out.opacity, op)
    assert out.header.payload_size == 5 * 6 * 3 * bits // 8 + 30
    assert len(buf) == wire.encoded_size(
        "image",
        "msss",
        (5, 6),
        k=3,
        n=5,
        params={"precision": bits},
        volume_id="CT.head_01-a",
        view_id="az30-el10",
        nonce=b"\x00\x01nonce",
    )


def test_msss_image_precision_parameter():
    shares = rng.random((4, 4, 3)) * 100.0
    f32 = {"precision": 32}
    out = wire.decode_share_image(wire.encode_share_image(shares, **img_kw("msss", params=f32)))
    assert out.shares.dtype == np.float32 and np.array_equal(out.shares, shares.astype(np.float32))
    with pytest.raises(BadParameter, match="32 or 64"):
        wire.encode_share_image(shares, **img_kw("msss", params={"precision": 16}))
    with pytest.raises(BadParameter, match="bit width must be 32"):
        wire.encode_share_image(shares, **img_kw("msss", params=f32, bit_width=64))
    with pytest.raises(BadParameter, match="finite"):
        wire.encode_share_image(np.full((2, 2, 3), 1e300), **img_kw("msss", params=f32))


@pytest.mark.parametrize("g, width", [(2, 23), (1, 20)])
def test_rss_image_width_and_round_trip(g, width):
    """Width = ceil(log2(65535 * 10^g + 1)): 6553501 -> 23 bits, 655351 -> 20 bits."""
    assert width == math.ceil(math.log2(65535 * 10**g + 1))
    top = 65535 * 10**g
    shares = rng.integers(0, top + 1, (6, 7), dtype=np.int64)
    shares[0, :2] = (0, top)
    buf = wire.encode_share_image(shares, **img_kw("rss", params={"g": g}, k=4))
    out = wire.decode_share_image(buf)
    assert out.header.bit_width == width and out.shares.shape == (6, 7)
    assert np.array_equal(out.shares, shares)
    assert out.header.payload_size == math.ceil(width * 42 / 8)
    shares[3, 3] = top + 1  # fits the width, but no real share reaches it
    with pytest.raises(BadParameter, match=f"value {top + 1} at flat index 24.*share_max"):
        wire.encode_share_image(shares, **img_kw("rss", params={"g": g}, k=4))


def test_bits_per_pixel_accounting():
    """DESIGN §1 'Data overhead': k images + one opacity = 3bk + 8 (MPVR), 4b + 8 (RSS)."""
    H, W = 64, 48

    def payload(scheme, params, opacity):
        k = 4 if scheme == "rss" else 3
        return payload_size(
            "image", scheme, (H, W), k=k, n=5, volume_id="v", params=params, opacity=opacity
        )

    mpvr_op, mpvr_no = payload("mpvr", MPVR, "uint8"), payload("mpvr", MPVR, "none")
    assert mpvr_no == math.ceil(3 * 42 * H * W / 8) and mpvr_op == mpvr_no + H * W
    mpvr_bits = (mpvr_op + 2 * mpvr_no) * 8 / (H * W)  # (3, 5): k = 3 images
    assert mpvr_bits == 3 * 42 * 3 + 8 == 386
    assert round(mpvr_bits / 32 - 1, 2) == 11.06  # paper: about 11x
    rss_op, rss_no = payload("rss", {"g": 2}, "uint8"), payload("rss", {"g": 2}, "none")
    rss_bits = (rss_op + 3 * rss_no) * 8 / (H * W)  # (3, 4, 5): 4 images
    assert rss_bits == 4 * 23 + 8 == 100 and rss_bits / 32 - 1 == 2.125  # "about 2x"
    whole = wire.encoded_size("image", "mpvr", (H, W), volume_id="v", params=MPVR)
    hdr = plan_header("image", "mpvr", (H, W), volume_id="v", params=MPVR).header_size
    assert whole == hdr + mpvr_op + 16 and hdr <= 160


def test_files_streams_and_peek(tmp_path):
    shares, alpha = mpvr_volume((4, 5, 6))
    path = tmp_path / "share2.shc"
    n = write_share_volume(path, shares, alpha, **vol_kw())
    assert n == path.stat().st_size and [p.name for p in tmp_path.iterdir()] == ["share2.shc"]
    for mm in (False, True):
        out = wire.read_file(path, mmap=mm)
        assert isinstance(out, wire.ShareVolumeFile)
        assert np.array_equal(out.shares, shares) and same_bits(out.alpha, alpha)
    buf = path.read_bytes()
    with open(path, "rb") as f:
        f.read(3)
        f.seek(0)
        h = wire.peek_header(f)
        assert f.tell() == 0 and h.total_size == len(buf)
    h2 = wire.peek_header(buf[: h.header_size])  # only the header has arrived
    assert h2 == h
    with pytest.raises(Truncated) as e:
        wire.peek_header(buf[:FIXED_SIZE])
    assert e.value.needed == h.header_size
    with pytest.raises(wire.TooLarge, match=f"{len(buf)} bytes, the limit is 1000"):
        wire.peek_header(io.BytesIO(buf), max_total_size=1000)
    with pytest.raises(wire.TooLarge):
        wire.read_file(path, max_total_size=1000)
    img = wire.encode_share_image(shares[0], **img_kw())
    wire.write_file(tmp_path / "img.shc", img)
    assert isinstance(wire.read_file(tmp_path / "img.shc"), wire.ShareImageFile)
    (tmp_path / "short.shc").write_bytes(buf[:-1])
    with pytest.raises(Truncated, match=f"declares {len(buf)}"):
        wire.read_file(tmp_path / "short.shc")


def test_decode_from_memoryview_and_kind_checks():
    shares, alpha = mpvr_volume()
    buf = bytearray(wire.encode_share_volume(shares, alpha, **vol_kw()))
    out = decode_share(memoryview(buf))
    assert isinstance(out, wire.ShareVolumeFile) and same_bits(out.alpha, alpha)
    with pytest.raises(BadParameter, match="expected a share image, found a share volume"):
        wire.decode_share_image(buf)
    with pytest.raises(BadParameter, match="3 trailing bytes"):
        wire.decode_share_volume(bytes(buf) + b"abc")


def test_header_fixed_layout():
    """Offsets documented in the header table: version at 6, x/k/n at 10/12/14, dims at 22."""
    buf = wire.encode_share_image(
        rng.integers(0, 100, (3, 2), dtype=np.int64), **img_kw("rss", params={"g": 2}, k=4)
    )
    assert buf[:6] == b"SHCAST" and FIXED_SIZE == 48
    assert struct.unpack_from("<HBBHHHBBBB", buf, 6) == (1, 2, 3, 4, 4, 5, 1, 23, 1, 0)
    assert struct.unpack_from("<3I", buf, 22) == (3, 2, 1)


def test_rss_share_bound_follows_the_parameters_and_narrow_widths():
    """A ramp sharing with other (k, n) or coefficients has its own share bound; the wire
    width follows it, and the header's share_max must be that bound."""
    shares = rng.integers(0, 22421, (2, 3, 4), dtype=np.int64)
    alpha = np.zeros((2, 3, 4), np.float32)
    kw = vol_kw("rss", k=4, n=4, x=2, params={"coef_min": 0, "coef_max": 1000, "g": 2})
    out = wire.decode_share_volume(wire.encode_share_volume(shares, alpha, **kw))
    # 1000 + 255·(4 + 16 + 64) = 22420: 15 bits
    assert out.header.bit_width == 15 and out.shares.dtype == np.uint16
    assert np.array_equal(out.shares, shares)
    shares[1, 2, 3] = 22421  # fits 15 bits, exceeds share_max
    with pytest.raises(BadParameter, match="value 22421 at flat index 23.*share_max"):
        wire.encode_share_volume(shares, alpha, **kw)
    wrong = {"coef_max": 1000, "share_max": 1000}
    with pytest.raises(BadParameter, match="share_max 1000 is not the bound 22420"):
        wire.encode_share_volume(shares, alpha, **{**kw, "params": wrong})
    img = rng.integers(0, 22420 * 100 + 1, (3, 3), dtype=np.int64)
    ikw = img_kw("rss", k=4, n=4, x=3, params={"coef_max": 1000, "g": 2})
    got = wire.decode_share_image(wire.encode_share_image(img, **ikw))
    assert got.header.bit_width == (22420 * 100).bit_length() == 22
    assert np.array_equal(got.shares, img)


def test_non_contiguous_inputs_and_streamed_image_file(tmp_path):
    base = rng.integers(0, Q, (3, 6, 5), dtype=np.int64)
    shares = base.transpose(1, 2, 0)  # (6, 5, 3), not C-contiguous
    opacity = rng.random((5, 6)).T
    path = tmp_path / "view.shc"
    size = write_share_image(path, shares, **img_kw(opacity=opacity))
    out = wire.read_file(path, mmap=True)
    assert size == path.stat().st_size == out.header.total_size
    assert np.array_equal(out.shares, shares)
    assert np.array_equal(out.opacity, np.rint(opacity * 255).astype(np.uint8))
