"""The datacenter itself, without HTTP: store, loaded volumes, render and upload work.

:class:`Datacenter` is what :mod:`.app` serves. The checks that need no loaded volume
(:meth:`Datacenter.plan_render`: volume known, manifest expectations, image and ray-length
caps) run on the event loop before a request is queued; the heavy work
(:meth:`Datacenter.render_bytes`, :meth:`Datacenter.ingest`) runs in the bounded pools of
:mod:`.pool`. Refusals are :class:`~.errors.Refused` with an HTTP status and a message.

Binding (issue 9.5): an upload's sharing nonce (the share volume header's, which must equal
the URL's ``sharing_nonce`` when both are given) is stored with the volume; every share
image rendered from it carries that nonce and the view hash of the request's camera and
step in its wire header, so a client can refuse images of another sharing or view.
"""

from __future__ import annotations

import dataclasses
import mmap
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import wire
from ..classify import RGBAVolume
from ..render import (
    DEFAULT_OPTIONS,
    Camera,
    Geometry,
    PreparedOpacity,
    ViewOptions,
    max_samples_per_ray,
    resolve_step,
)
from ..render.bricks import BrickPool, bricked
from ..render.packing import packable
from ..schemes import (
    ParameterError,
    SchemeParams,
    ShareVolume,
    get_scheme,
    render_share,
    schemes,
    share_volume,
)
from ..schemes.files import decode_volume, encode_volume, params_from_header
from ..volume.bricks import BrickIndex
from .errors import CorruptVolume, Refused
from .models import RenderRequest
from .pool import Admission, WorkerPool
from .store import BrickReader, ShareStore, VolumeInfo
from .tamper import Tamperer
from .wireio import encode_image


@dataclass(frozen=True)
class Limits:
    """Caps that keep any request from crashing the process or exhausting its memory."""

    max_upload_bytes: int = 4 << 30
    max_image: int = 2048  # pixels per side (so at most 2048² per image)
    max_samples: int = 16384  # samples per ray
    max_json_bytes: int = 64 << 10
    max_pending_renders: int = 8
    max_pending_uploads: int = 2
    queue_wait_s: float = 30.0
    cache_bytes: int = 4 << 30  # loaded bricks kept in memory (--cache-mb, LRU)
    #: one request's cost cap: pixels × samples per ray (2048² pixels × 1024 samples)
    max_render_cost: int = 2048 * 2048 * 1024
    #: all admitted renders' cost together (running + queued)
    max_queued_cost: int = 4 * 2048 * 2048 * 1024
    #: renders one client key may have admitted at once
    per_client_renders: int = 2

    def __post_init__(self) -> None:
        for name in (
            "max_upload_bytes",
            "max_image",
            "max_samples",
            "max_json_bytes",
            "max_pending_renders",
            "max_pending_uploads",
            "cache_bytes",
            "max_render_cost",
            "max_queued_cost",
            "per_client_renders",
        ):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1")
        if not self.queue_wait_s > 0:
            raise ValueError("queue_wait_s must be > 0")


@dataclass(frozen=True)
class Loaded:
    """A share volume ready to render: its brick pool (``sv.values`` / ``sv.alpha``, with
    ``sv.grid_shape``), the prepared opacity reading that pool, and the metadata."""

    sv: ShareVolume
    prepared: PreparedOpacity
    info: VolumeInfo


@dataclass(frozen=True)
class RenderPlan:
    """A validated render request."""

    volume_id: str
    camera: Camera
    step: float | None
    opacity: bool
    view_id: str | None
    nonce: bytes | None
    cost: int = 0
    options: ViewOptions = DEFAULT_OPTIONS


class CacheTooSmall(Refused):
    """A frame needs more present bricks loaded than ``--cache-mb`` allows (507)."""


class Resident:
    """The loaded part of one stored volume: a brick pool of at most ``slots`` held bricks
    (least recently used reused first) read lazily through the store's
    :class:`~.store.BrickReader`, and the skip grids of the whole volume.

    The pool holds bricks of ``info.held_brick`` (16³ where the store's are larger: each
    stored chunk read is cut into its present 16³ bricks, :mod:`.store`), SR-MPVR values
    packed where ``info.packed`` (17 bytes per held voxel)."""

    def __init__(self, reader: BrickReader, slots: int) -> None:
        info = reader.info
        self.info = info
        self.reader = reader
        self.grid = reader.pool_grid  # the held bricks
        self.ratio = info.brick_size // info.held_brick  # held bricks per stored one, per axis
        self.present = np.flatnonzero(reader.pool_occupancy.reshape(-1))
        self.pool = BrickPool(
            reader.geometry,
            slots=max(1, min(int(slots), len(self.present))),
            channels=info.params.channels,
            dtype=np.dtype(info.dtype),
            alpha_dtype=np.dtype(info.alpha_dtype),
            size=info.held_brick,
            fine=reader.fine,
            coarse=reader.coarse,
            packed=info.packed,
        )
        self.lru: OrderedDict[int, int] = OrderedDict()  # flat brick -> slot, oldest first
        self.free = list(range(self.pool.slots - 1, -1, -1))
        self.lock = threading.Lock()

    @property
    def loaded_bytes(self) -> int:
        return len(self.lru) * self.pool.brick_bytes

    def needed(self, options: ViewOptions) -> np.ndarray:
        """Present held bricks (flat numbers) a view can touch: those meeting the crop box
        grown to whole cells (a sample at p reads voxels ⌊p⌋ … ⌊p⌋ + 1)."""
        info = self.info
        box = options.index_box(info.shape, info.spacing, info.origin)
        if (box[0] > box[1]).any():
            return self.present[:0]
        b = info.held_brick
        lo = np.floor(box[0]).astype(np.int64) // b  # x, y, z
        hi = (np.floor(box[1]).astype(np.int64) + 1) // b
        bz, by, bx = np.unravel_index(self.present, self.grid.counts)
        keep = (
            (bx >= lo[0]) & (bx <= hi[0]) & (by >= lo[1]) & (by <= hi[1])
            & (bz >= lo[2]) & (bz <= hi[2])
        )  # fmt: skip
        out: np.ndarray = self.present[keep]
        return out

    def ensure(self, flats: np.ndarray) -> int:
        """Hold every brick of ``flats`` (they must fit the pool); returns how many stored
        chunks were read. Bricks not in ``flats`` are evicted oldest first."""
        want = {int(f) for f in flats}
        if len(want) > self.pool.slots:
            raise AssertionError("ensure() beyond the pool")  # pragma: no cover - caller checks
        for f in want & self.lru.keys():
            self.lru.move_to_end(f)
        missing = sorted(want - self.lru.keys())
        # the stored chunk of each missing held brick: read once for all of its bricks
        by_chunk: dict[BrickIndex, list[int]] = {}
        r = self.ratio
        for f in missing:
            z, y, x = self.grid.unflat(f)
            by_chunk.setdefault((z // r, y // r, x // r), []).append(f)
        b = self.info.held_brick
        for chunk, held in by_chunk.items():
            v, a = self.reader.read(chunk)
            for f in held:
                if not self.free:
                    old = next(k for k in self.lru if k not in want)
                    self.free.append(self.lru.pop(old))
                    self.pool.table[old] = -1
                slot = self.free.pop()
                idx = self.grid.unflat(f)
                sl = tuple(slice((i % r) * b, (i % r + 1) * b) for i in idx)
                self.pool.put(slot, idx, v[sl], a[sl])
                self.lru[f] = slot
        return len(by_chunk)

    def loaded(self, sharing_nonce: str) -> Loaded:
        info = self.info
        sv = ShareVolume(
            info.params,
            info.x,
            self.pool.values,
            self.pool.alpha,
            info.spacing,
            info.origin,
            info.volume_id,
            sharing_nonce,
            info.shape,
        )
        return Loaded(sv, self.pool.prepared, info)


class DenseResident(Resident):
    """A volume without opacity (the X-ray scheme): every voxel counts, so it is held
    whole as a dense volume (its store holds every brick)."""

    def __init__(self, store: ShareStore, reader: BrickReader) -> None:
        self.info = reader.info
        self.reader = reader
        self.grid = reader.grid
        self.present = np.flatnonzero(reader.occupancy.reshape(-1))
        self.lock = threading.Lock()
        self._store = store
        self._loaded: Loaded | None = None
        self.lru = OrderedDict()

    @property
    def loaded_bytes(self) -> int:
        return self.info.nbytes if self._loaded is not None else 0

    def ensure(self, flats: np.ndarray) -> int:
        if self._loaded is not None:
            return 0
        sv = self._store.load(self.info.volume_id)
        sv = dataclasses.replace(sv, sharing_nonce=self.info.sharing_nonce)
        geom = Geometry(self.info.shape, self.info.spacing, self.info.origin)
        self._loaded = Loaded(sv, PreparedOpacity.build(sv.alpha, geom), self.info)
        return len(self.present)

    def loaded(self, sharing_nonce: str) -> Loaded:
        assert self._loaded is not None
        return self._loaded


class VolumeCache:
    """Bricks of stored volumes in memory, at most ``max_bytes`` (``--cache-mb``).

    Bricks are loaded on demand: a frame loads the present bricks its view can touch
    (:meth:`Resident.needed`: those meeting the crop box, by default all present bricks)
    that are not held yet, each read and SHA-256-checked from the store. The least
    recently used bricks of that volume make room first, then whole volumes that were
    used least recently. A frame that needs more bricks than ``max_bytes`` holds is
    refused with 507 naming the size it needs (:class:`CacheTooSmall`) — never rendered
    with bricks missing. Memory: ``max_bytes`` plus the skip grids and brick tables of
    the held volumes (4 bytes per 8³ cells, 8 bytes per brick).
    """

    def __init__(self, store: ShareStore, max_bytes: int) -> None:
        self.store = store
        self.max_bytes = max_bytes
        self._items: OrderedDict[str, Resident] = OrderedDict()
        self._lock = threading.Lock()
        self.reads = 0  # bricks read from the store (tests, health)

    def drop(self, volume_id: str) -> None:
        with self._lock:
            self._items.pop(volume_id, None)

    def _resident(self, volume_id: str) -> Resident:
        info = self.store.info(volume_id)
        self.store.check(volume_id)
        with self._lock:
            item = self._items.get(volume_id)
            if item is not None and item.info == self.store.info(volume_id):
                self._items.move_to_end(volume_id)
                return item
        reader = self.store.reader(volume_id)
        info = reader.info
        slots = self.max_bytes // max(1, info.brick_bytes)  # held bricks
        dense = not get_scheme(info.params.scheme).pre_classified
        item = DenseResident(self.store, reader) if dense else Resident(reader, slots)
        with self._lock:
            self._items[volume_id] = item
            self._items.move_to_end(volume_id)
        return item

    def frame(
        self, volume_id: str, options: ViewOptions = DEFAULT_OPTIONS
    ) -> tuple[Loaded, threading.Lock]:
        """The volume with every brick of this view loaded, and the lock to hold while
        rendering it (so no other frame evicts them meanwhile)."""
        item = self._resident(volume_id)
        need = item.needed(options)
        if isinstance(item, DenseResident):
            need, nbytes = item.present, item.info.nbytes
        else:
            nbytes = len(need) * item.pool.brick_bytes
        if nbytes > self.max_bytes:
            raise CacheTooSmall(
                507,
                f"this view of volume {volume_id!r} needs {len(need)} bricks = "
                f"{-(-nbytes // (1 << 20))} MiB loaded, over this datacenter's cache of "
                f"{self.max_bytes >> 20} MiB (--cache-mb); crop the view or raise --cache-mb",
            )
        item.lock.acquire()
        try:
            self._make_room(item, nbytes)
            try:
                self.reads += item.ensure(need)
            except CorruptVolume as exc:
                self.store._mark(volume_id, str(exc))
                raise
            except MemoryError:
                self.drop(volume_id)
                raise OutOfMemory(
                    f"loading {len(need)} bricks of {volume_id!r}: lower --cache-mb"
                ) from None
        except BaseException:
            item.lock.release()
            raise
        return item.loaded(item.info.sharing_nonce), item.lock

    def _make_room(self, item: Resident, nbytes: int) -> None:
        """Drop least recently used other volumes until ``item`` can hold ``nbytes``
        more than it does."""
        with self._lock:
            total = sum(v.loaded_bytes for v in self._items.values())
            for vid in list(self._items):
                if total + nbytes - item.loaded_bytes <= self.max_bytes:
                    break
                other = self._items[vid]
                if other is not item:
                    total -= other.loaded_bytes
                    del self._items[vid]


def _geometry(info: VolumeInfo) -> Geometry:
    return Geometry(info.shape, info.spacing, info.origin)


def _normalise(sv: ShareVolume) -> ShareVolume:
    """Shares in the scheme's own dtype, as :func:`share_volume` makes them."""
    dtype = get_scheme(sv.params.scheme).volume_dtype(sv.params)
    if sv.values.dtype != dtype:
        return dataclasses.replace(sv, values=sv.values.astype(dtype))
    return sv


#: the kernel warm-ups' tiny volume (4³, opacity 0.25 everywhere) and camera
WARM_RGBA = RGBAVolume(
    np.arange(4 * 4 * 4 * 3, dtype=np.uint8).reshape(4, 4, 4, 3),
    np.full((4, 4, 4), 0.25, np.float32),
)
WARM_CAMERA = Camera((1.5, -20.0, 1.5), (1.5, 1.5, 1.5), width=4, height=4)


def warm_shares() -> Iterator[tuple[Any, ShareVolume]]:
    """(scheme, share volume 1 of :data:`WARM_RGBA`) for every registered scheme, the
    share in the dtype a store holds (shared, through the wire and back): what the
    kernel warm-ups render."""
    for scheme in schemes():
        p = scheme.params()
        sv = share_volume(scheme.warm_up_input(WARM_RGBA, p), p)[0]
        yield scheme, _normalise(decode_volume(encode_volume(sv)))


def warm_kernels() -> None:
    """Run every registered scheme's share → wire → render path once on a tiny volume: a
    self-test of the compiled engine (nothing is compiled at run time; it takes
    milliseconds) before the datacenter says it is ready."""
    cam = WARM_CAMERA
    for scheme, sv in warm_shares():
        p = sv.params
        encode_image(render_share(sv, cam))
        if scheme.pre_classified:  # and as the lazy loader holds it: bricks, uint8 opacity
            a8 = (np.rint(sv.alpha * 255) / np.float32(255)).astype(np.float32)
            geom = Geometry(sv.shape, sv.spacing, sv.origin)
            packs = packable(int(getattr(p, "q", 0)), p.channels) and sv.values.dtype == np.int64
            # float32 and uint8 opacity, unpacked and (SR-MPVR) packed
            for alpha, packed in ((sv.alpha, False), (a8, False), (sv.alpha, True), (a8, True)):
                if packed and not packs:
                    continue
                pool, prep = bricked(sv.values, alpha, geom, size=2, packed=packed)
                bsv = dataclasses.replace(sv, values=pool, alpha=prep.alpha, grid_shape=sv.shape)
                encode_image(render_share(bsv, cam, prepared=prep))


class Datacenter:
    """One datacenter: a share store, its loaded volumes, a render pool and an upload pool."""

    def __init__(
        self,
        store: str | Path | ShareStore,
        *,
        limits: Limits | None = None,
        tamper: str | None = None,
        fsync: bool = True,
    ) -> None:
        self.limits = limits or Limits()
        self.store = store if isinstance(store, ShareStore) else ShareStore(store, fsync=fsync)
        self.cache = VolumeCache(self.store, self.limits.cache_bytes)
        self.renders = WorkerPool(
            "render", max_pending=self.limits.max_pending_renders, wait_s=self.limits.queue_wait_s
        )
        self.uploads = WorkerPool(
            "upload", max_pending=self.limits.max_pending_uploads, wait_s=self.limits.queue_wait_s
        )
        self.admission = Admission(
            per_client=self.limits.per_client_renders, max_cost=self.limits.max_queued_cost
        )
        self.tamper = Tamperer(tamper) if tamper else None
        self.ready = False
        self.started = time.time()

    def close(self) -> None:
        self.renders.shutdown()
        self.uploads.shutdown()
        self.store.close()

    # -- start-up -----------------------------------------------------------------------

    def warm_up(self) -> None:
        """Self-test every scheme's render path once (:func:`warm_kernels`), then be ready."""
        warm_kernels()
        self.ready = True

    def preload(self) -> None:
        """Load the present bricks of every stored volume, as far as the cache holds."""
        for vid in self.store.ids():
            try:
                _item, lock = self.cache.frame(vid)
                lock.release()
            except Refused:
                pass

    def health(self) -> dict[str, Any]:
        """Open status: ``degraded`` (and the ids) when a stored volume cannot be served."""
        bad = self.store.unavailable()
        return {
            "status": "degraded" if bad else "ok",
            "ready": self.ready,
            "volumes": len([v for v in self.store.ids() if v not in bad]),
            "unavailable": sorted(bad),
            "renders": {
                "pending": self.renders.pending,
                "completed": self.renders.completed,
                "refused": self.renders.refused,
            },
            "uptime_s": round(time.time() - self.started, 3),
        }

    # -- rendering ----------------------------------------------------------------------

    def plan_render(self, volume_id: str, req: RenderRequest) -> RenderPlan:
        """Check a parsed :class:`~.models.RenderRequest` against the stored volume and caps."""
        info = self.store.info(volume_id)
        cam = req.camera
        lim = self.limits.max_image
        if cam.width > lim or cam.height > lim:
            raise Refused(
                422,
                f"image {cam.width}x{cam.height} is over this datacenter's "
                f"cap of {lim}x{lim} pixels",
            )
        try:
            camera = cam.to_camera()
        except ValueError as exc:
            raise Refused(422, f"invalid camera: {exc}") from None
        if req.expect is not None:
            self._check_expect(info, req.expect)
        try:
            options = ViewOptions.from_dict(req.options)
        except ValueError as exc:
            raise Refused(422, f"invalid view options: {exc}") from None

        geom = _geometry(info)
        try:
            step = resolve_step(geom, req.step)
        except ValueError as exc:
            raise Refused(422, f"invalid step: {exc}") from None
        c = max_samples_per_ray(geom, step)
        cmax = info.params.max_samples
        if cmax is not None and c > cmax:
            p = info.params
            raise Refused(
                422,
                f"rays through this volume can take up to {c} samples at "
                f"step {step:g}, but {p.describe()} bounds the error by 1 only "
                f"for c <= {cmax} (paper eq. 15): use a larger step",
            )
        if c > self.limits.max_samples:
            raise Refused(
                422,
                f"step {step:g} gives up to {c} samples per ray, over this "
                f"datacenter's cap of {self.limits.max_samples}",
            )
        cost = cam.width * cam.height * c
        if cost > self.limits.max_render_cost:
            raise Refused(
                422,
                f"this render costs {cam.width}x{cam.height} pixels x {c} samples = {cost}, "
                f"over this datacenter's cap of {self.limits.max_render_cost}: use a smaller "
                "image or a larger step",
            )
        return RenderPlan(
            volume_id,
            camera,
            req.step,
            req.opacity,
            req.view_id,
            bytes.fromhex(req.nonce) if req.nonce else None,
            cost,
            options,
        )

    @staticmethod
    def _check_expect(info: VolumeInfo, expect: Any) -> None:
        if expect.x is not None and expect.x != info.x:
            raise Refused(
                409,
                f"this datacenter holds share {info.x} of "
                f"{info.volume_id!r}, the request expects share {expect.x}",
            )
        if expect.params is not None:
            try:
                want = SchemeParams.from_dict(dict(expect.params))
            except (ParameterError, TypeError) as exc:
                raise Refused(422, f"expect.params: {exc}") from None
            if want != info.params:
                raise Refused(
                    409,
                    f"volume {info.volume_id!r} here is shared as "
                    f"{info.params.describe()}, the request expects "
                    f"{want.describe()} (stale manifest?)",
                )

    def render_bytes(self, plan: RenderPlan) -> tuple[bytes, float, VolumeInfo]:
        """Render the share image and encode it (worker thread).

        ``(bytes, render ms, the stored volume's info)``: the info names the upload digest
        the image was rendered from.
        """
        t0 = time.perf_counter()
        item, lock = self.cache.frame(plan.volume_id, plan.options)
        try:
            im = render_share(
                item.sv,
                plan.camera,
                step=plan.step,
                prepared=item.prepared,
                with_opacity=plan.opacity,
                view_id=plan.view_id or "",
                options=plan.options,
            )
        except ParameterError as exc:
            raise Refused(422, str(exc)) from None
        finally:
            lock.release()
        if self.tamper is not None:
            im = self.tamper(im)  # TEST/DEMO ADVERSARY (--tamper)
        data = encode_image(im, with_opacity=plan.opacity, nonce=plan.nonce)
        return data, (time.perf_counter() - t0) * 1e3, item.info

    # -- uploads ------------------------------------------------------------------------

    def check_upload_header(self, h: wire.WireHeader, volume_id: str) -> SchemeParams:
        """Refuse an upload from its header alone, before the body is read."""
        if h.kind is not wire.Kind.VOLUME:
            raise Refused(422, "expected a share volume, the body is a share image")
        if h.volume_id != volume_id:
            raise Refused(
                422,
                f"the URL names volume {volume_id!r}, the share volume's header {h.volume_id!r}",
            )
        try:
            params = params_from_header(h)
        except ParameterError as exc:
            raise Refused(422, f"wrong scheme parameters: {exc}") from None
        if h.x > params.n:
            raise Refused(422, f"share index {h.x} outside 1..{params.n}")
        try:
            Geometry(h.shape, h.spacing, h.origin)  # type: ignore[arg-type]
        except ValueError as exc:
            raise Refused(422, f"unusable volume geometry: {exc}") from None
        # a sparse (version-2) upload is ingested brick by brick and loaded lazily, so
        # only a view needing more bricks than the cache is refused (507, at render);
        # a version-1 (dense) upload is decoded whole
        loaded = 0 if h.sparse else h.count * params.channels * 8 + 4 * h.count
        if loaded > self.limits.cache_bytes:
            raise Refused(
                413,
                f"the volume needs about {loaded >> 20} MiB loaded, over "
                f"this datacenter's memory cap of {self.limits.cache_bytes >> 20}"
                " MiB",
            )
        return params

    def ingest(
        self,
        path: Path,
        *,
        volume_id: str,
        sha256: str,
        nbytes: int,
        replace: bool,
        sharing_nonce: str = "",
    ) -> VolumeInfo:
        """Decode a received upload (checksum verified) and commit its present bricks."""
        failure: Refused | None = None
        with open(path, "rb") as f:
            mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
            try:
                sv = decode_volume(mm, max_total_size=self.limits.max_upload_bytes)
            except MemoryError:
                failure = OutOfMemory()
            except wire.WireFormatError as exc:
                status = 422 if isinstance(exc, wire.BadParameter) else 400
                failure = Refused(status, f"invalid share volume: {exc}")
            except ParameterError as exc:
                failure = Refused(422, f"wrong scheme parameters: {exc}")
            finally:
                try:  # the decoded arrays are copies; views die with the traceback
                    mm.close()
                except BufferError:  # pragma: no cover - an unexpected error's traceback
                    pass
        if failure is not None:
            raise failure
        path.unlink(missing_ok=True)
        if sv.volume_id != volume_id:
            raise Refused(
                422, f"the URL names volume {volume_id!r}, the share volume {sv.volume_id!r}"
            )
        if sharing_nonce and sv.sharing_nonce and sv.sharing_nonce != sharing_nonce:
            raise Refused(
                422,
                "the URL's sharing_nonce is not the one in the share volume's header "
                "(a share of another sharing?)",
            )
        sharing_nonce = sharing_nonce or sv.sharing_nonce
        sv = _normalise(dataclasses.replace(sv, sharing_nonce=sharing_nonce))
        info = self.store.commit(
            sv,
            upload_sha256=sha256,
            upload_bytes=nbytes,
            replace=replace,
            sharing_nonce=sharing_nonce,
        )
        self.cache.drop(volume_id)  # loaded lazily by the first frame
        return info

    def stream_ingest(
        self, header: wire.WireHeader, *, volume_id: str, replace: bool, sharing_nonce: str = ""
    ) -> StreamIngest:
        """A brick-by-brick ingest of a sparse (version-2) upload whose header passed
        :meth:`check_upload_header`: feed it the body, then :meth:`StreamIngest.commit`."""
        return StreamIngest(self, header, volume_id, replace, sharing_nonce)

    def delete(self, volume_id: str) -> VolumeInfo:
        info = self.store.delete(volume_id)
        self.cache.drop(volume_id)
        return info


class OutOfMemory(Refused):
    """The datacenter process ran out of memory on one request (503, never a traceback);
    whatever the request was writing is removed."""

    def __init__(self, what: str = "decoding this upload; nothing was stored") -> None:
        super().__init__(503, f"the datacenter ran out of memory {what}")


class StreamIngest:
    """A sparse upload decoded while it arrives (the wire's incremental
    ``ShareVolumeDecoder``) and written brick by brick into a new store volume
    (:class:`~.store.VolumeWriter`): memory is one brick record plus one received batch,
    whatever the volume's size. :meth:`feed` runs in a worker thread, in body order."""

    def __init__(
        self, dc: Datacenter, header: wire.WireHeader, volume_id: str, replace: bool, nonce: str
    ) -> None:
        self.dc = dc
        self.replace = replace
        params = params_from_header(header)
        self.params = params
        hn = header.sharing_nonce.hex() if header.sharing_nonce else ""
        if nonce and hn and hn != nonce:
            raise Refused(
                422,
                "the URL's sharing_nonce is not the one in the share volume's header "
                "(a share of another sharing?)",
            )
        if not get_scheme(params.scheme).pre_classified and header.present < header.nbricks:
            raise Refused(422, "a volume without opacity (X-ray) must hold every brick")
        self.decoder = wire.ShareVolumeDecoder(max_total_size=dc.limits.max_upload_bytes)
        self.dtype = get_scheme(params.scheme).volume_dtype(params)
        self.writer = dc.store.writer(
            volume_id=volume_id,
            x=header.x,
            params=params,
            shape=header.shape,  # type: ignore[arg-type]
            spacing=header.spacing or (1.0, 1.0, 1.0),
            origin=header.origin or (0.0, 0.0, 0.0),
            dtype=self.dtype,
            alpha_dtype=np.uint8,
            sharing_nonce=nonce or hn,
            brick_size=header.brick_size,
        )
        self.bricks = 0

    def feed(self, data: bytes) -> None:
        """Decode the next body bytes and write the bricks they complete."""
        try:
            bricks = self.decoder.feed(data)
            for b in bricks:
                self.writer.put(b.index, b.values.astype(self.dtype, copy=False), b.alpha_u8)
                self.bricks += 1
        except wire.WireFormatError as exc:
            status = 422 if isinstance(exc, wire.BadParameter) else 400
            raise Refused(status, f"invalid share volume: {exc}") from None
        except MemoryError:
            raise OutOfMemory() from None

    def commit(self, *, sha256: str, nbytes: int) -> VolumeInfo:
        try:
            self.decoder.finish()
        except wire.WireFormatError as exc:
            raise Refused(400, f"invalid share volume: {exc}") from None
        info = self.writer.commit(upload_sha256=sha256, upload_bytes=nbytes, replace=self.replace)
        self.dc.cache.drop(info.volume_id)  # loaded lazily by the first frame
        return info

    def abort(self) -> None:
        self.writer.abort()
