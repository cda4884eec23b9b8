"""The sparse (version 2, bricked) share-volume format: round trips, streaming writer,
lazy reader, incremental decoder, per-brick integrity, and old (version 1) files."""

from __future__ import annotations

import io
import random
import struct

import numpy as np
import pytest

from sharecast import schemes, wire
from sharecast.schemes import files
from sharecast.volume.bricks import BrickGrid
from sharecast.wire import (
    BadParameter,
    ChecksumMismatch,
    ShareVolumeDecoder,
    ShareVolumeWriter,
    Truncated,
    WireFormatError,
)

SHAPE = (70, 9, 130)  # 2 x 1 x 3 bricks of 64, edge bricks smaller
B = 64


def _data(scheme: str, seed: int = 0, shape: tuple[int, int, int] = SHAPE, b: int = B):
    """Share-like values and uint8 opacity with some bricks all zero (test data only)."""
    p = schemes.default_params(scheme)
    rng = np.random.default_rng(seed)
    top = p.volume_share_max
    vals = rng.integers(0, top + 1, size=shape + (p.channels,), dtype=np.int64)
    a8 = rng.integers(0, 256, size=shape, dtype=np.uint8)
    grid = BrickGrid(shape, b)
    occ = rng.random(grid.counts) < 0.6
    occ.reshape(-1)[0] = True
    for idx in grid.indices():
        if not occ[idx]:
            vals[grid.slices(idx)] = 0
            a8[grid.slices(idx)] = 0
    return p, vals, a8, occ


def _fields(p: schemes.SchemeParams, x: int = 2) -> dict[str, object]:
    return {
        "scheme": p.scheme,
        "x": x,
        "k": p.k,
        "n": p.n,
        "volume_id": "vol-1",
        "params": p.to_wire(),
        "spacing": (0.5, 0.7, 1.25),
        "origin": (1.0, -2.0, 3.0),
        "sharing_nonce": bytes(range(16)),
    }


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss", "xray"])
def test_round_trip_every_scheme(scheme: str, tmp_path) -> None:
    p, vals, a8, occ = _data(scheme)
    no_op = scheme == "xray"  # no opacity at all: the X-ray mode
    buf = wire.encode_sparse_share_volume(vals, None if no_op else a8, occupancy=occ, **_fields(p))
    h = wire.peek_header(buf)
    assert (h.version, h.sparse, h.brick_size) == (2, True, B)
    assert h.present == int(occ.sum()) and (h.occupancy_array() == occ).all()
    assert h.total_size == len(buf) and h.sharing_nonce == bytes(range(16))
    assert h.spacing == (0.5, 0.7, 1.25) and h.origin == (1.0, -2.0, 3.0)
    # the payload holds present bricks only: values at the bit width + opacity + digest
    grid = BrickGrid(SHAPE, B)
    present_vox = sum(int(np.prod(grid.brick_shape(i))) for i in grid.present_indices(occ))
    per_vox = p.channels * h.bit_width / 8 + (0 if no_op else 1)
    assert h.payload_size == pytest.approx(
        present_vox * per_vox + 16 * h.present, abs=8 * h.present
    )
    # dense decode: absent bricks are zero
    f = wire.decode_share_volume(buf)
    np.testing.assert_array_equal(f.shares.reshape(vals.shape), vals)
    want_alpha = np.zeros(SHAPE, np.float32) if no_op else a8.astype(np.float32) / np.float32(255)
    np.testing.assert_array_equal(f.alpha, want_alpha)
    # lazy reader
    path = tmp_path / "s.bin"
    path.write_bytes(buf)
    with wire.open_share_volume(path) as r:
        assert r.header == h and r.brick_size == B
        got = list(r.iter_bricks())
        assert [b.index for b in got] == list(grid.present_indices(occ))
        for b in got:
            assert b.values.shape == grid.brick_shape(b.index) + (p.channels,)
            np.testing.assert_array_equal(b.values, vals[b.slices])
            np.testing.assert_array_equal(
                b.alpha_u8, np.zeros_like(a8[b.slices]) if no_op else a8[b.slices]
            )
        absent = [i for i in grid.indices() if not occ[i]]
        for i in absent:
            assert r.read_brick(i) is None
        first = r.read_brick(got[-1].index)
        assert first is not None and (first.values == got[-1].values).all()
    # the scheme's own decoder reads it (render-share on a sparse file works)
    sv = files.decode_volume(buf)
    assert sv.values.shape == SHAPE + (p.channels,)


def test_writer_streams_and_deferred_occupancy_gives_same_bytes(tmp_path) -> None:
    p, vals, a8, occ = _data("mpvr", seed=3)
    want = wire.encode_sparse_share_volume(vals, a8, occupancy=occ, **_fields(p))
    grid = BrickGrid(SHAPE, B)
    # to a non-seekable sink, occupancy up front: the header goes first
    chunks: list[bytes] = []

    class Sink(io.RawIOBase):
        def writable(self) -> bool:
            return True

        def write(self, b) -> int:  # type: ignore[override]
            chunks.append(bytes(b))
            return len(b)

    with ShareVolumeWriter(Sink(), shape=SHAPE, occupancy=occ, **_fields(p)) as w:
        assert w.bytes_written == w.header.header_size  # header first, nothing else yet
        for i in grid.present_indices(occ):
            w.write_brick(i, vals[grid.slices(i)], a8[grid.slices(i)])
    assert b"".join(chunks) == want
    # to a path, occupancy decided as the bricks come: same bytes, renamed at the end
    path = tmp_path / "d" / "share.bin"
    path.parent.mkdir()
    w = ShareVolumeWriter(path, shape=SHAPE, **_fields(p))
    for i in grid.present_indices(occ):
        w.write_brick(grid.flat(i), vals[grid.slices(i)], a8[grid.slices(i)])
        assert not path.exists()
    h = w.close()
    assert path.read_bytes() == want and h.present == int(occ.sum())
    assert sorted(x.name for x in path.parent.iterdir()) == ["share.bin"]


def test_writer_refuses_misuse(tmp_path) -> None:
    p, vals, a8, occ = _data("mpvr", seed=4)
    grid = BrickGrid(SHAPE, B)
    present = list(grid.present_indices(occ))
    with pytest.raises(BadParameter, match="seekable"):
        ShareVolumeWriter(_Unseekable(), shape=SHAPE, **_fields(p))
    w = ShareVolumeWriter(io.BytesIO(), shape=SHAPE, occupancy=occ, **_fields(p))
    absent = next(i for i in grid.indices() if not occ[i])
    with pytest.raises(BadParameter, match="next present brick"):
        w.write_brick(absent, vals[grid.slices(absent)], a8[grid.slices(absent)])
    w.write_brick(present[0], vals[grid.slices(present[0])], a8[grid.slices(present[0])])
    with pytest.raises(BadParameter, match="increasing C order"):
        w.write_brick(present[0], vals[grid.slices(present[0])], a8[grid.slices(present[0])])
    with pytest.raises(BadParameter, match="not written"):
        w.close()
    big = vals.copy()
    big[0, 0, 0, 0] = p.q  # type: ignore[attr-defined]
    w2 = ShareVolumeWriter(io.BytesIO(), shape=SHAPE, **_fields(p))
    with pytest.raises(BadParameter, match="does not fit"):
        w2.write_brick((0, 0, 0), big[grid.slices((0, 0, 0))], a8[grid.slices((0, 0, 0))])
    with pytest.raises(BadParameter, match="shape"):
        w2.write_brick((0, 0, 1), vals[:3, :3, :3], a8[:3, :3, :3])
    # a failure inside the context manager leaves nothing behind
    path = tmp_path / "x.bin"
    with pytest.raises(RuntimeError), ShareVolumeWriter(path, shape=SHAPE, **_fields(p)) as w3:
        w3.write_brick((0, 0, 0), vals[grid.slices((0, 0, 0))], a8[grid.slices((0, 0, 0))])
        raise RuntimeError("disk full")
    assert list(tmp_path.iterdir()) == []


class _Unseekable(io.RawIOBase):
    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def write(self, b) -> int:  # type: ignore[override]
        return len(b)


def _records(h: wire.WireHeader) -> list[tuple[int, int]]:
    """(offset, size) of each present brick's record."""
    flats = h.present_flats()
    sizes = h.brick_record_sizes(flats).tolist()
    offs = np.concatenate(([0], np.cumsum(sizes)[:-1])) + h.header_size
    return list(zip(offs.tolist(), sizes, strict=True))


def test_corruption_and_truncation_detected_per_brick(tmp_path) -> None:
    p, vals, a8, occ = _data("rss", seed=5)
    buf = wire.encode_sparse_share_volume(vals, a8, occupancy=occ, **_fields(p))
    h = wire.peek_header(buf)
    recs = _records(h)
    assert len(recs) >= 2
    for n, (off, size) in enumerate(recs):
        for where in (off, off + size // 2, off + size - 1):  # values, opacity, digest
            bad = bytearray(buf)
            bad[where] ^= 0x10
            with pytest.raises(ChecksumMismatch, match="brick"):
                wire.decode_share_volume(bytes(bad))
            dec = ShareVolumeDecoder()
            got = []
            with pytest.raises(ChecksumMismatch, match=f"number {h.present_flats()[n]}"):
                for i in range(0, len(bad), 4096):
                    got += dec.feed(bad[i : i + 4096])
            # bricks before the bad one may already be out (all of them, with a chunk
            # boundary before it), never the bad one or a later one
            assert [b.flat for b in got] == h.present_flats()[: len(got)].tolist()
            assert len(got) <= n
            path = tmp_path / "bad.bin"
            path.write_bytes(bytes(bad))
            with wire.open_share_volume(path) as r, pytest.raises(ChecksumMismatch):
                list(r.iter_bricks())
    # the trailer
    bad = bytearray(buf)
    bad[-1] ^= 1
    with pytest.raises(ChecksumMismatch, match="trailer"):
        wire.decode_share_volume(bytes(bad))
    dec = ShareVolumeDecoder()
    with pytest.raises(ChecksumMismatch, match="trailer"):
        dec.feed(bytes(bad))
    # the bitmap is in the header CRC
    bad = bytearray(buf)
    bad[h.header_size - 8] ^= 1
    with pytest.raises(ChecksumMismatch, match="CRC32"):
        wire.peek_header(bytes(bad))
    # truncation anywhere
    for cut in (10, 50, h.header_size - 1, recs[0][0] + 5, recs[-1][0], len(buf) - 1):
        with pytest.raises(Truncated):
            wire.decode_share_volume(buf[:cut])
        dec = ShareVolumeDecoder()
        dec.feed(buf[:cut])
        with pytest.raises(Truncated, match="incomplete"):
            dec.finish()
        path = tmp_path / "cut.bin"
        path.write_bytes(buf[:cut])
        with pytest.raises(Truncated):
            wire.open_share_volume(path)
    # extra bytes
    with pytest.raises(BadParameter, match="after the end"):
        ShareVolumeDecoder().feed(buf + b"\0")


@pytest.mark.parametrize("seed", range(4))
def test_incremental_decoder_random_chunks(seed: int) -> None:
    p, vals, a8, occ = _data("msss", seed=seed)
    buf = wire.encode_sparse_share_volume(vals, a8, occupancy=occ, **_fields(p))
    rnd = random.Random(seed)
    dec = ShareVolumeDecoder(max_total_size=len(buf))
    got = []
    i = 0
    peak = 0
    while i < len(buf):
        n = rnd.choice([1, 7, 100, 4096, 65536, 300000])
        got += dec.feed(buf[i : i + n])
        peak = max(peak, len(dec._buf))
        i += n
        if i >= 56 + 200:
            assert dec.header is not None
    assert dec.finish().present == len(got) == int(occ.sum())
    grid = BrickGrid(SHAPE, B)
    for b in got:
        np.testing.assert_array_equal(b.values, vals[grid.slices(b.index)])
        np.testing.assert_array_equal(b.alpha_u8, a8[grid.slices(b.index)])
    rec = int(dec.header.brick_record_sizes(dec.header.present_flats()).max())  # type: ignore[union-attr]
    assert peak <= rec + 300000  # at most one record plus one chunk is held
    with pytest.raises(wire.TooLarge):
        ShareVolumeDecoder(max_total_size=len(buf) - 1).feed(buf[:4096])


def test_old_dense_files_read_as_all_present(tmp_path) -> None:
    p, vals, a8, occ = _data("mpvr", seed=7)
    sv = files.decode_volume(wire.encode_sparse_share_volume(vals, a8, occupancy=occ, **_fields(p)))
    dense = files.encode_volume(sv)  # today's version 1, float32 opacity
    h = wire.peek_header(dense)
    assert h.version == 1 and not h.sparse
    path = tmp_path / "old.bin"
    path.write_bytes(dense)
    grid = BrickGrid(SHAPE, 32)
    with wire.open_share_volume(path, dense_brick_size=32) as r:
        assert r.occupancy.all() and r.occupancy.shape == grid.counts
        got = list(r.iter_bricks())
    assert [b.index for b in got] == list(grid.indices())
    for b in got:
        np.testing.assert_array_equal(b.values, vals[grid.slices(b.index)])
        assert b.alpha_f32 is not None
        np.testing.assert_array_equal(b.alpha, sv.alpha[grid.slices(b.index)])
        np.testing.assert_array_equal(b.alpha_u8, a8[grid.slices(b.index)])
    dec = ShareVolumeDecoder(dense_brick_size=32)
    out = []
    for i in range(0, len(dense), 10000):
        out += dec.feed(dense[i : i + 10000])
    dec.finish()
    assert [b.index for b in out] == list(grid.indices())


def test_header_checks() -> None:
    p, vals, a8, occ = _data("mpvr", seed=8)
    with pytest.raises(BadParameter, match="power of two"):
        wire.sparse_header(shape=SHAPE, brick_size=48, **_fields(p))  # type: ignore[arg-type]
    with pytest.raises(BadParameter, match="occupancy must be"):
        wire.sparse_header(shape=SHAPE, occupancy=occ[:1], **_fields(p))  # type: ignore[arg-type]
    with pytest.raises(BadParameter, match="opacity"):
        wire.sparse_header(shape=SHAPE, opacity="float32", **_fields(p))  # type: ignore[arg-type]
    h, head = wire.sparse_header(shape=SHAPE, occupancy=occ, **_fields(p))  # type: ignore[arg-type]
    assert wire.peek_header(head) == h and len(head) == h.header_size
    assert wire.peek_header(io.BytesIO(head + b"rest")) == h
    # the present count in the extension must agree with the bitmap
    bad = bytearray(head)
    struct.pack_into("<I", bad, 52, h.present + 1)
    import zlib

    struct.pack_into("<I", bad, 44, zlib.crc32(bytes(bad[:44]) + bytes(bad[48:])))
    with pytest.raises(BadParameter, match="present bricks"):
        wire.peek_header(bytes(bad))
    # a large grid's bitmap is read from a stream in more than one step
    big = (2048, 2048, 512)
    h2, head2 = wire.sparse_header(shape=big, brick_size=8, **_fields(p))  # type: ignore[arg-type]
    assert len(head2) > wire.MAX_HEADER_SIZE
    assert wire.peek_header(io.BytesIO(head2)).nbricks == 256 * 256 * 64
    assert issubclass(ChecksumMismatch, WireFormatError)
