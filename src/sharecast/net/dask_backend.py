"""A datacenter backed by a Dask distributed cluster (``sharecast datacenter --dask``).

One datacenter (one provider, one share) may need more than one machine. With
``--dask SCHEDULER_ADDRESS`` (an existing deployment: ``dask scheduler`` / ``dask worker``,
dask-kubernetes, dask-jobqueue) or ``--dask local:N`` (a :class:`distributed.LocalCluster`
of N worker processes on this machine) the datacenter process stays the front end — the
same HTTP API, credentials, admission, store and wire format — and renders every frame
sort-last (:mod:`sharecast.render.bricked`):

* **Bricks live on the workers.** The first frame of a stored volume submits one
  ``load_brick`` task per present brick (:meth:`~sharecast.volume.bricks.BrickGrid.occupancy`,
  public; every brick for the X-ray mode), round-robin over the workers (a loose
  ``workers=`` restriction). A worker reads only its bricks' boxes (the brick plus a
  one-voxel halo) straight from the store directory by slicing the Zarr arrays — so the
  workers must see the store under the same path (shared storage: NFS, a cluster file
  system, a shared volume). The front end holds the futures, so the bricks stay in the
  workers' memory (spilled to the worker's disk by Dask's memory manager when above its
  target) until the volume is replaced, deleted or evicted.
* **Per frame**, the front end runs the public opacity pass on the opacity volume (which
  it loads, 4 bytes per voxel, never the shares), submits one ``render_brick`` task per
  brick that the view meets, depending on that brick's future, so the scheduler runs it
  on the worker holding the brick (data locality, no brick moves), gathers the partial
  share images and composites them front to back. The share image is bit-identical to a
  single-node datacenter's (module doc of :mod:`sharecast.render.bricked`).
* **Worker loss.** When a worker dies, Dask recomputes the lost bricks on another
  worker from the store (their tasks are pure functions of the path and the committed
  version) and reschedules the frame's lost brick renders; the frame then completes with
  the same bits. When it cannot (a task killed ``distributed.scheduler.allowed-failures``
  times, no worker left, the frame timeout) the request is answered **503** with a clear
  message — never an image with a missing or stale brick: the compositor refuses an image
  with a partial missing, and every worker checks that the store still holds the
  committed version it was asked for (upload digest and commit time) before and after
  reading, so a volume replaced mid-frame is a 503 too.

Nothing secret crosses the scheduler beyond what the datacenter already holds: the shares
of *this* datacenter (its own workers, its own trust domain) and public data (cameras,
opacity-derived segments). Other datacenters' clusters are separate providers.

Only this module and :mod:`sharecast.cli` import :mod:`distributed` (the ``[dask]`` extra).
"""

from __future__ import annotations

import dataclasses
import logging
import secrets
import threading
from pathlib import Path
from typing import Any

import numpy as np

from ..render import PreparedOpacity
from ..render._loop import SampleArithmetic, current_segment
from ..render._traverse import ALPHA_LUT, March, OpacityGrids
from ..render.bricked import BrickPlan, BrickTask, brick_box, cast_sort_last, render_brick
from ..render.camera import Camera
from ..render.options import DEFAULT_OPTIONS, ViewOptions
from ..render.rays import Geometry
from ..schemes import ShareVolume
from ..volume.bricks import BrickGrid
from .errors import CorruptVolume, Refused, StoreError, VolumeNotFound
from .service import WARM_CAMERA, WARM_RGBA, Datacenter, Limits, Loaded, warm_shares
from .store import ShareStore, VolumeInfo

log = logging.getLogger("sharecast.datacenter.dask")

#: Seconds a frame may take on the cluster before it is answered 503.
FRAME_TIMEOUT_S = 120.0


class StaleBrick(StoreError):
    """A worker found another version of the volume (or none) under the store path."""


# -- what runs on the workers -------------------------------------------------------------


def _check_version(path: str, expect: dict[str, Any]) -> None:
    import zarr

    try:
        meta = zarr.open_group(path, mode="r").attrs["sharecast"]
    except (FileNotFoundError, KeyError, OSError, ValueError) as exc:
        raise StaleBrick(f"{path}: no committed volume there ({exc})") from None
    got = {k: meta.get(k) for k in expect}  # type: ignore[union-attr]
    if got != expect:
        raise StaleBrick(f"{path}: the store holds another version of the volume ({got})")


def load_brick(
    path: str, expect: dict[str, Any], shape: tuple[int, int, int], size: int,
    index: tuple[int, int, int], opacity: bool,
) -> tuple[np.ndarray, np.ndarray | None]:  # fmt: skip
    """Worker: the brick's box (:func:`~sharecast.render.bricked.brick_box`) of the share
    values and (``opacity``) of the opacity, read from the committed volume at ``path``
    by slicing its Zarr arrays (each chunk's crc32c verified by Zarr); ``expect``
    (upload digest, commit time) is checked before and after the read."""
    import zarr

    _check_version(path, expect)
    box = brick_box(BrickGrid(shape, size), index)
    try:
        g = zarr.open_group(path, mode="r")
        values = np.ascontiguousarray(g["values"][box])  # type: ignore[index]
        alpha = np.ascontiguousarray(g["alpha"][box]) if opacity else None  # type: ignore[index]
    except (FileNotFoundError, KeyError) as exc:
        raise StaleBrick(f"{path}: volume gone while reading ({exc})") from None
    _check_version(path, expect)
    return values, alpha


def render_brick_task(task: BrickTask, brick: tuple[np.ndarray, np.ndarray | None]) -> np.ndarray:
    """Worker: one brick's partial share image (:func:`sharecast.render.bricked.render_brick`)."""
    return render_brick(task, brick[0], brick[1])


def warm_brick_kernels() -> None:
    """Self-test the brick pass of every registered scheme, with the share dtype each one
    stores, and the plain renderer's (what the workers and the front end of a Dask
    datacenter run): milliseconds, nothing is compiled at run time."""
    from ..render.bricked import bricked_values
    from ..render.raycast import composite
    from ..schemes import render_share

    cam, rgba = WARM_CAMERA, WARM_RGBA
    prep = PreparedOpacity.build(rgba.alpha, Geometry(rgba.alpha.shape))
    composite(bricked_values(rgba.rgb, 2), prep, cam)
    for _, sv in warm_shares():
        render_share(dataclasses.replace(sv, values=bricked_values(sv.values, 2)), cam)


def _warm_on_worker(dask_worker: Any = None) -> bool:
    warm_brick_kernels()
    return True


# -- the front end ------------------------------------------------------------------------


def _version(info: VolumeInfo) -> dict[str, Any]:
    return {"upload_sha256": info.upload_sha256, "created": info.created}


class DaskBackend:
    """The connection to the cluster: ``address`` a scheduler address (``tcp://host:8786``)
    or ``local:N`` (a LocalCluster of N worker processes, one task thread each, on this
    machine; the datacenter owns it and closes it; each worker's engine gets
    ⌊threads / N⌋ ≥ 1 render threads of the datacenter's bound, so the N workers do not
    oversubscribe the cores). ``client`` instead: an existing
    :class:`distributed.Client` (not closed here)."""

    def __init__(
        self,
        address: str | None = None,
        *,
        client: Any = None,
        timeout_s: float = FRAME_TIMEOUT_S,
        memory_limit: str | int | None = None,
    ) -> None:
        from distributed import Client, LocalCluster

        self.timeout_s = float(timeout_s)
        self._cluster: Any = None
        self._own = client is None
        if client is not None:
            self.client = client
        elif address is None:
            raise ValueError("give a scheduler address, local:N, or a client")
        elif address.startswith("local:"):
            from .. import engine

            n = parse_local(address)
            kw: dict[str, Any] = {"memory_limit": memory_limit} if memory_limit else {}
            per_worker = str(max(1, engine.threads() // n))
            self._cluster = LocalCluster(  # type: ignore[no-untyped-call]
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                env={"SHARECAST_THREADS": per_worker}, **kw,
            )  # fmt: skip
            self.client = Client(self._cluster)  # type: ignore[no-untyped-call]
        else:
            self.client = Client(address, timeout=30)  # type: ignore[no-untyped-call]
        self.address = str(self.client.scheduler.address)

    def workers(self) -> list[str]:
        """Addresses of the workers now connected, sorted."""
        try:  # distributed >= 2025 lists 5 workers unless told otherwise
            info = self.client.scheduler_info(n_workers=-1)
        except TypeError:
            info = self.client.scheduler_info()
        return sorted(info["workers"])

    def warm(self) -> None:
        """Self-test the brick pass on every worker (:func:`warm_brick_kernels`)."""
        self.client.run(_warm_on_worker)

    def close(self) -> None:
        if self._own:
            self.client.close()
            if self._cluster is not None:
                self._cluster.close()


def parse_local(address: str) -> int:
    """N of ``local:N`` (1..64), else ValueError."""
    _, _, n = address.partition(":")
    if not n.isdigit() or not 1 <= int(n) <= 64:
        raise ValueError(f"--dask local:N needs N in 1..64, got {address!r}")
    return int(n)


class RemoteBricks:
    """The share values of one stored volume as bricks on the cluster: a
    :class:`~sharecast.render.bricked.BrickSource` (renderers call :meth:`cast_bricked`)."""

    def __init__(
        self, backend: DaskBackend, path: Path, info: VolumeInfo, alpha: np.ndarray, size: int
    ) -> None:
        self.backend = backend
        self.path = str(path)
        self.info = info
        self.grid = BrickGrid(info.shape, size)
        self.composites = get_composites(info)
        self._version = _version(info)
        self._tag = f"{info.volume_id}-{info.upload_sha256[:12]}-{secrets.token_hex(4)}"
        self._lock = threading.Lock()
        self._bricks: dict[int, Any] = {}
        self.last_timings: dict[str, float] = {}  # of the last frame (cast_sort_last)
        if self.composites:
            present = list(self.grid.present_indices(self.grid.occupancy(alpha)))
        else:
            present = list(self.grid.indices())
        self.present = [self.grid.flat(i) for i in present]
        workers = backend.workers()
        for n, flat in enumerate(self.present):
            self._submit_load(flat, workers[n % len(workers)] if workers else None)

    def _submit_load(self, flat: int, worker: str | None) -> Any:
        fut = self.backend.client.submit(
            load_brick, self.path, self._version, self.info.shape, self.grid.size,
            self.grid.unflat(flat), self.composites,
            key=f"sharecast-brick-{self._tag}-{flat}",
            workers=[worker] if worker else None, allow_other_workers=True,
        )  # fmt: skip
        self._bricks[flat] = fut
        return fut

    # the array interface renderers check
    @property
    def shape(self) -> tuple[int, int, int, int]:
        return (*self.info.shape, self.info.params.channels)

    @property
    def dtype(self) -> np.dtype[Any]:
        return np.dtype(self.info.dtype)

    @property
    def ndim(self) -> int:
        return 4

    @property
    def nbytes(self) -> int:
        return int(np.prod(self.shape)) * self.dtype.itemsize

    def where(self) -> dict[int, list[str]]:
        """Which workers hold each loaded brick now (flat → addresses)."""
        who = self.backend.client.who_has(list(self._bricks.values()))
        keys = {f.key: flat for flat, f in self._bricks.items()}
        return {keys[k]: sorted(v) for k, v in who.items() if k in keys}

    def release(self) -> None:
        """Let the workers drop the bricks."""
        with self._lock:
            futs, self._bricks = list(self._bricks.values()), {}
        for f in futs:
            f.release()

    def _parts(
        self, arith: SampleArithmetic, params: Any, plan: BrickPlan, tasks: dict[int, BrickTask]
    ) -> dict[int, np.ndarray]:
        from distributed import wait

        client = self.backend.client
        frame = secrets.token_hex(6)
        futs = {}
        with self._lock:
            for flat, task in tasks.items():
                brick = self._bricks.get(flat)
                if brick is None:
                    brick = self._submit_load(flat, None)
                futs[flat] = client.submit(
                    render_brick_task, task, brick,
                    key=f"sharecast-render-{self._tag}-{frame}-{flat}", pure=False,
                )  # fmt: skip
        try:
            _, pending = wait(list(futs.values()), timeout=self.backend.timeout_s)  # type: ignore[no-untyped-call]
            if pending:
                raise TimeoutError(f"{len(pending)} brick renders still running")
            parts = dict(zip(futs, client.gather(list(futs.values())), strict=True))
        except StaleBrick as exc:
            raise Refused(503, f"the volume changed while this frame was rendered: {exc}") from None
        except ValueError as exc:  # a brick refused its segments: never composite that
            raise Refused(503, f"a brick render failed: {exc}") from None
        except Exception as exc:  # KilledWorker, CancelledError, TimeoutError, comm errors
            log.warning("frame failed on the cluster: %s: %s", type(exc).__name__, exc)
            raise Refused(
                503,
                f"the render cluster could not finish this frame ({type(exc).__name__}: "
                f"{exc}); no image was composited, try again",
            ) from None
        finally:
            for f in futs.values():
                f.release()
        return parts

    def cast_bricked(
        self,
        arith: SampleArithmetic,
        params: Any,
        grids: OpacityGrids,
        geometry: Geometry,
        camera: Camera,
        march: March,
    ) -> tuple[np.ndarray, np.ndarray]:
        if geometry.shape != self.info.shape:
            raise ValueError(f"volume {self.info.shape} rendered as {geometry.shape}")
        timings: dict[str, float] = {}
        out = cast_sort_last(
            arith, params, grids, geometry, camera, march, self.grid,
            self.info.params.channels, self._parts, timings,
        )  # fmt: skip
        self.last_timings = timings
        return out


def get_composites(info: VolumeInfo) -> bool:
    """Whether the volume's scheme composites by opacity (False: the X-ray ray sum)."""
    return info.params.scheme != "xray"


def load_opacity(path: Path, info: VolumeInfo) -> np.ndarray:
    """The front end's copy of the (public) opacity volume, float32 (nz, ny, nx)."""
    import zarr

    try:
        a = np.ascontiguousarray(zarr.open_group(str(path), mode="r")["alpha"][...])  # type: ignore[index]
    except FileNotFoundError:
        raise VolumeNotFound(f"volume {info.volume_id!r} was deleted") from None
    except (ValueError, KeyError, OSError) as exc:
        raise CorruptVolume(f"volume {info.volume_id!r}: opacity failed to read ({exc})") from None
    if a.shape != info.shape or a.dtype not in (np.float32, np.uint8):
        raise CorruptVolume(f"volume {info.volume_id!r}: opacity {a.dtype}{a.shape} is wrong")
    if a.dtype == np.uint8:  # the store's 8-bit opacity: float32(u)/255, exactly as decoded
        a = ALPHA_LUT[a]
    return a


class ClusterVolumes:
    """The front end's loaded volumes (the :class:`~.service.VolumeCache` interface:
    ``get`` / ``put`` / ``drop``): opacity here, share bricks on the cluster."""

    def __init__(self, store: ShareStore, backend: DaskBackend, brick: int) -> None:
        self.store = store
        self.backend = backend
        self.brick = int(brick)
        self._items: dict[str, tuple[Loaded, RemoteBricks]] = {}
        self._lock = threading.Lock()

    def get(self, volume_id: str) -> Loaded:
        info = self.store.info(volume_id)
        self.store.check(volume_id)
        with self._lock:
            item = self._items.get(volume_id)
            if item is not None and item[0].info == info:
                return item[0]
        path = volume_path(self.store, volume_id)
        alpha = load_opacity(path, info)
        geom = Geometry(info.shape, info.spacing, info.origin)
        if get_composites(info):
            prepared = PreparedOpacity.build(alpha, geom)
        else:  # the X-ray mode reads no opacity; keep nothing big
            prepared = PreparedOpacity.build(np.zeros((2, 2, 2), np.float32), Geometry((2, 2, 2)))
            prepared = dataclasses.replace(prepared, geometry=geom)
        remote = RemoteBricks(self.backend, path, info, alpha, self.brick)
        sv = ShareVolume(
            info.params, info.x, remote, alpha, info.spacing, info.origin,  # type: ignore[arg-type]
            volume_id, sharing_nonce=info.sharing_nonce,
        )  # fmt: skip
        loaded = Loaded(sv, prepared, info)
        with self._lock:
            old = self._items.pop(volume_id, None)
            self._items[volume_id] = (loaded, remote)
        if old is not None:
            old[1].release()
        return loaded

    def frame(
        self, volume_id: str, options: ViewOptions = DEFAULT_OPTIONS
    ) -> tuple[Loaded, threading.Lock]:
        """:meth:`~.service.VolumeCache.frame`: the loaded volume (its bricks live on the
        workers) and a lock the caller holds while rendering and then releases."""
        loaded = self.get(volume_id)
        lock = threading.Lock()
        lock.acquire()
        return loaded, lock

    def put(self, item: Loaded) -> None:
        """A freshly committed volume: forget the old bricks (the next frame loads the new
        ones on the workers; the decoded upload is not kept here)."""
        self.drop(item.info.volume_id)

    def drop(self, volume_id: str) -> None:
        with self._lock:
            old = self._items.pop(volume_id, None)
        if old is not None:
            old[1].release()

    def remote(self, volume_id: str) -> RemoteBricks | None:
        with self._lock:
            item = self._items.get(volume_id)
        return None if item is None else item[1]

    def release_all(self) -> None:
        with self._lock:
            items, self._items = list(self._items.values()), {}
        for _, r in items:
            r.release()


def volume_path(store: ShareStore, volume_id: str) -> Path:
    """The committed volume's Zarr group (the store layout of :mod:`.store`)."""
    store.info(volume_id)
    return store.root / "volumes" / volume_id


class DaskDatacenter(Datacenter):
    """A :class:`~.service.Datacenter` whose renders run on a Dask cluster (module doc).

    ``dask``: the scheduler address or ``local:N``, or ``backend`` a :class:`DaskBackend`;
    ``brick``: the brick edge (default: the render segment, 64 — keep it so, then float
    schemes' share images are bit-identical to a single-node datacenter's)."""

    def __init__(
        self,
        store: str | Path | ShareStore,
        *,
        dask: str | None = None,
        backend: DaskBackend | None = None,
        brick: int | None = None,
        limits: Limits | None = None,
        tamper: str | None = None,
        fsync: bool = True,
    ) -> None:
        super().__init__(store, limits=limits, tamper=tamper, fsync=fsync)
        try:
            self.backend = backend or DaskBackend(dask)
        except BaseException:
            super().close()
            raise
        self.volumes = ClusterVolumes(self.store, self.backend, brick or current_segment())
        self.cache = self.volumes  # type: ignore[assignment]

    def warm_up(self) -> None:
        warm_brick_kernels()
        self.backend.warm()
        super().warm_up()

    def health(self) -> dict[str, Any]:
        out = super().health()
        try:
            workers = len(self.backend.workers())
        except Exception:  # the scheduler is unreachable
            workers = 0
        out["dask"] = {"scheduler": self.backend.address, "workers": workers}
        if workers == 0:
            out["status"] = "degraded"
        return out

    def close(self) -> None:
        try:
            self.volumes.release_all()
            self.backend.close()
        finally:
            super().close()
