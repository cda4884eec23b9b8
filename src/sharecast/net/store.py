"""The datacenter's share store: Zarr v3 on disk, a crc32c checksum per chunk, atomic commits.

Layout under the store root::

    LOCK                  fcntl lock file: one datacenter process per store
    volumes/<id>/         a committed share volume, a Zarr v3 group whose attributes hold
        zarr.json         {"sharecast": meta} (format, version, id, x, scheme parameters,
                          shape, spacing, origin, dtype, sha256 and size of the upload)
        values/           (nz, ny, nx, C) share values, chunks of whole z-slabs, crc32c
        alpha/            (nz, ny, nx) float32 opacity, same slabs, crc32c
        index.json        every other file of the volume with its size and SHA-256
    tmp/                  uploads being received and volumes being written (never listed)
    trash/                replaced or deleted volumes on their way out

A volume is written completely under ``tmp/``, every file fsynced, then moved into
``volumes/`` with one ``rename(2)``: a reader, and a datacenter restarted after a crash,
sees all of it or nothing. Replacing renames the old directory into ``trash/`` first; if the
process dies between the two renames, :class:`ShareStore` puts the old one back on open.
Leftovers in ``tmp/`` (an interrupted upload) are removed on open.

Volume ids are checked against ``[A-Za-z0-9][A-Za-z0-9._-]{0,63}`` (the wire format's rule)
before any path is built, so no id can leave ``volumes/``.

Integrity: ``index.json`` (``{"format": "sharecast-store-index", "version": 1, "files":
{"values/c/0/0/0/0": {"size": 8388608, "sha256": "..."}, ...}}``) lists every file of the
volume. Zarr reads a missing chunk as its fill value (zeros) without complaint, so the store
never relies on it: :meth:`ShareStore.check` (cheap: every listed file present with its
size) runs before each use and for ``/v1/health``; :meth:`ShareStore.load` also verifies every
SHA-256 (and Zarr its crc32c per chunk). A missing, truncated or altered file makes the volume
unavailable (:class:`CorruptVolume`: 503 naming the volume), never zeros. A full disk while
writing (ENOSPC) removes the partial copy and raises :class:`StoreFull` (507).
Values are stored raw (no compression): SR-MPVR shares are uniform mod q and do not compress,
and raw chunks read back at disk speed.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import re
import secrets
import shutil
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..schemes import ParameterError, SchemeParams, ShareVolume
from .errors import (
    CorruptVolume,
    InvalidVolumeId,
    StoreFull,
    StoreLocked,
    VolumeExists,
    VolumeNotFound,
)

FORMAT = "sharecast-share-volume"
VERSION = 1
INDEX = "index.json"
INDEX_FORMAT = "sharecast-store-index"
_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
#: target bytes per stored chunk (whole z-slabs)
CHUNK_BYTES = 8 << 20


def check_volume_id(volume_id: object) -> str:
    """``volume_id`` if it is 1..64 of ``[A-Za-z0-9._-]`` starting alphanumeric, else raise."""
    if not isinstance(volume_id, str) or not _ID_RE.fullmatch(volume_id):
        raise InvalidVolumeId(
            f"volume id must be 1..64 characters of [A-Za-z0-9._-] starting with a letter or "
            f"digit, got {volume_id!r}"
        )
    return volume_id


@dataclass(frozen=True)
class VolumeInfo:
    """What the store knows about one committed share volume (public data only)."""

    volume_id: str
    x: int
    params: SchemeParams
    shape: tuple[int, int, int]
    spacing: tuple[float, float, float]
    origin: tuple[float, float, float]
    dtype: str
    upload_sha256: str
    upload_bytes: int
    created: float
    sharing_nonce: str = ""

    @property
    def nbytes(self) -> int:
        """In-memory size when loaded (values + float32 opacity)."""
        n = int(np.prod(self.shape))
        return n * self.params.channels * np.dtype(self.dtype).itemsize + 4 * n

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "volume_id": self.volume_id,
            "x": self.x,
            "params": self.params.to_dict(),
            "shape": list(self.shape),
            "spacing": list(self.spacing),
            "origin": list(self.origin),
            "dtype": self.dtype,
            "upload_sha256": self.upload_sha256,
            "upload_bytes": self.upload_bytes,
            "created": self.created,
            "sharing_nonce": self.sharing_nonce,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> VolumeInfo:
        if d.get("format") != FORMAT or d.get("version") != VERSION:
            raise ValueError(
                f"not a {FORMAT} v{VERSION} record: {d.get('format')!r} v{d.get('version')!r}"
            )
        return cls(
            check_volume_id(d["volume_id"]),
            int(d["x"]),
            SchemeParams.from_dict(d["params"]),
            _triple(d["shape"], int),
            _triple(d["spacing"], float),
            _triple(d["origin"], float),
            str(np.dtype(d["dtype"])),
            str(d["upload_sha256"]),
            int(d["upload_bytes"]),
            float(d["created"]),
            str(d.get("sharing_nonce", "")),
        )

    def public(self) -> dict[str, Any]:
        """The JSON the owner endpoints answer."""
        out = self.to_dict()
        out.pop("format")
        out.pop("version")
        out["nbytes"] = self.nbytes
        return out


def _triple(v: Any, kind: type[int] | type[float]) -> Any:
    t = tuple(kind(x) for x in v)
    if len(t) != 3:
        raise ValueError(f"expected 3 numbers, got {len(t)}")
    return t


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(4 << 20):
            h.update(block)
    return h.hexdigest()


def write_index(path: Path) -> dict[str, Any]:
    """List every file under the volume folder ``path`` with size and SHA-256 (``index.json``)."""
    files: dict[str, dict[str, Any]] = {}
    for dirpath, _dirs, names in os.walk(path):
        for name in names:
            f = Path(dirpath) / name
            rel = f.relative_to(path).as_posix()
            if rel == INDEX:
                continue
            files[rel] = {"size": f.stat().st_size, "sha256": _sha256_file(f)}
    index = {"format": INDEX_FORMAT, "version": 1, "files": dict(sorted(files.items()))}
    (path / INDEX).write_text(json.dumps(index, indent=1) + "\n")
    return index


def check_index(path: Path, volume_id: str, *, full: bool) -> None:
    """Raise :class:`CorruptVolume` unless every indexed file is there, whole (and, with
    ``full``, has its SHA-256)."""
    try:
        index = json.loads((path / INDEX).read_text())
        if index.get("format") != INDEX_FORMAT or index.get("version") != 1:
            raise ValueError("not a store index")
        files = index["files"]
        if not isinstance(files, dict) or not files:
            raise ValueError("empty index")
    except FileNotFoundError:
        if not path.exists():
            raise VolumeNotFound(f"volume {volume_id!r} was deleted") from None
        raise CorruptVolume(f"volume {volume_id!r}: its chunk index is missing") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CorruptVolume(f"volume {volume_id!r}: unreadable chunk index ({exc})") from None
    for rel, want in files.items():
        f = path / rel
        try:
            size = f.stat().st_size
        except OSError:
            raise CorruptVolume(f"volume {volume_id!r}: stored chunk {rel} is missing") from None
        if size != want["size"]:
            raise CorruptVolume(
                f"volume {volume_id!r}: stored chunk {rel} has {size} bytes, "
                f"{want['size']} were written (truncated?)"
            )
        if full and _sha256_file(f) != want["sha256"]:
            raise CorruptVolume(f"volume {volume_id!r}: stored chunk {rel} was altered (SHA-256)")


def _fsync_tree(path: Path) -> None:
    for dirpath, _dirs, files in os.walk(path):
        for name in files:
            fd = os.open(os.path.join(dirpath, name), os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        _fsync_dir(Path(dirpath))


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class ShareStore:
    """Committed share volumes under ``root`` (see the module docstring for the layout).

    Thread-safe; one process per root (a second one gets :class:`StoreLocked`).
    """

    def __init__(self, root: str | os.PathLike[str], *, fsync: bool = True) -> None:
        self.root = Path(root)
        self.fsync = fsync
        for sub in ("volumes", "tmp", "trash"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)
        self._lock_fd = os.open(self.root / "LOCK", os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(self._lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._lock_fd)
            raise StoreLocked(
                f"share store {self.root} is in use by another datacenter process"
            ) from None
        self._mutex = threading.Lock()
        self._recover()
        self._infos: dict[str, VolumeInfo] = {}
        self.skipped: dict[str, str] = {}
        self._damaged: dict[str, str] = {}
        for d in sorted((self.root / "volumes").iterdir()):
            try:
                self._infos[d.name] = self._read_info(d)
            except (CorruptVolume, InvalidVolumeId) as exc:
                self.skipped[d.name] = str(exc)

    # -- lifecycle ----------------------------------------------------------------------

    def close(self) -> None:
        """Release the store lock."""
        if self._lock_fd >= 0:
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = -1

    def __enter__(self) -> ShareStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _recover(self) -> None:
        """Undo an interrupted replace, then clear tmp/ and trash/."""
        vols, trash = self.root / "volumes", self.root / "trash"
        for d in sorted(trash.iterdir(), key=lambda p: p.stat().st_mtime, reverse=True):
            vid, _, why = d.name.partition("~")
            if why.startswith("replaced-") and _ID_RE.fullmatch(vid) and not (vols / vid).exists():
                os.replace(d, vols / vid)  # died between the two renames of a replace
                continue
            shutil.rmtree(d, ignore_errors=True)
        for d in (self.root / "tmp").iterdir():
            if d.is_dir():
                shutil.rmtree(d, ignore_errors=True)
            else:
                d.unlink(missing_ok=True)

    # -- queries ------------------------------------------------------------------------

    def ids(self) -> list[str]:
        with self._mutex:
            return sorted(self._infos)

    def infos(self) -> list[VolumeInfo]:
        with self._mutex:
            return [self._infos[k] for k in sorted(self._infos)]

    def info(self, volume_id: str) -> VolumeInfo:
        check_volume_id(volume_id)
        with self._mutex:
            try:
                return self._infos[volume_id]
            except KeyError:
                raise VolumeNotFound(f"no volume {volume_id!r} on this datacenter") from None

    def __contains__(self, volume_id: object) -> bool:
        with self._mutex:
            return isinstance(volume_id, str) and volume_id in self._infos

    def _read_info(self, path: Path) -> VolumeInfo:
        check_volume_id(path.name)
        try:
            meta = json.loads((path / "zarr.json").read_text())["attributes"]["sharecast"]
            info = VolumeInfo.from_dict(meta)
        except (OSError, ValueError, KeyError, TypeError, ParameterError) as exc:
            raise CorruptVolume(f"volume {path.name!r}: unreadable metadata ({exc})") from None
        if info.volume_id != path.name:
            raise CorruptVolume(f"volume directory {path.name!r} holds volume {info.volume_id!r}")
        return info

    def load(self, volume_id: str) -> ShareVolume:
        """Read a committed share volume (every chunk's crc32c verified)."""
        import zarr

        info = self.info(volume_id)
        path = self.root / "volumes" / volume_id
        try:
            check_index(path, volume_id, full=True)
        except CorruptVolume as exc:
            self._mark(volume_id, str(exc))
            raise
        try:
            g = zarr.open_group(str(path), mode="r")
            values = np.ascontiguousarray(g["values"][...])  # type: ignore[index]
            alpha = np.ascontiguousarray(g["alpha"][...])  # type: ignore[index]
        except FileNotFoundError:
            raise VolumeNotFound(f"volume {volume_id!r} was deleted") from None
        except (ValueError, KeyError, OSError) as exc:
            msg = f"volume {volume_id!r}: stored data failed to read or its checksum ({exc})"
            self._mark(volume_id, msg)
            raise CorruptVolume(msg) from None
        want = info.shape + (info.params.channels,)
        if (
            values.shape != want
            or alpha.shape != info.shape
            or alpha.dtype != np.float32
            or str(values.dtype) != info.dtype
        ):
            msg = (
                f"volume {volume_id!r}: arrays {values.dtype}{values.shape} / "
                f"{alpha.dtype}{alpha.shape} disagree with the metadata"
            )
            self._mark(volume_id, msg)
            raise CorruptVolume(msg)
        return ShareVolume(info.params, info.x, values, alpha, info.spacing, info.origin, volume_id)

    def _mark(self, volume_id: str, why: str) -> None:
        with self._mutex:
            if volume_id in self._infos:
                self._damaged[volume_id] = why

    def check(self, volume_id: str) -> None:
        """Raise :class:`CorruptVolume` if the volume was found damaged or a chunk is missing
        or truncated now (a cheap ``stat`` of every indexed file)."""
        info = self.info(volume_id)
        with self._mutex:
            why = self._damaged.get(volume_id)
        if why is not None:
            raise CorruptVolume(why)
        try:
            check_index(self.root / "volumes" / info.volume_id, volume_id, full=False)
        except CorruptVolume as exc:
            self._mark(volume_id, str(exc))
            raise

    def unavailable(self) -> dict[str, str]:
        """Committed volumes that cannot be served now: id -> why (see :meth:`check`)."""
        out = dict(self.skipped)
        for vid in self.ids():
            try:
                self.check(vid)
            except CorruptVolume as exc:
                out[vid] = str(exc)
            except VolumeNotFound:
                pass
        return out

    # -- changes ------------------------------------------------------------------------

    def temp_path(self, suffix: str = "") -> Path:
        """A fresh path under tmp/ (removed on the next open if left behind)."""
        return self.root / "tmp" / f"{secrets.token_hex(8)}{suffix}"

    def commit(
        self,
        sv: ShareVolume,
        *,
        upload_sha256: str = "",
        upload_bytes: int = 0,
        replace: bool = False,
        sharing_nonce: str = "",
    ) -> VolumeInfo:
        """Write ``sv`` under tmp/, then make it visible atomically under volumes/<id>.

        Raises :class:`StoreFull` (nothing left behind) when the disk is full.
        """
        vid = check_volume_id(sv.volume_id)
        if vid in self and not replace:
            raise VolumeExists(
                f"volume {vid!r} is already stored (share {self.info(vid).x}); "
                "delete it first or upload with replace"
            )
        values = np.ascontiguousarray(sv.values)
        nz, ny, nx = sv.shape
        slab = max(1, min(nz, CHUNK_BYTES // max(1, values[0].nbytes)))
        info = VolumeInfo(
            vid,
            int(sv.x),
            sv.params,
            (nz, ny, nx),
            _triple(sv.spacing, float),
            _triple(sv.origin, float),
            str(values.dtype),
            upload_sha256,
            int(upload_bytes),
            time.time(),
            sharing_nonce,
        )
        tmp = self.temp_path(".zarr")
        try:
            write_volume(tmp, info, values, np.ascontiguousarray(sv.alpha, np.float32), slab)
            write_index(tmp)
            if self.fsync:
                _fsync_tree(tmp)
            self._publish(tmp, vid, replace)
        except OSError as exc:
            if exc.errno == errno.ENOSPC:
                raise StoreFull(
                    f"no space left on the datacenter's disk for volume {vid!r} "
                    f"({values.nbytes >> 20} MiB); nothing was stored"
                ) from None
            raise
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        with self._mutex:
            self._infos[vid] = info
            self._damaged.pop(vid, None)
        return info

    def _publish(self, tmp: Path, vid: str, replace: bool) -> None:
        final = self.root / "volumes" / vid
        with self._mutex:
            old = None
            if final.exists():
                if not replace:
                    raise VolumeExists(f"volume {vid!r} is already stored")
                old = self.root / "trash" / f"{vid}~replaced-{secrets.token_hex(4)}"
                os.replace(final, old)
            os.replace(tmp, final)
            if self.fsync:
                _fsync_dir(final.parent)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def delete(self, volume_id: str) -> VolumeInfo:
        """Remove a committed volume (it disappears atomically, the files follow)."""
        info = self.info(volume_id)
        gone = self.root / "trash" / f"{volume_id}~deleted-{secrets.token_hex(4)}"
        with self._mutex:
            os.replace(self.root / "volumes" / volume_id, gone)
            self._infos.pop(volume_id, None)
            self._damaged.pop(volume_id, None)
            if self.fsync:
                _fsync_dir(self.root / "volumes")
        shutil.rmtree(gone, ignore_errors=True)
        return info


def write_volume(
    path: Path, info: VolumeInfo, values: np.ndarray, alpha: np.ndarray, slab: int
) -> None:
    """The Zarr v3 group of one share volume (raw chunks with crc32c) at ``path``."""
    import zarr
    from zarr.codecs import BytesCodec, Crc32cCodec

    nz, ny, nx = info.shape
    g = zarr.open_group(
        str(path), mode="w", zarr_format=3, attributes={"sharecast": info.to_dict()}
    )
    for name, arr, chunks in (
        ("values", values, (slab, ny, nx, values.shape[3])),
        ("alpha", alpha, (slab, ny, nx)),
    ):
        z = g.create_array(
            name,
            shape=arr.shape,
            chunks=chunks,
            dtype=arr.dtype,
            serializer=BytesCodec(),
            compressors=[Crc32cCodec()],
            fill_value=0,
        )
        z[...] = arr
