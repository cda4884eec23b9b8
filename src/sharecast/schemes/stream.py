r"""Owner, in bounded memory: share a volume z-slab by z-slab and brick by brick, writing
each datacenter's sparse share volume (:mod:`sharecast.wire`, version 2) as it goes.

Input: an iterable of :class:`SecretSlab` — rows ``z0 … z1 − 1`` of the secrets (uint8
RGB, or μ^(d) for ``xray``) with their 8-bit opacity — in increasing z, each one brick
row thick (``z1 − z0 = B`` except the last).  Output: n files, brick records in C order.

Which bricks are shared (public, from the opacity: :class:`sharecast.volume.bricks.BrickGrid`
``occupancy``): a brick is present iff some voxel within one voxel of it has opacity
u8 > 0; absent bricks are neither shared nor written (their voxels render as colour 0,
opacity 0: bit-identical images).  Brick row ``bz`` depends on the last plane of slab
``bz − 1`` and the first plane of slab ``bz + 1``, so this keeps **one slab of
lookahead**: row ``bz`` is shared once slab ``bz + 1`` has arrived (``sparse=False``,
and always for ``xray``: every brick present).

Overlap (2 cores): the slab source runs in its own thread one slab ahead; bricks are
shared and encoded by a pool of ``workers`` threads (the compiled sharing kernels and the
packer release the GIL, as do ChaCha20, BLAKE2b and the file writes), written in order by
the caller's thread, with at most ``2·workers`` bricks in flight; the files go to the disk in the
background as they grow (:data:`sharecast.wire.SYNC_EVERY`) and their final ``fsync``\ s
run in parallel.  Memory: about four slabs
(``4·B·ny·nx`` voxels of 4 bytes: RGB + opacity; ``xray``: 9 bytes) plus the bricks in
flight (``2·workers·B³·(n·(8·C + b·C/8) + 8·C·(k−1))`` bytes) plus the slab source's
own temporaries — independent of the number of slices.

Randomness: ``randomness`` defaults to the CSPRNG
(:func:`sharecast.field._random.system_randomness`); coefficients are asked for by
global voxel number, so a seeded test source gives the same shares as the whole-volume
path (:func:`sharecast.schemes.share_volume`).
"""

from __future__ import annotations

import os
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import wire
from ..field._random import Randomness, system_randomness
from ..volume.bricks import BRICK, BrickGrid
from ._common import new_sharing_nonce
from ._params import ParameterError, SchemeParams
from ._registry import get_scheme

StrPath = str | os.PathLike[str]


@dataclass(frozen=True)
class SecretSlab:
    """Rows ``z0 … z1 − 1``: ``secrets`` ``(z1 − z0, ny, nx, c)`` (uint8 RGB, c = 3; or
    int64 μ^(d), c = 1) and ``alpha_u8`` ``(z1 − z0, ny, nx)`` uint8 (None: no opacity,
    the ``xray`` scheme)."""

    z0: int
    z1: int
    secrets: np.ndarray
    alpha_u8: np.ndarray | None


@dataclass
class StreamResult:
    """What a streamed sharing wrote: the final headers (one per share, x = 1..n), the
    files, the brick grid and its public occupancy, and counts."""

    headers: list[wire.WireHeader]
    paths: list[str]
    grid: BrickGrid
    occupancy: np.ndarray
    sharing_nonce: str
    present_voxels: int
    nonzero_voxels: int
    file_bytes: list[int] = field(default_factory=list)
    #: seconds per stage: ``slabs`` (the slab source: read + classify, its own thread),
    #: ``share_encode`` (summed over the worker threads), ``write`` (the caller's
    #: writes), ``close`` (trailers and the final fsyncs), ``total`` (wall)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def present(self) -> int:
        return int(self.occupancy.sum())


def _timed(it: Iterable[SecretSlab], acc: dict[str, float]) -> Iterator[SecretSlab]:
    """``it``, adding the time spent producing each item to ``acc["slabs"]``."""
    src = iter(it)
    while True:
        t = time.perf_counter()
        try:
            item = next(src)
        except StopIteration:
            acc["slabs"] += time.perf_counter() - t
            return
        acc["slabs"] += time.perf_counter() - t
        yield item


def _prefetch(it: Iterable[SecretSlab], depth: int = 1) -> Iterator[SecretSlab]:
    """Run ``it`` in a thread, ``depth`` items ahead; re-raise its exception here."""
    q: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def run() -> None:
        try:
            for item in it:
                while not stop.is_set():
                    try:
                        q.put(("item", item), timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    return
            q.put(("end", None))
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer
            q.put(("error", exc))

    t = threading.Thread(target=run, name="sharecast-slabs", daemon=True)
    t.start()
    try:
        while True:
            kind, val = q.get()
            if kind == "end":
                return
            if kind == "error":
                raise val
            yield val
    finally:
        stop.set()
        while t.is_alive():
            try:
                q.get(timeout=0.1)
            except queue.Empty:
                pass
        t.join()


def _voxel_ids(shape: tuple[int, int, int], bounds: Any) -> np.ndarray:
    """C-order numbers of the voxels of a box ``((z0, z1), (y0, y1), (x0, x1))``."""
    (z0, z1), (y0, y1), (x0, x1) = bounds
    _, ny, nx = shape
    z = np.arange(z0, z1, dtype=np.int64)[:, None, None]
    y = np.arange(y0, y1, dtype=np.int64)[None, :, None]
    x = np.arange(x0, x1, dtype=np.int64)[None, None, :]
    out: np.ndarray = ((z * ny + y) * nx + x).reshape(-1)
    return out


def share_slabs(
    slabs: Iterable[SecretSlab],
    params: SchemeParams,
    *,
    shape: tuple[int, int, int],
    outputs: Sequence[StrPath],
    volume_id: str = "volume",
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    brick_size: int = BRICK,
    sparse: bool = True,
    randomness: Randomness | None = None,
    progress: Callable[[float], None] | None = None,
    workers: int = 2,
    prefetch: bool = True,
) -> StreamResult:
    """Share ``slabs`` brick by brick into ``outputs`` (n paths, share x = 1..n); see the
    module docstring.  Each file is written to a temporary name beside its path and
    renamed when complete; on any error nothing is left at the paths (the caller's
    temporary directory handles the rest).  Returns what was written."""
    scheme = get_scheme(params.scheme)
    if len(outputs) != params.n:
        raise ParameterError(f"{params.n} shares need {params.n} output paths, got {len(outputs)}")
    rand = system_randomness() if randomness is None else randomness
    no_opacity = not scheme.pre_classified
    sparse = sparse and not no_opacity
    grid = BrickGrid(shape, brick_size)
    nbz, nby, nbx = grid.counts
    nz = shape[0]
    b = grid.size
    nonce = new_sharing_nonce()
    t_start = time.perf_counter()
    tim = {"slabs": 0.0, "share_encode": 0.0, "write": 0.0, "close": 0.0}
    tim_lock = threading.Lock()
    writers: list[wire.ShareVolumeWriter] = []
    try:
        for x, path in enumerate(outputs, start=1):
            writers.append(
                wire.ShareVolumeWriter(
                    path,
                    scheme=params.scheme,
                    x=x,
                    k=params.k,
                    n=params.n,
                    shape=shape,
                    volume_id=volume_id,
                    params=params.to_wire(),
                    spacing=spacing,
                    origin=origin,
                    opacity="none" if no_opacity else "uint8",
                    sharing_nonce=bytes.fromhex(nonce),
                    brick_size=b,
                    occupancy=None if sparse else np.ones(grid.counts, dtype=np.bool_),
                )
            )
        occ = np.zeros(grid.counts, dtype=np.bool_)
        counts = {"present_vox": 0, "nonzero": 0}
        w0 = writers[0]

        def share_brick(slab: SecretSlab, idx: tuple[int, int, int]) -> list[wire.EncodedBrick]:
            t = time.perf_counter()
            try:
                return _share_brick(slab, idx)
            finally:
                with tim_lock:
                    tim["share_encode"] += time.perf_counter() - t

        def _share_brick(slab: SecretSlab, idx: tuple[int, int, int]) -> list[wire.EncodedBrick]:
            bounds = grid.bounds(idx)
            (_, _), (y0, y1), (x0, x1) = bounds
            sec = slab.secrets[:, y0:y1, x0:x1]
            bshape = sec.shape[:3]
            m = bshape[0] * bshape[1] * bshape[2]
            ids = _voxel_ids(shape, bounds)
            vals = scheme.share_secrets(
                np.ascontiguousarray(sec).reshape(m, sec.shape[3]), ids, params, rand
            )
            a = None if slab.alpha_u8 is None else slab.alpha_u8[:, y0:y1, x0:x1]
            ch = vals.shape[2]
            return [
                w0.encode_brick(idx, vals[p].reshape(bshape + (ch,)), a) for p in range(params.n)
            ]

        inflight: deque[Future[list[wire.EncodedBrick]]] = deque()
        done_rows = [0]

        def drain(limit: int) -> None:
            while len(inflight) > limit:
                encs = inflight.popleft().result()
                t = time.perf_counter()
                for wr, enc in zip(writers, encs, strict=True):
                    wr.write_encoded(enc)
                tim["write"] += time.perf_counter() - t

        with ThreadPoolExecutor(max_workers=max(1, workers), thread_name_prefix="share") as pool:

            def submit_row(slab: SecretSlab) -> None:
                bz = slab.z0 // b
                for by in range(nby):
                    for bx in range(nbx):
                        idx = (bz, by, bx)
                        if not occ[idx]:
                            continue
                        counts["present_vox"] += int(np.prod(grid.brick_shape(idx)))
                        inflight.append(pool.submit(share_brick, slab, idx))
                        drain(2 * max(1, workers))
                done_rows[0] += 1
                if progress is not None:
                    progress(done_rows[0] / nbz)

            held: SecretSlab | None = None
            expect = 0
            timed = _timed(slabs, tim)
            source = _prefetch(timed) if prefetch else timed
            try:
                for slab in source:
                    _check_slab(slab, expect, b, shape, no_opacity)
                    expect = slab.z1
                    if sparse:
                        assert slab.alpha_u8 is not None
                        occ |= grid.occupancy_of_slab(slab.alpha_u8, slab.z0)
                        counts["nonzero"] += int(np.count_nonzero(slab.alpha_u8))
                    else:
                        occ[slab.z0 // b] = True
                    if held is not None:
                        submit_row(held)  # its row is final: the next slab has arrived
                    held = slab
                if expect != nz:
                    raise ParameterError(f"slabs ended at z = {expect}, the volume has {nz}")
                if held is not None:
                    submit_row(held)
                    held = None
                drain(0)
            except BaseException:
                for f in inflight:
                    f.cancel()
                raise
            finally:
                close = getattr(source, "close", None)
                if close is not None:
                    close()
        t = time.perf_counter()
        with ThreadPoolExecutor(max_workers=len(writers), thread_name_prefix="close") as cl:
            headers = list(cl.map(lambda w: w.close(), writers))  # the fsyncs in parallel
        tim["close"] = time.perf_counter() - t
    except BaseException:
        for w in writers:
            w.abort()
        raise
    return StreamResult(
        headers=headers,
        paths=[os.fspath(p) for p in outputs],
        grid=grid,
        occupancy=occ,
        sharing_nonce=nonce,
        present_voxels=counts["present_vox"],
        nonzero_voxels=counts["nonzero"],
        file_bytes=[h.total_size for h in headers],
        timings={**tim, "total": time.perf_counter() - t_start},
    )


def _check_slab(
    slab: SecretSlab, z0: int, b: int, shape: tuple[int, int, int], no_opacity: bool
) -> None:
    nz, ny, nx = shape
    want = min(nz, z0 + b)
    if slab.z0 != z0 or slab.z1 != want:
        raise ParameterError(
            f"slabs must be brick rows in order: expected [{z0}, {want}), got "
            f"[{slab.z0}, {slab.z1})"
        )
    if slab.secrets.shape[:3] != (want - z0, ny, nx):
        raise ParameterError(
            f"slab secrets have shape {slab.secrets.shape}, expected {(want - z0, ny, nx, '…')}"
        )
    if no_opacity:
        return
    a = slab.alpha_u8
    if a is None or a.shape != (want - z0, ny, nx) or a.dtype != np.uint8:
        found = None if a is None else (a.dtype, a.shape)
        raise ParameterError(f"slab opacity must be uint8 {(want - z0, ny, nx)}, got {found}")


def rgba_slabs(rgba: Any, brick_size: int = BRICK) -> Iterator[SecretSlab]:
    """Slabs of an in-memory :class:`~sharecast.classify.RGBAVolume` (opacity quantised
    to 8 bits, :func:`sharecast.classify.opacity_u8`)."""
    from ..classify import opacity_u8

    nz = rgba.shape[0]
    for z0 in range(0, nz, brick_size):
        z1 = min(nz, z0 + brick_size)
        yield SecretSlab(z0, z1, rgba.rgb[z0:z1], opacity_u8(rgba.alpha[z0:z1]))


def mu_slabs(mu_fixed: np.ndarray, brick_size: int = BRICK) -> Iterator[SecretSlab]:
    """Slabs of an in-memory μ^(d) array ``(nz, ny, nx)`` (``xray``: no opacity)."""
    nz = mu_fixed.shape[0]
    for z0 in range(0, nz, brick_size):
        z1 = min(nz, z0 + brick_size)
        yield SecretSlab(z0, z1, mu_fixed[z0:z1, ..., None].astype(np.int64), None)


def classified_slabs(
    classifier: Any, brick_size: int = BRICK, *, sub_planes: int = 16
) -> Iterator[SecretSlab]:
    """Brick-row slabs of a :class:`sharecast.classify.SlabClassifier`, each classified
    ``sub_planes`` planes at a time (so its float temporaries stay at ``sub_planes``
    planes), opacity quantised to 8 bits (:func:`sharecast.classify.opacity_u8`).
    Bit-identical to :func:`sharecast.classify.classify` (whatever the slab sizes)."""
    from ..classify import opacity_u8

    nz, ny, nx = classifier.shape
    for z0 in range(0, nz, brick_size):
        z1 = min(nz, z0 + brick_size)
        rgb = np.empty((z1 - z0, ny, nx, 3), dtype=np.uint8)
        a8 = np.empty((z1 - z0, ny, nx), dtype=np.uint8)
        for s0 in range(z0, z1, sub_planes):
            s1 = min(z1, s0 + sub_planes)
            part = classifier.classify_slab(s0, s1)
            rgb[s0 - z0 : s1 - z0] = part.rgb
            a8[s0 - z0 : s1 - z0] = opacity_u8(part.alpha)
        yield SecretSlab(z0, z1, rgb, a8)


def attenuation_slabs(
    volume: Any,
    params: Any,
    *,
    mapping: str = "auto",
    hu_offset: float = 0.0,
    brick_size: int = BRICK,
    clipped: list[int] | None = None,
) -> Iterator[SecretSlab]:
    """Brick-row slabs of μ^(d) of a scalar volume for the ``xray`` scheme, equal to
    :func:`sharecast.schemes.xray.attenuation` row by row (the linear mapping's min and
    max are taken over the whole volume first, slab by slab); ``clipped`` (a one-element
    list) accumulates the voxels clipped to ``mu_max``."""
    from ..classify import value_range
    from ._attenuation import MAPPINGS, MU_WATER_60KEV, hu_to_mu, is_hounsfield, linear_to_mu

    if mapping not in MAPPINGS:
        raise ValueError(f"mapping must be one of {MAPPINGS}, got {mapping!r}")
    if mapping == "auto":
        mapping = "hu" if is_hounsfield(volume) else "linear"
    data = volume.data
    lo = hi = 0.0
    if mapping != "hu":
        a, b = value_range(data)
        lo, hi = float(a), float(b)
    nz = data.shape[0]
    for z0 in range(0, nz, brick_size):
        z1 = min(nz, z0 + brick_size)
        v = np.asarray(data[z0:z1])
        if mapping == "hu":
            mu = hu_to_mu(v.astype(np.float64) + hu_offset)
        else:
            mu = linear_to_mu(v, lo=lo, hi=hi, mu_top=MU_WATER_60KEV)
        f = np.floor(mu * 10.0**params.d + 0.5)
        if clipped is not None:
            clipped[0] += int((f > params.mu_max).sum())
        fixed = np.clip(f, 0, params.mu_max).astype(np.int64)
        yield SecretSlab(z0, z1, fixed[..., None], None)
