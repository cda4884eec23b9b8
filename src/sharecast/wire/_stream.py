"""Sparse share volumes (version 2) brick by brick: writer, lazy file reader, incremental
decoder (layout: the package docstring and ``_brickrec``).

* :class:`ShareVolumeWriter` writes one share volume brick by brick to a path (atomically:
  a temporary file beside it, renamed on :meth:`~ShareVolumeWriter.close`) or to any
  binary writable; memory is one brick record at a time.  Given the occupancy up front,
  the header goes out first and the sink need not seek; without it (``occupancy=None``)
  the occupancy is whatever bricks were written, and the header is patched in place on
  close (the sink must then be seekable).
* :class:`ShareVolumeReader` reads the header without the payload and iterates the
  bricks lazily (:meth:`~ShareVolumeReader.iter_bricks`), verifying each brick's digest as
  it is read and the trailer at the end; a version-1 (dense) file reads as "every brick
  present" (cut into bricks of ``dense_brick_size``).
* :class:`ShareVolumeDecoder` does the same for bytes arriving in pieces (an HTTP upload):
  :meth:`~ShareVolumeDecoder.feed` returns the bricks completed by a chunk, each verified;
  :meth:`~ShareVolumeDecoder.finish` checks that the trailer came and matched.
"""

from __future__ import annotations

import io
import os
import secrets
import threading
from collections.abc import Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING

import numpy as np

from ._brickrec import (
    BrickIndex,
    ShareBrick,
    brick_geometry,
    check_trailer,
    decode_record,
    encode_record,
    file_hasher,
    iter_dense_bricks,
)
from ._codec import decode_share_volume, index, layout_for
from ._errors import BadParameter, Truncated
from ._formats import Kind, ValueEncoding
from ._header import (
    DIGEST_SIZE,
    MAX_SPARSE_HEADER_SIZE,
    Opacity,
    WireHeader,
    as_enum,
    bitmap_of,
    build_header,
    parse_header,
)
from ._params import normalise

if TYPE_CHECKING:
    import hashlib

StrPath = str | os.PathLike[str]

#: brick edge of the sparse format unless asked otherwise (``sharecast.volume.bricks.BRICK``)
DEFAULT_BRICK = 64


def sparse_header(
    *,
    scheme: str,
    x: int,
    k: int,
    n: int,
    shape: tuple[int, int, int],
    volume_id: str,
    params: Mapping[str, object] | None = None,
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    bit_width: int | None = None,
    opacity: Opacity | str = "uint8",
    sharing_nonce: bytes | None = None,
    brick_size: int = DEFAULT_BRICK,
    occupancy: np.ndarray | None = None,
) -> tuple[WireHeader, bytes]:
    """The validated version-2 header and its bytes (``occupancy`` None: all present)."""
    xi, ki, ni = index(x, "x"), index(k, "k"), index(n, "n")
    norm = normalise(params)
    lay = layout_for(Kind.VOLUME, scheme, ki, ni, norm)
    width = lay.width(bit_width)
    if width is None:
        raise BadParameter(f"{scheme} share volume: give bit_width (data dependent)")
    if lay.encoding is not ValueEncoding.UINT:  # pragma: no cover - every volume is uint
        raise BadParameter(f"{scheme} share volumes must be packed integers")
    b = index(brick_size, "brick_size")
    shp = tuple(index(d, "shape") for d in shape)
    if len(shp) != 3 or min(shp) < 1:
        raise BadParameter(f"share volume shape must be three sizes >= 1, found {shape}")
    counts = tuple(-(-d // max(b, 1)) for d in shp)
    occ = np.ones(counts, dtype=np.bool_) if occupancy is None else np.asarray(occupancy)
    if occ.shape != counts or occ.dtype != np.bool_:
        raise BadParameter(
            f"occupancy must be a bool array of shape {counts} (bricks of {b}), "
            f"found {occ.dtype} {occ.shape}"
        )
    h = WireHeader(
        kind=Kind.VOLUME,
        scheme=scheme,
        x=xi,
        k=ki,
        n=ni,
        shape=(shp[0], shp[1], shp[2]),
        channels=lay.channels,
        bit_width=index(width, "bit_width"),
        value_encoding=ValueEncoding.UINT,
        opacity=as_enum(Opacity, opacity, "volume opacity"),
        volume_id=volume_id,
        params=norm,
        spacing=(float(spacing[0]), float(spacing[1]), float(spacing[2])),
        origin=(float(origin[0]), float(origin[1]), float(origin[2])),
        sharing_nonce=None if sharing_nonce is None else bytes(sharing_nonce),
        brick_size=b,
        occupancy=bitmap_of(occ),
    )
    return build_header(h)


#: A file written to a path is handed to the disk in the background every this many bytes
#: (``fdatasync`` in a helper thread, overlapping the disk with the sharing), so that the
#: one ``fsync`` at :meth:`ShareVolumeWriter.close` finds little left to write.
SYNC_EVERY = 32 << 20
_WRITE_BUFFER = 1 << 20  # bytes buffered per file between writes to the OS
_syncer: ThreadPoolExecutor | None = None
_syncer_lock = threading.Lock()


def _background_syncer() -> ThreadPoolExecutor:
    global _syncer
    with _syncer_lock:
        if _syncer is None:
            _syncer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="share-sync")
        return _syncer


@dataclass(frozen=True)
class EncodedBrick:
    """A brick record ready to write: its number, its byte parts and its digest."""

    flat: int
    parts: list[bytes | memoryview]
    digest: bytes

    @property
    def nbytes(self) -> int:
        return sum(len(p) for p in self.parts)


class ShareVolumeWriter:
    """Write one sparse share volume brick by brick (module docstring).

    Args:
        sink: a path (written atomically) or a binary writable (left open).
        occupancy: bool ``(nbz, nby, nbx)``: the bricks that will be written; None: decide
            as you go (the sink must be seekable; the header is patched on close).
        The rest: the header's fields, as :func:`encode_share_volume` (``opacity``:
        ``"uint8"`` or ``"none"``; ``brick_size``: the brick edge, a power of two).

    Bricks are written with :meth:`write_brick` in increasing C order (``flat``), present
    bricks only; :meth:`close` writes the trailer and returns the final header.  Used as a
    context manager, an exception aborts (a path's temporary file is removed).
    """

    def __init__(
        self,
        sink: StrPath | IO[bytes],
        *,
        scheme: str,
        x: int,
        k: int,
        n: int,
        shape: tuple[int, int, int],
        volume_id: str,
        params: Mapping[str, object] | None = None,
        spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
        origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
        bit_width: int | None = None,
        opacity: Opacity | str = "uint8",
        sharing_nonce: bytes | None = None,
        brick_size: int = DEFAULT_BRICK,
        occupancy: np.ndarray | None = None,
    ) -> None:
        self._fields = {
            "scheme": scheme,
            "x": x,
            "k": k,
            "n": n,
            "shape": shape,
            "volume_id": volume_id,
            "params": params,
            "spacing": spacing,
            "origin": origin,
            "bit_width": bit_width,
            "opacity": opacity,
            "sharing_nonce": sharing_nonce,
            "brick_size": brick_size,
        }
        self._deferred = occupancy is None
        self.header, head = sparse_header(**self._fields, occupancy=occupancy)  # type: ignore[arg-type]
        self._expect = self.header.present_flats().tolist() if not self._deferred else None
        self._written: list[int] = []
        self._digests: list[bytes] = []
        self.bytes_written = 0
        self._path: Path | None = None
        self._tmp: Path | None = None
        if isinstance(sink, str | os.PathLike):
            self._path = Path(sink)
            self._tmp = self._path.with_name(f".{self._path.name}.{secrets.token_hex(6)}.tmp")
            self._f: IO[bytes] = open(self._tmp, "wb", buffering=_WRITE_BUFFER)  # noqa: SIM115
        else:
            self._f = sink
            if self._deferred and not (hasattr(sink, "seekable") and sink.seekable()):
                raise BadParameter(
                    "a writer without the occupancy up front needs a seekable sink (the "
                    "header is patched on close); give occupancy= for a stream"
                )
        self._unsynced = 0
        self._sync: Future[None] | None = None
        self._start = self._f.tell() if self._deferred else 0
        self._head_len = len(head)
        self._put(bytes(len(head)) if self._deferred else head)
        self._closed = False

    def _put(self, part: bytes | memoryview) -> None:
        self.bytes_written += self._f.write(part) or 0

    @property
    def grid(self) -> tuple[int, int, int]:
        """Bricks per axis."""
        return self.header.brick_counts

    def brick_shape(self, flat: int) -> tuple[int, int, int]:
        """Voxels per axis of brick ``flat``."""
        return brick_geometry(self.header, flat)[2]

    def flat_of(self, index_or_flat: BrickIndex | int) -> int:
        """The C-order number of brick ``(bz, by, bx)`` (or the number itself), checked."""
        nbz, nby, nbx = self.grid
        if isinstance(index_or_flat, tuple):
            bz, by, bx = index_or_flat
            if not (0 <= bz < nbz and 0 <= by < nby and 0 <= bx < nbx):
                raise BadParameter(f"brick {index_or_flat} outside the grid {self.grid}")
            return (int(bz) * nby + int(by)) * nbx + int(bx)
        flat = int(index_or_flat)
        if not 0 <= flat < nbz * nby * nbx:
            raise BadParameter(f"brick number {flat} outside 0..{nbz * nby * nbx - 1}")
        return flat

    def encode_brick(
        self, index_or_flat: BrickIndex | int, values: np.ndarray, alpha_u8: np.ndarray | None
    ) -> EncodedBrick:
        """The record of a brick, encoded but not written (pure: may run in another
        thread; the writers of one sharing differ only in x, so any of them may encode
        for all); pass it to :meth:`write_encoded`."""
        flat = self.flat_of(index_or_flat)
        parts, dig = encode_record(self.header, flat, values, alpha_u8)
        return EncodedBrick(flat, parts, dig)

    def write_encoded(self, enc: EncodedBrick) -> int:
        """Append a record made by :meth:`encode_brick` (order rules as
        :meth:`write_brick`); returns its bytes."""
        if self._closed:
            raise BadParameter("write_brick after close")
        flat = enc.flat
        if self._written and flat <= self._written[-1]:
            raise BadParameter(
                f"bricks must be written in increasing C order: {flat} after {self._written[-1]}"
            )
        if self._expect is not None:
            nxt = len(self._written)
            if nxt >= len(self._expect) or self._expect[nxt] != flat:
                want = self._expect[nxt] if nxt < len(self._expect) else "none"
                raise BadParameter(
                    f"brick {flat} is not the next present brick of the occupancy (next: {want})"
                )
        size = 0
        for part in enc.parts:
            self._put(part)
            size += len(part)
        self._written.append(flat)
        self._digests.append(enc.digest)
        if self._tmp is not None:
            self._unsynced += size
            if self._unsynced >= SYNC_EVERY and (self._sync is None or self._sync.done()):
                self._wait_sync()  # re-raises a failed background write (disk full, I/O)
                self._f.flush()
                self._sync = _background_syncer().submit(os.fdatasync, self._f.fileno())
                self._unsynced = 0
        return size

    def _wait_sync(self) -> None:
        sync, self._sync = self._sync, None
        if sync is not None:
            sync.result()

    def write_brick(
        self, index_or_flat: BrickIndex | int, values: np.ndarray, alpha_u8: np.ndarray | None
    ) -> int:
        """Append brick ``(bz, by, bx)`` (or its C-order number): ``values``
        ``(bz, by, bx, C)`` share values, ``alpha_u8`` its uint8 opacity (None without
        opacity).  Returns the record's bytes."""
        if self._closed:
            raise BadParameter("write_brick after close")
        return self.write_encoded(self.encode_brick(index_or_flat, values, alpha_u8))

    def close(self) -> WireHeader:
        """Finish: patch the header (deferred occupancy), write the trailer, fsync and
        rename a path into place.  Returns the final header."""
        if self._closed:
            return self.header
        try:
            if self._expect is not None and len(self._written) != len(self._expect):
                raise BadParameter(
                    f"{len(self._expect) - len(self._written)} present bricks were not written"
                )
            if self._deferred:
                occ = np.zeros(self.grid, dtype=np.bool_).reshape(-1)
                occ[self._written] = True
                self.header, head = sparse_header(
                    **self._fields,  # type: ignore[arg-type]
                    occupancy=occ.reshape(self.grid),
                )
                if len(head) != self._head_len:  # pragma: no cover - same fields, same size
                    raise RuntimeError("patched header changed size")
                end = self._f.tell()
                self._f.seek(self._start)
                self._f.write(head)
                self._f.seek(end)
            else:
                head = build_header(self.header)[1]
            hasher = file_hasher(head)
            for d in self._digests:
                hasher.update(d)
            self._put(hasher.digest())
            if self._path is not None and self._tmp is not None:
                self._wait_sync()
                self._f.flush()
                os.fsync(self._f.fileno())
                self._f.close()
                os.replace(self._tmp, self._path)
                self._tmp = None
            self._closed = True
        except BaseException:
            self.abort()
            raise
        return self.header

    def abort(self) -> None:
        """Give up: close and remove a path's temporary file (a stream is left as is)."""
        self._closed = True
        if self._tmp is not None:
            try:
                try:
                    self._wait_sync()  # never close the descriptor under a running sync
                except OSError:
                    pass
                self._f.close()
            finally:
                self._tmp.unlink(missing_ok=True)
                self._tmp = None

    def __enter__(self) -> ShareVolumeWriter:
        return self

    def __exit__(
        self,
        et: type[BaseException] | None,
        ev: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if et is None:
            self.close()
        else:
            self.abort()


class ShareVolumeReader:
    """A share volume file, read lazily brick by brick (version 2), or a version-1 file
    seen as every brick present.

    Args:
        path: the file.
        max_total_size: refuse (TooLarge) a file whose header declares more bytes.
        verify: check every brick's digest and the trailer (default).
        dense_brick_size: the brick edge a version-1 file is cut into.

    Attributes ``header`` (:class:`WireHeader`: ``sparse``, ``brick_size``,
    ``occupancy_array()``, ``present``...) are known on opening; nothing of the payload
    is read until :meth:`iter_bricks` or :meth:`read_brick`.
    """

    def __init__(
        self,
        path: StrPath,
        *,
        max_total_size: int | None = None,
        verify: bool = True,
        dense_brick_size: int = DEFAULT_BRICK,
    ) -> None:
        from ._io import peek_header

        self.path = Path(path)
        self.verify = verify
        self.dense_brick_size = dense_brick_size
        self._f = open(self.path, "rb")  # noqa: SIM115 - closed in close()
        try:
            self.header = peek_header(self._f, max_total_size=max_total_size)
            size = os.fstat(self._f.fileno()).st_size
            if size < self.header.total_size:
                raise Truncated(
                    f"{path}: file has {size} bytes, its header declares {self.header.total_size}",
                    needed=self.header.total_size,
                    found=size,
                )
            if size > self.header.total_size:
                raise BadParameter(
                    f"{path}: {size - self.header.total_size} trailing bytes after the "
                    f"{self.header.total_size}-byte encoding"
                )
            if self.header.kind is not Kind.VOLUME:
                raise BadParameter(f"{path}: expected a share volume, found a share image")
        except BaseException:
            self._f.close()
            raise
        h = self.header
        if h.sparse:
            flats = h.present_flats()
            sizes = h.brick_record_sizes(flats)
            offs = h.header_size + np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.int64)
            self._offsets = dict(
                zip(flats.tolist(), zip(offs.tolist(), sizes.tolist(), strict=True), strict=True)
            )

    @property
    def brick_size(self) -> int:
        """The brick edge (a version-1 file: ``dense_brick_size``)."""
        return self.header.brick_size or self.dense_brick_size

    @property
    def occupancy(self) -> np.ndarray:
        """bool ``(nbz, nby, nbx)`` of the present bricks (version 1: all)."""
        h = self.header
        if h.sparse:
            return h.occupancy_array()
        b = self.dense_brick_size
        return np.ones(tuple(-(-d // b) for d in h.shape), dtype=np.bool_)

    def iter_bricks(self) -> Iterator[ShareBrick]:
        """The present bricks in C order, each verified as read; the trailer is checked
        after the last (ChecksumMismatch, Truncated and BadParameter on bad bytes)."""
        h = self.header
        if not h.sparse:
            buf = bytearray(h.total_size)
            self._f.seek(0)
            if self._f.readinto(buf) != h.total_size:
                raise Truncated(f"{self.path}: file shrank while reading")
            f = decode_share_volume(buf, verify=self.verify)
            yield from iter_dense_bricks(h, f.shares, f.alpha, brick_size=self.dense_brick_size)
            return
        self._f.seek(0)
        head = self._f.read(h.header_size)
        hasher = file_hasher(head)
        for flat, (_, size) in self._offsets.items():
            rec = self._f.read(size)
            if len(rec) != size:
                raise Truncated(f"{self.path}: file ends inside brick {flat}")
            brick, dig = decode_record(h, flat, memoryview(rec), verify=self.verify)
            hasher.update(dig)
            yield brick
        check_trailer(hasher, self._f.read(DIGEST_SIZE), self.verify)

    def read_brick(self, index_or_flat: BrickIndex | int) -> ShareBrick | None:
        """One brick by its index or C-order number (its digest checked), or None when it
        is absent (a version-2 file only; the trailer is not checked here)."""
        h = self.header
        if not h.sparse:
            raise BadParameter("read_brick needs a version-2 (bricked) file; use iter_bricks")
        _, nby, nbx = h.brick_counts
        if isinstance(index_or_flat, tuple):
            bz, by, bx = index_or_flat
            flat = (int(bz) * nby + int(by)) * nbx + int(bx)
        else:
            flat = int(index_or_flat)
        if flat not in self._offsets:
            if not 0 <= flat < h.nbricks:
                raise BadParameter(f"brick {index_or_flat} outside the grid {h.brick_counts}")
            return None
        off, size = self._offsets[flat]
        self._f.seek(off)
        rec = self._f.read(size)
        if len(rec) != size:
            raise Truncated(f"{self.path}: file ends inside brick {flat}")
        return decode_record(h, flat, memoryview(rec), verify=self.verify)[0]

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> ShareVolumeReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_share_volume(path: StrPath, **kw: object) -> ShareVolumeReader:
    """:class:`ShareVolumeReader` of ``path`` (keyword arguments as its constructor)."""
    return ShareVolumeReader(path, **kw)  # type: ignore[arg-type]


class ShareVolumeDecoder:
    """Decode a share volume from bytes arriving in pieces (bounded memory for version 2).

    ``feed(chunk)`` returns the bricks that chunk completed (each verified against its
    digest; the header is available as :attr:`header` once its bytes are in);
    ``finish()`` raises :class:`Truncated` unless the whole encoding and a matching
    trailer arrived, and returns the header.  Bytes after the trailer raise
    BadParameter.  A version-1 (dense) encoding is buffered whole (``max_total_size``
    bounds it) and its bricks (edge ``dense_brick_size``, all present) come from the
    ``feed`` that completes it.  Buffered: at most one brick record plus one chunk.
    """

    def __init__(
        self, *, max_total_size: int | None = None, dense_brick_size: int = DEFAULT_BRICK
    ) -> None:
        self.max_total_size = max_total_size
        self.dense_brick_size = dense_brick_size
        self.header: WireHeader | None = None
        self.bytes_fed = 0
        self.bricks_done = 0
        self._buf = bytearray()
        self._hasher: hashlib.blake2b | None = None
        self._todo: list[tuple[int, int]] = []
        self._next = 0
        self._done = False

    @property
    def done(self) -> bool:
        """True once the trailer arrived and matched."""
        return self._done

    def feed(self, chunk: bytes | bytearray | memoryview) -> list[ShareBrick]:
        """Take the next bytes; return the bricks they completed (maybe none)."""
        data = memoryview(chunk).cast("B")
        if self._done and len(data):
            raise BadParameter("bytes after the end of the share volume encoding")
        self.bytes_fed += len(data)
        self._buf += data
        out: list[ShareBrick] = []
        if self.header is None:
            if not self._parse_header():
                return out
        h = self.header
        assert h is not None
        if not h.sparse:
            if len(self._buf) > h.total_size:
                raise BadParameter("bytes after the end of the share volume encoding")
            if len(self._buf) == h.total_size:
                f = decode_share_volume(self._buf)
                out = list(
                    iter_dense_bricks(h, f.shares, f.alpha, brick_size=self.dense_brick_size)
                )
                self._buf = bytearray()
                self._done = True
                self.bricks_done = len(out)
            return out
        buf = self._buf
        pos = 0
        try:
            while self._next < len(self._todo) and len(buf) - pos >= self._todo[self._next][1]:
                flat, size = self._todo[self._next]
                rec = memoryview(bytes(buf[pos : pos + size]))  # own copy: buf may shrink
                brick, dig = decode_record(h, flat, rec)
                assert self._hasher is not None
                self._hasher.update(dig)
                out.append(brick)
                pos += size
                self._next += 1
            if self._next == len(self._todo) and len(buf) - pos >= DIGEST_SIZE:
                if len(buf) - pos > DIGEST_SIZE:
                    raise BadParameter("bytes after the end of the share volume encoding")
                assert self._hasher is not None
                check_trailer(self._hasher, bytes(buf[pos : pos + DIGEST_SIZE]))
                pos += DIGEST_SIZE
                self._done = True
        finally:
            del buf[:pos]
        self.bricks_done += len(out)
        return out

    def _parse_header(self) -> bool:
        try:  # BadMagic, UnsupportedVersion... as soon as the bytes show them
            h = parse_header(self._buf, max_total_size=self.max_total_size)
        except Truncated as e:
            if e.needed is not None and e.needed > MAX_SPARSE_HEADER_SIZE:  # pragma: no cover
                raise
            if len(self._buf) > MAX_SPARSE_HEADER_SIZE:  # pragma: no cover - bounded above
                raise
            return False
        if h.kind is not Kind.VOLUME:
            raise BadParameter("expected a share volume, found a share image")
        self.header = h
        if h.sparse:
            self._hasher = file_hasher(bytes(self._buf[: h.header_size]))
            del self._buf[: h.header_size]
            flats = h.present_flats()
            self._todo = list(
                zip(flats.tolist(), h.brick_record_sizes(flats).tolist(), strict=True)
            )
        return True

    def finish(self) -> WireHeader:
        """Check that the whole encoding arrived (trailer verified); return its header."""
        if not self._done:
            found = self.bytes_fed
            need = self.header.total_size if self.header is not None else None
            raise Truncated(
                f"share volume encoding incomplete: {found} bytes received"
                + (f" of {need}" if need is not None else " (header incomplete)"),
                needed=need,
                found=found,
            )
        assert self.header is not None
        return self.header


def encode_sparse_share_volume(
    shares: np.ndarray,
    alpha_u8: np.ndarray | None,
    *,
    occupancy: np.ndarray | None = None,
    brick_size: int = DEFAULT_BRICK,
    **fields: object,
) -> bytes:
    """Whole-array convenience: the version-2 encoding of dense ``shares``
    ``(nz, ny, nx[, C])`` and uint8 opacity ``alpha_u8`` (None: opacity ``none``), the
    bricks of ``occupancy`` only (None: all).  Other arguments as
    :class:`ShareVolumeWriter`."""
    s = np.asarray(shares)
    shape = s.shape[:3]
    fields.setdefault("opacity", "uint8" if alpha_u8 is not None else "none")
    out = io.BytesIO()
    w = ShareVolumeWriter(
        out,
        shape=(shape[0], shape[1], shape[2]),
        brick_size=brick_size,
        occupancy=occupancy,
        **fields,  # type: ignore[arg-type]
    )
    for flat in w.header.present_flats().tolist():
        _, org, shp = brick_geometry(w.header, flat)
        sl = tuple(slice(o, o + d) for o, d in zip(org, shp, strict=True))
        v = s[sl]
        w.write_brick(flat, v, None if alpha_u8 is None else np.asarray(alpha_u8)[sl])
    w.close()
    return out.getvalue()
