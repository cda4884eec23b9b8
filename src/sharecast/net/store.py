"""The datacenter's share store: Zarr v3 on disk, chunks = bricks, an index of every file
with its SHA-256, atomic commits.

Layout under the store root::

    LOCK                  fcntl lock file: one datacenter process per store
    volumes/<id>/         a committed share volume, a Zarr v3 group whose attributes hold
        zarr.json         {"sharecast": meta} (format, version 2, id, x, scheme parameters,
                          shape, spacing, origin, dtype, brick size, present bricks, opacity
                          dtype, sha256 and size of the upload)
        values/           (nz, ny, nx, C) share values, one chunk per brick (B, B, B, C),
                          only the present bricks written (crc32c per chunk)
        alpha/            (nz, ny, nx) opacity, uint8 u = 255·A (exact: float32(u)/255
                          is the float32 opacity) or float32, chunks as values
        occupancy/        (nbz, nby, nbx) bool: which bricks are present (public, one chunk)
        pool_occupancy/   the same for the 16³ bricks the loader holds in memory
                          (:data:`POOL_BRICK`; bricks of B > 16 only), made at ingest
        skip_fine/        float32 block-maximum opacity of 8-cell blocks (empty-space
        skip_coarse/      skipping) and of 32-cell blocks, made brick by brick at ingest
        index.json        every other file of the volume with its size and SHA-256
    tmp/                  uploads being received and volumes being written (never listed)
    tmp/resume/<id>~<sha256>.part   an interrupted upload's received bytes, kept for
                          ``publish --resume`` (:meth:`ShareStore.partial_path`)
    trash/                replaced or deleted volumes on their way out

Bricks follow :class:`sharecast.volume.BrickGrid` (B = 64 by default, C-order numbers);
a brick is present when some voxel within one voxel of it has opacity > 0. Absent bricks
are never written, and a chunk missing from the index *is* absent: the renderer reads it as
colour 0 and opacity 0, which is exact (:mod:`sharecast.volume.bricks`). A chunk the index
lists but the disk lacks is damage, never zeros.

Version 1 volumes (written before bricks: chunks of whole z-slabs, float32 opacity, no
occupancy) stay readable: :meth:`ShareStore.migrate` rewrites one as version 2 brick slab
by brick slab (one 64-row slab in memory at a time) and the lazy loader does so on first
use, keeping its upload digest.

A volume is written completely under ``tmp/``, every file fsynced, then moved into
``volumes/`` with one ``rename(2)``: a reader, and a datacenter restarted after a crash,
sees all of it or nothing. Replacing renames the old directory into ``trash/`` first; if the
process dies between the two renames, :class:`ShareStore` puts the old one back on open.
Leftovers in ``tmp/`` (an interrupted upload) are removed on open, except the partial
uploads kept for resuming under ``tmp/resume/`` (removed after ``RESUME_KEEP_S``).

Volume ids are checked against ``[A-Za-z0-9][A-Za-z0-9._-]{0,63}`` (the wire format's rule)
before any path is built, so no id can leave ``volumes/``.

Integrity: ``index.json`` (``{"format": "sharecast-store-index", "version": 1, "files":
{"values/c/0/0/0/0": {"size": 6291460, "sha256": "..."}, ...}}``) lists every file of the
volume. Zarr reads a missing chunk as its fill value (zeros) without complaint, so the store
never relies on it: :meth:`ShareStore.check` (cheap: every listed file present with its
size) runs before each use and for ``/v1/health``; every brick the lazy loader reads
(:class:`BrickReader`) has its SHA-256 verified against the index, and every listed
present brick must be in the index. A missing, truncated or altered file makes the volume
unavailable (:class:`CorruptVolume`: 503 naming the volume), never zeros. A full disk while
writing (ENOSPC) removes the partial copy and raises :class:`StoreFull` (507).
Values are stored raw (no compression): SR-MPVR shares are uniform mod q and do not compress,
and raw chunks read back at disk speed.

**Held in memory** (:class:`VolumeInfo` ``pool_brick``, ``pool_present``, ``packed``): the
loader keeps the present bricks a view needs in a brick pool of **16³** bricks
(:data:`POOL_BRICK`), cutting each stored B³ chunk into its 16³ sub-bricks and holding only
those present by the same rule at 16³ (``pool_occupancy``, computed from the opacity brick
by brick at ingest: :meth:`sharecast.volume.BrickGrid.mark_box`, exact). Smaller bricks
hug the opaque region: the 512³ CT's present 32³ bricks are 56 % voxels with opacity > 0,
its present 16³ bricks 70 % (``benchmarks/large_volume.py``). SR-MPVR values with q ≤ 2^42
(the default q) are held packed, three shares in two int64 words
(:mod:`sharecast.render.packing`): 17 bytes per held voxel instead of 25.
"""

from __future__ import annotations

import dataclasses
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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..render import Geometry
from ..render._skip import block_grid_shape, block_max_into
from ..render.bricks import exact_u8
from ..render.packing import WORDS, packable
from ..render.raycast import DEFAULT_BLOCK_SHIFT, DEFAULT_COARSE_SHIFT
from ..schemes import ParameterError, SchemeParams, ShareVolume, get_scheme
from ..volume.bricks import BRICK, BrickGrid, BrickIndex
from .errors import (
    CorruptVolume,
    InvalidVolumeId,
    StoreFull,
    StoreLocked,
    VolumeExists,
    VolumeNotFound,
)

FORMAT = "sharecast-share-volume"
VERSION = 2
#: record versions this store reads (1: dense z-slab chunks, float32 opacity)
VERSIONS = (1, 2)
INDEX = "index.json"
INDEX_FORMAT = "sharecast-store-index"
_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
#: target bytes per stored chunk of a version-1 volume (whole z-slabs)
CHUNK_BYTES = 8 << 20
#: seconds a partial upload is kept for resuming
RESUME_KEEP_S = 7 * 24 * 3600.0
#: edge of the bricks a datacenter holds in memory (stored chunks of a larger B are cut)
POOL_BRICK = 16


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
    #: brick edge B (version 2); 0: a version-1 volume (dense z-slab chunks)
    brick_size: int = 0
    #: present bricks (version 2)
    present: int = 0
    #: stored opacity: "uint8" (u = 255·A exactly) or "float32"
    alpha_dtype: str = "float32"
    #: edge of the bricks held in memory (module doc); 0: the stored brick size (a volume
    #: stored before ``pool_occupancy`` existed, or one of bricks ≤ 16)
    pool_brick: int = 0
    #: present bricks at ``pool_brick`` (0 where it is 0)
    pool_present: int = 0

    @property
    def held_brick(self) -> int:
        """Edge of the bricks the loader holds: ``pool_brick``, else ``brick_size``."""
        return self.pool_brick or self.brick_size

    @property
    def held_present(self) -> int:
        """How many of those bricks are present."""
        return self.pool_present if self.pool_brick else self.present

    @property
    def packed(self) -> bool:
        """Whether the loader holds the values packed (SR-MPVR int64 shares, q ≤ 2^42)."""
        q = getattr(self.params, "q", 0)
        return self.dtype == "int64" and packable(int(q), self.params.channels)

    @property
    def brick_bytes(self) -> int:
        """Memory of one held brick (values + opacity), 0 for a version-1 volume."""
        b = self.held_brick
        cols = WORDS if self.packed else self.params.channels
        per = cols * np.dtype(self.dtype).itemsize + np.dtype(self.alpha_dtype).itemsize
        return b**3 * per

    @property
    def nbytes(self) -> int:
        """In-memory size when every present brick is held (a version-1 volume: values
        + float32 opacity of every voxel)."""
        if self.brick_size:
            return self.held_present * self.brick_bytes
        n = int(np.prod(self.shape))
        return n * self.params.channels * np.dtype(self.dtype).itemsize + 4 * n

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION if self.brick_size else 1,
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
            **(
                {
                    "brick_size": self.brick_size,
                    "present": self.present,
                    "alpha_dtype": self.alpha_dtype,
                }
                if self.brick_size
                else {}
            ),
            **(
                {"pool_brick": self.pool_brick, "pool_present": self.pool_present}
                if self.pool_brick
                else {}
            ),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> VolumeInfo:
        if d.get("format") != FORMAT or d.get("version") not in VERSIONS:
            raise ValueError(
                f"not a {FORMAT} v1/v2 record: {d.get('format')!r} v{d.get('version')!r}"
            )
        v2 = d["version"] == 2
        alpha_dtype = str(np.dtype(d.get("alpha_dtype", "float32")))
        if alpha_dtype not in ("uint8", "float32"):
            raise ValueError(f"stored opacity must be uint8 or float32, got {alpha_dtype}")
        brick = int(d["brick_size"]) if v2 else 0
        if v2 and (brick < 2 or brick & (brick - 1)):
            raise ValueError(f"brick size must be a power of two, got {brick}")
        pool = int(d.get("pool_brick", 0)) if v2 else 0
        if pool and (pool < 2 or pool & (pool - 1) or pool >= brick):
            raise ValueError(f"held brick size must be a power of two below {brick}, got {pool}")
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
            brick,
            int(d["present"]) if v2 else 0,
            alpha_dtype,
            pool,
            int(d.get("pool_present", 0)) if pool else 0,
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
        resume = self.root / "tmp" / "resume"
        for d in (self.root / "tmp").iterdir():
            if d == resume:
                continue
            if d.is_dir():
                shutil.rmtree(d, ignore_errors=True)
            else:
                d.unlink(missing_ok=True)
        # partial uploads are kept for resuming, until they expire
        for f in resume.iterdir() if resume.is_dir() else ():
            if not f.name.endswith(".part") or time.time() - f.stat().st_mtime > RESUME_KEEP_S:
                f.unlink(missing_ok=True)
        if resume.is_dir() and not any(resume.iterdir()):
            resume.rmdir()  # no partial upload kept: nothing left in tmp/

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
        """Read a committed share volume whole, as a dense :class:`ShareVolume` (every
        chunk's SHA-256 verified; absent bricks as 0, opacity as float32). The datacenter
        itself loads bricks lazily (:meth:`reader`); this is for tools and tests."""
        info = self.info(volume_id)
        if info.brick_size:
            return self._load_bricked(info)
        return self._load_v1(info)

    def _load_bricked(self, info: VolumeInfo) -> ShareVolume:
        r = self.reader(info.volume_id)
        nz, ny, nx = info.shape
        values = np.zeros((nz, ny, nx, info.params.channels), dtype=info.dtype)
        alpha = np.zeros((nz, ny, nx), dtype=np.float32)
        for idx in r.grid.present_indices(r.occupancy):
            v, a = r.read(idx)
            sl = r.grid.slices(idx)
            ez, ey, ex = r.grid.brick_shape(idx)
            values[sl] = v[:ez, :ey, :ex]
            alpha[sl] = _as_float_alpha(a[:ez, :ey, :ex])
        return ShareVolume(
            info.params, info.x, values, alpha, info.spacing, info.origin, info.volume_id
        )

    def _load_v1(self, info: VolumeInfo) -> ShareVolume:
        import zarr

        volume_id = info.volume_id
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

    def _register(self, info: VolumeInfo) -> None:
        with self._mutex:
            self._infos[info.volume_id] = info
            self._damaged.pop(info.volume_id, None)

    def partial_path(self, volume_id: str, upload_sha256: str) -> Path:
        """Where an interrupted upload of ``volume_id`` with that full-body SHA-256 keeps
        its received bytes (``tmp/resume/<id>~<sha256>.part``)."""
        if not re.fullmatch(r"[0-9a-f]{64}", upload_sha256):
            raise ValueError("upload digest must be 64 lower-case hex digits")
        return self.root / "tmp" / "resume" / f"{check_volume_id(volume_id)}~{upload_sha256}.part"

    def drop_partials(self, volume_id: str) -> int:
        """Remove every kept partial upload of ``volume_id``; how many there were."""
        resume = self.root / "tmp" / "resume"
        gone = 0
        for f in resume.glob(f"{check_volume_id(volume_id)}~*.part") if resume.is_dir() else ():
            f.unlink(missing_ok=True)
            gone += 1
        return gone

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
        brick_size: int = BRICK,
    ) -> VolumeInfo:
        """Write the present bricks of a dense ``sv`` under tmp/, then make the volume
        visible atomically under volumes/<id> (:class:`VolumeWriter`).

        Raises :class:`StoreFull` (nothing left behind) when the disk is full.
        """
        vid = check_volume_id(sv.volume_id)
        self._refuse_existing(vid, replace)
        values = sv.values if sv.values.ndim == 4 else sv.values[..., None]
        u8 = exact_u8(sv.alpha)
        alpha = u8 if u8 is not None else np.asarray(sv.alpha, dtype=np.float32)
        w = self.writer(
            volume_id=vid,
            x=int(sv.x),
            params=sv.params,
            shape=sv.shape,
            spacing=sv.spacing,
            origin=sv.origin,
            dtype=values.dtype,
            alpha_dtype=alpha.dtype,
            sharing_nonce=sharing_nonce,
            brick_size=brick_size,
        )
        try:
            occ = w.grid.occupancy(alpha)
            if not get_scheme(sv.params.scheme).pre_classified:
                occ[...] = True  # no opacity (X-ray): every voxel counts, never sparse
            for idx in w.grid.present_indices(occ):
                sl = w.grid.slices(idx)
                w.put(idx, values[sl], alpha[sl])
            return w.commit(upload_sha256=upload_sha256, upload_bytes=upload_bytes, replace=replace)
        finally:
            w.abort()

    def _refuse_existing(self, vid: str, replace: bool) -> None:
        if vid in self and not replace:
            raise VolumeExists(
                f"volume {vid!r} is already stored (share {self.info(vid).x}); "
                "delete it first or upload with replace"
            )

    def writer(
        self,
        *,
        volume_id: str,
        x: int,
        params: SchemeParams,
        shape: tuple[int, int, int],
        spacing: tuple[float, float, float],
        origin: tuple[float, float, float],
        dtype: Any,
        alpha_dtype: Any = np.uint8,
        sharing_nonce: str = "",
        brick_size: int = BRICK,
    ) -> VolumeWriter:
        """A :class:`VolumeWriter` for a new version-2 volume (bricks written as they come)."""
        info = VolumeInfo(
            check_volume_id(volume_id),
            int(x),
            params,
            _triple(shape, int),
            _triple(spacing, float),
            _triple(origin, float),
            str(np.dtype(dtype)),
            "",
            0,
            time.time(),
            sharing_nonce,
            int(brick_size),
            0,
            str(np.dtype(alpha_dtype)),
        )
        return VolumeWriter(self, info)

    def reader(self, volume_id: str) -> BrickReader:
        """The lazy brick reader of a committed volume (a version-1 volume is migrated
        first); :class:`CorruptVolume` if its index or occupancy is damaged."""
        info = self.info(volume_id)
        if not info.brick_size:
            info = self.migrate(volume_id)
        path = self.root / "volumes" / volume_id
        try:
            check_index(path, volume_id, full=False)
            return BrickReader(path, info, self._mark)
        except CorruptVolume as exc:
            self._mark(volume_id, str(exc))
            raise

    def migrate(self, volume_id: str, brick_size: int = BRICK) -> VolumeInfo:
        """Rewrite a version-1 volume as version 2 (present bricks only), one slab of
        ``brick_size`` z-rows in memory at a time; the upload digest is kept."""
        import zarr

        info = self.info(volume_id)
        if info.brick_size:
            return info
        path = self.root / "volumes" / volume_id
        try:
            check_index(path, volume_id, full=True)
            g = zarr.open_group(str(path), mode="r")
            zv, za = g["values"], g["alpha"]
        except CorruptVolume as exc:
            self._mark(volume_id, str(exc))
            raise
        except (OSError, ValueError, KeyError) as exc:
            raise CorruptVolume(f"volume {volume_id!r}: unreadable ({exc})") from None
        nz = info.shape[0]
        grid = BrickGrid(info.shape, brick_size)
        occ = np.zeros(grid.counts, dtype=np.bool_)
        alpha_dtype: Any = np.uint8
        for z0 in range(0, nz, brick_size):  # pass 1: occupancy, and is opacity k/255?
            a = np.asarray(za[z0 : z0 + brick_size])  # type: ignore[index]
            occ |= grid.occupancy_of_slab(a, z0)
            if alpha_dtype is np.uint8 and exact_u8(a) is None:
                alpha_dtype = np.float32
        if not get_scheme(info.params.scheme).pre_classified:
            occ[...] = True  # no opacity (X-ray): never sparse
        w = self.writer(
            volume_id=volume_id,
            x=info.x,
            params=info.params,
            shape=info.shape,
            spacing=info.spacing,
            origin=info.origin,
            dtype=info.dtype,
            alpha_dtype=alpha_dtype,
            sharing_nonce=info.sharing_nonce,
            brick_size=brick_size,
        )
        try:
            for bz in range(grid.counts[0]):  # pass 2: one slab of bricks at a time
                if not occ[bz].any():
                    continue
                z0 = bz * brick_size
                a = np.asarray(za[z0 : z0 + brick_size])  # type: ignore[index]
                v = np.asarray(zv[z0 : z0 + brick_size])  # type: ignore[index]
                for by, bx in zip(*np.nonzero(occ[bz]), strict=True):
                    _, ys, xs = grid.slices((bz, int(by), int(bx)))
                    w.put((bz, int(by), int(bx)), v[:, ys, xs], a[:, ys, xs])
            return w.commit(
                upload_sha256=info.upload_sha256, upload_bytes=info.upload_bytes, replace=True
            )
        finally:
            w.abort()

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


def _as_float_alpha(a: np.ndarray) -> np.ndarray:
    if a.dtype == np.uint8:
        out: np.ndarray = a.astype(np.float32) / np.float32(255)
        return out
    return np.asarray(a, dtype=np.float32)


def _chunk_key(name: str, index: BrickIndex, channels: bool) -> str:
    bz, by, bx = index
    return f"{name}/c/{bz}/{by}/{bx}" + ("/0" if channels else "")


def _create(g: Any, name: str, shape: tuple[int, ...], chunks: tuple[int, ...], dtype: Any) -> Any:
    from zarr.codecs import BytesCodec, Crc32cCodec

    return g.create_array(
        name,
        shape=shape,
        chunks=chunks,
        dtype=dtype,
        serializer=BytesCodec(),
        compressors=[Crc32cCodec()],
        fill_value=0,
        config={"write_empty_chunks": True},
    )


class VolumeWriter:
    """A version-2 volume being written under tmp/ brick by brick (:meth:`put`), made
    visible by :meth:`commit`; :meth:`abort` (also after a commit: then a no-op) removes
    what was written. Memory: one brick at a time plus the skip grids."""

    def __init__(self, store: ShareStore, info: VolumeInfo) -> None:
        import zarr

        self.store = store
        self.info = info
        self.grid = BrickGrid(info.shape, info.brick_size)
        self.path = store.temp_path(".zarr")
        self.occupancy = np.zeros(self.grid.counts, dtype=np.bool_)
        # the 16³ bricks the loader will hold (module doc), where the stored ones are larger
        self.pool_grid = BrickGrid(info.shape, POOL_BRICK) if info.brick_size > POOL_BRICK else None
        self.pool_occupancy = np.zeros(
            self.pool_grid.counts if self.pool_grid else (0, 0, 0), dtype=np.bool_
        )
        self.fine = np.zeros(block_grid_shape(info.shape, DEFAULT_BLOCK_SHIFT), np.float32)
        self.coarse = np.zeros(block_grid_shape(info.shape, DEFAULT_COARSE_SHIFT), np.float32)
        b, c = info.brick_size, info.params.channels
        try:
            self._g = zarr.open_group(str(self.path), mode="w", zarr_format=3)
            self._values = _create(self._g, "values", info.shape + (c,), (b, b, b, c), info.dtype)
            self._alpha = _create(self._g, "alpha", info.shape, (b, b, b), info.alpha_dtype)
        except OSError as exc:
            self.abort()
            raise _full(exc, info.volume_id) from None
        self._done = False

    def put(self, index: BrickIndex, values: np.ndarray, alpha: np.ndarray) -> None:
        """Write present brick ``index``: ``values`` (bz, by, bx, C) in the volume's dtype
        and ``alpha`` (bz, by, bx) (uint8, or float32 where the volume stores float32)."""
        sl = self.grid.slices(index)
        want = self.grid.brick_shape(index)
        v = np.asarray(values)
        v = v.reshape(want + (-1,)) if v.ndim == 3 else v
        a = np.asarray(alpha)
        if v.shape != want + (self.info.params.channels,) or a.shape != want:
            raise ValueError(f"brick {index} must be {want}, got {v.shape} / {a.shape}")
        if self.info.alpha_dtype == "uint8" and a.dtype != np.uint8:
            u8 = exact_u8(a)
            if u8 is None:
                raise ValueError("this volume stores uint8 opacity: every alpha must be k/255")
            a = u8
        try:
            write_brick(self, sl, v, a)
        except OSError as exc:
            self.abort()
            raise _full(exc, self.info.volume_id) from None
        origin = (sl[0].start, sl[1].start, sl[2].start)
        block_max_into(self.fine, a, origin, self.info.shape, DEFAULT_BLOCK_SHIFT)
        block_max_into(self.coarse, a, origin, self.info.shape, DEFAULT_COARSE_SHIFT)
        if self.pool_grid is not None:
            self.pool_grid.mark_box(self.pool_occupancy, a, origin)
        self.occupancy[index] = True

    def commit(
        self, *, upload_sha256: str = "", upload_bytes: int = 0, replace: bool = False
    ) -> VolumeInfo:
        """Write occupancy, skip grids, metadata and index, fsync, and publish atomically."""
        info = dataclasses.replace(
            self.info,
            upload_sha256=upload_sha256,
            upload_bytes=int(upload_bytes),
            present=int(self.occupancy.sum()),
            created=time.time(),
            pool_brick=POOL_BRICK if self.pool_grid is not None else 0,
            pool_present=int(self.pool_occupancy.sum()) if self.pool_grid is not None else 0,
        )
        vid = info.volume_id
        arrays = [
            ("occupancy", self.occupancy),
            ("skip_fine", self.fine),
            ("skip_coarse", self.coarse),
        ]
        if self.pool_grid is not None:
            arrays.append(("pool_occupancy", self.pool_occupancy))
        try:
            for name, arr in arrays:
                _create(self._g, name, arr.shape, arr.shape, arr.dtype)[...] = arr
            self._g.attrs["sharecast"] = info.to_dict()
            write_index(self.path)
            if self.store.fsync:
                _fsync_tree(self.path)
            self.store._refuse_existing(vid, replace)
            self.store._publish(self.path, vid, replace)
        except OSError as exc:
            self.abort()
            raise _full(exc, vid) from None
        self._done = True
        self.store._register(info)
        return info

    def abort(self) -> None:
        if self.path.exists():
            shutil.rmtree(self.path, ignore_errors=True)


def write_brick(
    w: VolumeWriter, sl: tuple[slice, slice, slice], v: np.ndarray, a: np.ndarray
) -> None:
    """Write one brick's chunks (values and opacity) of the volume ``w`` is writing."""
    w._values[sl] = v.astype(w.info.dtype, copy=False)
    w._alpha[sl] = a.astype(w.info.alpha_dtype, copy=False)


def _full(exc: OSError, vid: str) -> OSError | StoreFull:
    if exc.errno == errno.ENOSPC:
        return StoreFull(
            f"no space left on the datacenter's disk for volume {vid!r}; nothing was stored"
        )
    return exc


class BrickReader:
    """Reads one committed version-2 volume brick by brick, every file's SHA-256 checked
    against the volume's index (a listed file that is missing or altered, or a present
    brick the index does not list, is :class:`CorruptVolume`)."""

    def __init__(
        self, path: Path, info: VolumeInfo, mark: Callable[[str, str], None] | None = None
    ) -> None:
        self.path = path
        self.info = info
        self._mark = mark
        self.grid = BrickGrid(info.shape, info.brick_size)
        vid = info.volume_id
        try:
            self.files: dict[str, dict[str, Any]] = json.loads((path / INDEX).read_text())["files"]
        except FileNotFoundError:
            raise VolumeNotFound(f"volume {vid!r} was deleted") from None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise CorruptVolume(f"volume {vid!r}: unreadable chunk index ({exc})") from None
        occ = self._small("occupancy", np.bool_, self.grid.counts)
        self.occupancy: np.ndarray = occ
        if int(occ.sum()) != info.present:
            raise CorruptVolume(
                f"volume {vid!r}: {int(occ.sum())} present bricks stored, {info.present} recorded"
            )
        for idx in self.grid.present_indices(occ):
            for key in (_chunk_key("values", idx, True), _chunk_key("alpha", idx, False)):
                if key not in self.files:
                    raise CorruptVolume(f"volume {vid!r}: present brick {idx} lacks {key}")
        self.pool_grid = BrickGrid(info.shape, info.held_brick)
        self.pool_occupancy = occ
        if info.pool_brick:
            sub = self._small("pool_occupancy", np.bool_, self.pool_grid.counts)
            r = info.brick_size // info.pool_brick
            parent = np.flatnonzero(sub.reshape(-1))
            pz, py, px = np.unravel_index(parent, sub.shape)
            if int(sub.sum()) != info.pool_present or not occ[pz // r, py // r, px // r].all():
                raise CorruptVolume(
                    f"volume {vid!r}: its {info.pool_brick}³ brick occupancy disagrees with "
                    "its record or with the stored bricks"
                )
            self.pool_occupancy = sub
        self.fine = self._small(
            "skip_fine", np.float32, block_grid_shape(info.shape, DEFAULT_BLOCK_SHIFT)
        )
        self.coarse = self._small(
            "skip_coarse", np.float32, block_grid_shape(info.shape, DEFAULT_COARSE_SHIFT)
        )

    @property
    def geometry(self) -> Geometry:
        return Geometry(self.info.shape, self.info.spacing, self.info.origin)

    def _bytes(self, rel: str) -> bytes:
        try:
            return self._verified(rel)
        except CorruptVolume as exc:
            if self._mark is not None:  # the store keeps it unavailable from now on
                self._mark(self.info.volume_id, str(exc))
            raise

    def _verified(self, rel: str) -> bytes:
        vid = self.info.volume_id
        want = self.files.get(rel)
        if want is None:
            raise CorruptVolume(f"volume {vid!r}: {rel} is not in its index")
        try:
            data = (self.path / rel).read_bytes()
        except FileNotFoundError:
            if not self.path.exists():
                raise VolumeNotFound(f"volume {vid!r} was deleted") from None
            raise CorruptVolume(f"volume {vid!r}: stored chunk {rel} is missing") from None
        except OSError as exc:
            raise CorruptVolume(f"volume {vid!r}: stored chunk {rel} unreadable ({exc})") from None
        if len(data) != want["size"] or hashlib.sha256(data).hexdigest() != want["sha256"]:
            raise CorruptVolume(f"volume {vid!r}: stored chunk {rel} was altered or truncated")
        return data

    def _chunk(self, rel: str, dtype: Any, shape: tuple[int, ...]) -> np.ndarray:
        """A raw Zarr v3 chunk (little-endian bytes, 4-byte crc32c trailer)."""
        data = self._bytes(rel)
        dt = np.dtype(dtype).newbyteorder("<")
        n = int(np.prod(shape)) * dt.itemsize
        if len(data) != n + 4:
            raise CorruptVolume(f"volume {self.info.volume_id!r}: chunk {rel} has a wrong size")
        return np.frombuffer(data, dtype=dt, count=int(np.prod(shape))).reshape(shape)

    def _small(self, name: str, dtype: Any, shape: tuple[int, ...]) -> np.ndarray:
        key = f"{name}/c/" + "/".join("0" for _ in shape)
        return self._chunk(key, dtype, shape).astype(dtype)

    def read(self, index: BrickIndex) -> tuple[np.ndarray, np.ndarray]:
        """Brick ``index``: values (B, B, B, C) and opacity (B, B, B), padded at the edges."""
        b, c = self.info.brick_size, self.info.params.channels
        v = self._chunk(_chunk_key("values", index, True), self.info.dtype, (b, b, b, c))
        a = self._chunk(_chunk_key("alpha", index, False), self.info.alpha_dtype, (b, b, b))
        return v, a
