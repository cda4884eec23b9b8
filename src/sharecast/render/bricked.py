"""Brick rendering and exact sort-last compositing (issue 13; DESIGN §4: opacity is public).

A volume is cut into the bricks of :class:`~sharecast.volume.bricks.BrickGrid` (edge B,
default 64). A sample belongs to the brick of its **cell** ``(x0, y0, z0) >> log2 B`` (the
cell of :func:`sharecast.render._traverse.cell`, clamped exactly as in the one loop), so it
reads the voxels of its brick plus a one-voxel halo on the high side of each axis
(:func:`brick_box`). A cell index is a monotone function of the ray parameter along every
axis (IEEE rounding is monotone), so a ray meets each brick in **one** contiguous run of
samples, and the bricks along a ray are in visibility (front-to-back) order.

Rendering a view is three steps, each exact:

1. **Opacity pass** (:func:`plan_bricks`, public data only, at the front end): the same
   traversal as the one loop (:mod:`sharecast.render._loop`) — same ray start and jitter,
   same sample positions ``(i + j)·step``, skipping, opacity adjustment and termination —
   computing only the transmittance. Each maximal run of contributing samples
   (A_s > 0) in one brick is a **segment** ``(pixel, brick, T_entry, i_first, i_last)``:
   ``T_entry`` is the float transmittance *before* the run's first sample, the value
   the single pass holds there, produced by the same sequence of float products
   ``T ← T·(1 − A_s)``; a terminated ray's last segment ends at the sample where T < τ.
   The pixel opacity is 1 − T exactly as in the single pass.
2. **Brick pass** (:func:`render_brick`, anywhere the brick's voxels are, e.g. a Dask
   worker): for every segment of one brick, restart at ``T = T_entry`` and walk the same
   samples ``i_first … i_last`` (global index i, same jitter, same global clamping), so
   positions, weights D_v, A_s, O_i = A_s·T and every later T are bit-identical to the
   single pass; accumulate the segment's partial ``P = Σ O_i·C_s`` (or the fixed-point
   ``Σ C'_s·O_i^(f) mod q``) from 0. Samples between ``i_first`` and ``i_last`` with
   A_s = 0 add nothing, as skipping them does.
3. **Compositing** (:func:`composite_partials`, front end): per pixel, the segments'
   partials merged front to back with the arithmetic's ``merge``:
   ``C = merge(… merge(P_1, P_2) …, P_m)`` — C = C₁ + T₁·(C₂ + …) with the T-factors
   already inside each P (they start from T_entry).

**Exactness.** SR-MPVR (and the X-ray ray sum): partials are exact integers mod q (a sum
of reduced terms for X-ray), so their sum mod q is the single-pass value whatever the
split; every O_i^(f) = round(O_i·10^f) is the single pass's (O_i is bit-identical), so
there is one scale 10^(d+f) and Theorem 1's bound is untouched. Float accumulators
(plain, SR-MSSS, SR-RSS): a float sum depends on its order, so **the one loop itself
accumulates per brick segment** (``_loop``, brick edge :func:`~._loop.current_segment`,
default 64) and merges the segments front to back — every renderer, plain and shares,
single node or bricked, computes the same float operations in the same order, so the
bricked image is bit-identical to the single pass (and a ray inside one brick is exactly
the unsegmented sum of before). Hence recovered images from bricked share images equal
the recovered images of single-pass share images (bit for bit), and stay within ±1 of
the plain render as before.

Nothing here is secret: segments, transmittances and brick footprints are functions of
the camera, the geometry and the opacity (DESIGN §4).

The driver :func:`cast_sort_last` takes the brick pass as a callable, so the in-process
:class:`LocalBricks` (the reference) and a distributed backend (``sharecast.net.dask_backend``)
run the same plan and compositor. A :class:`BrickSource` may stand in for the values
array of any renderer: ``cast_rays`` hands it the view (``cast_bricked``), so every scheme's
``render_share`` renders bricked unchanged.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
from numba import njit, prange

from ..volume.bricks import BRICK, BrickGrid, BrickIndex
from ._lock import KERNEL_LOCK
from ._loop import SampleArithmetic, _source_hash
from ._skip import empty_skip
from ._traverse import (
    March,
    OpacityGrids,
    adjust_opacity,
    dense_voxels,
    jitter_offset,
    locate,
    opacity_at,
    ray_at,
    sample_range,
    weights,
)
from .camera import Camera
from .rays import Geometry, RayCamera

#: Bytes of segment scratch per chunk of rays in the opacity pass (bounds its memory).
PLAN_CHUNK_BYTES = 32 << 20


def brick_box(grid: BrickGrid, index: BrickIndex) -> tuple[slice, slice, slice]:
    """Voxel slices a brick's samples read: the brick and one voxel more on the high side
    of each axis (the far corners of its last cells), clamped to the volume."""
    (z0, z1), (y0, y1), (x0, x1) = grid.bounds(index)
    nz, ny, nx = grid.shape
    return (slice(z0, min(z1 + 1, nz)), slice(y0, min(y1 + 1, ny)), slice(x0, min(x1 + 1, nx)))


class Segments(NamedTuple):
    """One brick's segments: ray (pixel) index, entry transmittance, first and last sample."""

    pix: np.ndarray  # int64 (m,)
    t_entry: np.ndarray  # float64 (m,)
    i0: np.ndarray  # int64 (m,)
    i1: np.ndarray  # int64 (m,)


@dataclass(frozen=True)
class BrickPlan:
    """The opacity pass of one view (module doc, step 1).

    Segments are stored per pixel in front-to-back order (CSR: pixel r owns segments
    ``ptr[r] … ptr[r+1] − 1``); ``order`` lists them grouped by brick (stable, so in pixel
    order within a brick) with ``starts[b] … starts[b+1] − 1`` those of flat brick b.
    """

    grid: BrickGrid
    width: int
    height: int
    ptr: np.ndarray
    brick: np.ndarray
    pix: np.ndarray
    t_entry: np.ndarray
    i0: np.ndarray
    i1: np.ndarray
    alpha: np.ndarray  # (H, W) float64 = 1 − T
    order: np.ndarray
    starts: np.ndarray

    @property
    def nsegments(self) -> int:
        return int(self.brick.size)

    def bricks(self) -> list[int]:
        """Flat numbers of the bricks with at least one segment (C order)."""
        return [int(b) for b in np.flatnonzero(np.diff(self.starts))]

    def segment_ids(self, flat: int) -> np.ndarray:
        """Indices (into the per-pixel arrays) of brick ``flat``'s segments."""
        return self.order[self.starts[flat] : self.starts[flat + 1]]

    def segments(self, flat: int) -> Segments:
        """Brick ``flat``'s segments, the input of :func:`render_brick`."""
        s = self.segment_ids(flat)
        return Segments(self.pix[s], self.t_entry[s], self.i0[s], self.i1[s])

    def pixel_bounds(self, flat: int) -> tuple[int, int, int, int] | None:
        """``(row0, row1, col0, col1)`` (half-open) of the pixels brick ``flat`` covers, or
        None when it covers none."""
        p = self.pix[self.segment_ids(flat)]
        if p.size == 0:
            return None
        rows, cols = p // self.width, p % self.width
        return (int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1)


# -- step 1: the opacity pass ------------------------------------------------------------


@njit(parallel=True, cache=True)
def _plan_kernel(
    grids: OpacityGrids,
    cam: RayCamera,
    march: March,
    composites: bool,
    shift: int,
    counts: np.ndarray,
    ray0: int,
    seg_n: np.ndarray,
    seg_b: np.ndarray,
    seg_t: np.ndarray,
    seg_i0: np.ndarray,
    seg_i1: np.ndarray,
    out_a: np.ndarray,
    err: np.ndarray,
) -> None:
    """The one loop's traversal without colour, recording segments (module doc)."""
    nz, ny, nx = grids.nz, grids.ny, grids.nx
    # the dense layout (checked by the caller): row of voxel (x, y, z) = z·sz + y·sy + x
    vox = dense_voxels(np.zeros((1, 1), dtype=np.float64), grids.alpha, grids.sy, grids.sz)
    us = np.uint64(shift)
    nby, nbx = counts[1], counts[2]
    cap = seg_b.shape[1]
    adjust = march.opacity_scale != 1.0 or march.curve_a.size > 0
    step = march.step
    inv_step = 1.0 / step
    for k in prange(seg_n.size):
        r = ray0 + k
        ray = ray_at(cam, r)
        jit = 0.0
        if march.jitter:
            row = r // cam.width
            jit = jitter_offset(r - row * cam.width, row)
        i0, i1 = sample_range(ray, march, jit)
        trans = 1.0
        cur = -1
        n = 0
        i = i0
        while i <= i1:
            x0, y0, z0, fx, fy, fz = locate(ray, (i + jit) * step, nx, ny, nz)
            if composites and march.skip:
                nxt = empty_skip(grids, ray, x0, y0, z0, i, inv_step, jit)
                if nxt >= 0:
                    i = nxt
                    continue
            contributes = True
            a_s = 0.0
            if composites:
                w = weights(fx, fy, fz)
                b = z0 * vox.sz + y0 * vox.sy + x0
                a_s = opacity_at(vox, b, w)
                if adjust and a_s > 0.0:
                    a_s = adjust_opacity(march, a_s)
                contributes = a_s > 0.0
            if contributes:
                key = (int(z0 >> us) * nby + int(y0 >> us)) * nbx + int(x0 >> us)
                if key != cur:
                    if n == cap:
                        err[0] = 1
                        break
                    seg_b[k, n] = key
                    seg_t[k, n] = trans
                    seg_i0[k, n] = i
                    n += 1
                    cur = key
                seg_i1[k, n - 1] = i
                if composites:
                    trans = trans * (1.0 - a_s)
                    if trans < march.tau:
                        break
            i += 1
        seg_n[k] = n
        out_a[k] = 1.0 - trans


def plan_bricks(
    grids: OpacityGrids,
    geometry: Geometry,
    camera: Camera,
    march: March,
    grid: BrickGrid,
    *,
    composites: bool = True,
) -> BrickPlan:
    """The opacity pass (module doc, step 1) of ``camera`` through a volume cut by ``grid``.

    ``composites``: the arithmetic composites by opacity (False: the X-ray ray sum, every
    sample of the ray's interval counts and no opacity is read). Memory: the segment
    scratch is bounded by :data:`PLAN_CHUNK_BYTES` per chunk of rays; the result holds
    28 bytes per segment.
    """
    if grid.shape != geometry.shape:
        raise ValueError(f"brick grid {grid.shape} does not match the volume {geometry.shape}")
    if int(grids.shift) != 62 or grids.alpha.shape[0] != int(np.prod(geometry.shape)):
        raise ValueError("the opacity pass reads the dense opacity layout (PreparedOpacity.build)")
    cam = RayCamera.of(camera, geometry)
    n = camera.width * camera.height
    counts = np.asarray(grid.counts, dtype=np.int64)
    cap = int(counts.sum())  # a monotone path through the grid meets ≤ nbz + nby + nbx − 2
    chunk = max(1, min(n, PLAN_CHUNK_BYTES // (28 * cap)))
    nseg = np.empty(n, dtype=np.int64)
    alpha = np.empty(n, dtype=np.float64)
    parts: list[tuple[np.ndarray, ...]] = []
    err = np.zeros(1, dtype=np.int64)
    for r0 in range(0, n, chunk):
        m = min(chunk, n - r0)
        sb = np.empty((m, cap), dtype=np.int64)
        st = np.empty((m, cap), dtype=np.float64)
        s0 = np.empty((m, cap), dtype=np.int64)
        s1 = np.empty((m, cap), dtype=np.int64)
        with KERNEL_LOCK:
            _plan_kernel(
                grids, cam, march, bool(composites), grid.shift, counts, r0,
                nseg[r0 : r0 + m], sb, st, s0, s1, alpha[r0 : r0 + m], err,
            )  # fmt: skip
        keep = np.arange(cap)[None, :] < nseg[r0 : r0 + m, None]
        parts.append((sb[keep], st[keep], s0[keep], s1[keep]))
    if err[0]:
        raise AssertionError("a ray met more bricks than a monotone path can (a bug)")
    brick, t_entry, i0, i1 = (np.concatenate([p[j] for p in parts]) for j in range(4))
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(nseg, out=ptr[1:])
    pix = np.repeat(np.arange(n, dtype=np.int64), nseg)
    order = np.argsort(brick, kind="stable")
    starts = np.searchsorted(brick[order], np.arange(grid.nbricks + 1))
    return BrickPlan(
        grid, camera.width, camera.height, ptr, brick, pix, t_entry, i0, i1,
        alpha.reshape(camera.height, camera.width), order, starts,
    )  # fmt: skip


# -- step 2: one brick ------------------------------------------------------------------

_BRICK_KERNELS: dict[Any, Any] = {}


def brick_kernel(arith: SampleArithmetic) -> Any:
    """The brick pass's kernel specialised to ``arith`` (compiled on first call, cached on
    disk like the one loop's; the source hash keys it to ``render/`` and ``field/``).

    ``kernel(values, alpha, origin, shape, brick, shift, cam, march, params, pix, t_entry,
    i0, i1, out, err)``: ``values`` (lz, ly, lx, C) and ``alpha`` (lz, ly, lx) the brick's
    box (:func:`brick_box`) starting at voxel ``origin`` (z, y, x) of a volume of ``shape``;
    ``out`` (m, C) of ``arith.ACC`` gets each segment's partial; ``err[0]`` is set when a
    sample falls outside the brick (a plan of another grid: refused, never rendered).
    """
    if arith in _BRICK_KERNELS:
        return _BRICK_KERNELS[arith]
    sources = _source_hash(arith)

    def kernel(
        values: np.ndarray,
        alpha: np.ndarray,
        origin: np.ndarray,
        shape: np.ndarray,
        brick: np.ndarray,
        shift: int,
        cam: RayCamera,
        march: March,
        params: Any,
        pix: np.ndarray,
        t_entry: np.ndarray,
        i0: np.ndarray,
        i1: np.ndarray,
        out: np.ndarray,
        err: np.ndarray,
    ) -> None:
        if sources < 0:  # never: it puts the source hash into numba's cache key
            return
        nz, ny, nx = shape[0], shape[1], shape[2]
        lz, ly, lx = values.shape[0], values.shape[1], values.shape[2]
        nch = values.shape[3]
        vox = dense_voxels(
            values.reshape(-1, nch), alpha.reshape(-1), np.uint64(lx), np.uint64(lx * ly)
        )
        oz, oy, ox = np.uint64(origin[0]), np.uint64(origin[1]), np.uint64(origin[2])
        bz, by, bx = np.uint64(brick[0]), np.uint64(brick[1]), np.uint64(brick[2])
        us = np.uint64(shift)
        adjust = march.opacity_scale != 1.0 or march.curve_a.size > 0
        step = march.step
        for s in prange(pix.size):
            acc = np.zeros(nch, dtype=arith.ACC)
            r = pix[s]
            ray = ray_at(cam, r)
            jit = 0.0
            if march.jitter:
                row = r // cam.width
                jit = jitter_offset(r - row * cam.width, row)
            trans = t_entry[s]
            for i in range(i0[s], i1[s] + 1):
                x0, y0, z0, fx, fy, fz = locate(ray, (i + jit) * step, nx, ny, nz)
                if (x0 >> us) != bx or (y0 >> us) != by or (z0 >> us) != bz:
                    err[0] = 1
                    break
                w = weights(fx, fy, fz)
                b = (z0 - oz) * vox.sz + (y0 - oy) * vox.sy + (x0 - ox)
                if arith.COMPOSITES:
                    a_s = opacity_at(vox, b, w)
                    if adjust and a_s > 0.0:
                        a_s = adjust_opacity(march, a_s)
                    if a_s > 0.0:
                        arith.add(params, acc, vox, b, w, a_s * trans)
                        trans = trans * (1.0 - a_s)
                else:
                    arith.add(params, acc, vox, b, w, 1.0)
            for ch in range(nch):
                out[s, ch] = acc[ch]
        if lz < 1 or ly < 1 or lx < 1:
            err[0] = 1

    kernel.__qualname__ = "brick_" + getattr(arith, "__name__", "arith").replace(".", "_")
    compiled = njit(parallel=True, cache=True)(kernel)
    _BRICK_KERNELS[arith] = compiled
    return compiled


def arithmetic(name: str) -> SampleArithmetic:
    """A sample arithmetic module by its import name (what travels to a remote worker)."""
    mod: SampleArithmetic = importlib.import_module(name)
    return mod


class BrickTask(NamedTuple):
    """Everything a brick pass needs besides the brick's voxels (small, picklable)."""

    arith: str  # the sample arithmetic's module name
    params: Any
    shape: tuple[int, int, int]
    size: int
    brick: BrickIndex
    cam: RayCamera
    march: March
    segments: Segments


def render_brick(task: BrickTask, values: np.ndarray, alpha: np.ndarray | None) -> np.ndarray:
    """The partials ``(m, C)`` of one brick's segments (module doc, step 2).

    ``values`` / ``alpha``: the brick's box (:func:`brick_box`) of the share (or colour)
    values and of the opacity (``None`` for an arithmetic without opacity).
    """
    arith = arithmetic(task.arith)
    grid = BrickGrid(task.shape, task.size)
    box = brick_box(grid, task.brick)
    want = tuple(s.stop - s.start for s in box)
    if values.ndim != 4 or values.shape[:3] != want:
        raise ValueError(
            f"brick {task.brick} needs values of shape {want} + (C,), got {values.shape}"
        )
    if alpha is None:
        alpha = np.zeros((1, 1, 1), dtype=np.float32)
        if arith.COMPOSITES:
            raise ValueError("a compositing arithmetic needs the brick's opacity")
    elif alpha.shape != want:
        raise ValueError(f"brick {task.brick} needs opacity of shape {want}, got {alpha.shape}")
    seg = task.segments
    out = np.empty((seg.pix.size, values.shape[3]), dtype=arith.ACC)
    err = np.zeros(1, dtype=np.int64)
    kernel = brick_kernel(arith)
    with KERNEL_LOCK:
        kernel(
            np.ascontiguousarray(values), np.ascontiguousarray(alpha, dtype=np.float32),
            np.asarray([s.start for s in box], dtype=np.int64),
            np.asarray(task.shape, dtype=np.int64), np.asarray(task.brick, dtype=np.int64),
            grid.shift, task.cam, task.march, task.params,
            seg.pix, seg.t_entry, seg.i0, seg.i1, out, err,
        )  # fmt: skip
    if err[0]:
        raise ValueError(f"segments given to brick {task.brick} leave the brick (another grid?)")
    return out


# -- step 3: compositing ------------------------------------------------------------------

_COMPOSITORS: dict[Any, Any] = {}


def compositor(arith: SampleArithmetic) -> Any:
    """``kernel(params, ptr, parts, out)``: per pixel, merge its segments' partials front to
    back (``arith.merge``); a pixel without segments gets 0."""
    if arith in _COMPOSITORS:
        return _COMPOSITORS[arith]
    sources = _source_hash(arith)

    def kernel(params: Any, ptr: np.ndarray, parts: np.ndarray, out: np.ndarray) -> None:
        if sources < 0:
            return
        for r in prange(ptr.size - 1):
            s0, s1 = ptr[r], ptr[r + 1]
            for ch in range(out.shape[1]):
                if s1 == s0:
                    out[r, ch] = 0
                    continue
                t = parts[s0, ch]
                for s in range(s0 + 1, s1):
                    t = arith.merge(params, t, parts[s, ch])
                out[r, ch] = t

    kernel.__qualname__ = "merge_" + getattr(arith, "__name__", "arith").replace(".", "_")
    compiled = njit(parallel=True, cache=True)(kernel)
    _COMPOSITORS[arith] = compiled
    return compiled


def composite_partials(
    arith: SampleArithmetic,
    params: Any,
    plan: BrickPlan,
    partials: Mapping[int, np.ndarray],
    channels: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The image ``(C (H, W, channels) of arith.ACC, A (H, W))`` from every brick's partials
    (``partials[flat]`` in :meth:`BrickPlan.segments` order); a brick of the plan with no
    partial is an error (never a hole in the image)."""
    parts = np.zeros((plan.nsegments, channels), dtype=arith.ACC)
    for flat in plan.bricks():
        got = partials.get(flat)
        ids = plan.segment_ids(flat)
        if got is None or got.shape != (ids.size, channels):
            raise ValueError(f"brick {plan.grid.unflat(flat)}: partial image missing or wrong")
        parts[ids] = got
    out = np.empty((plan.width * plan.height, channels), dtype=arith.ACC)
    with KERNEL_LOCK:
        compositor(arith)(params, plan.ptr, parts, out)
    return out.reshape(plan.height, plan.width, channels), plan.alpha


# -- the driver and the brick sources -----------------------------------------------------

#: ``render_parts(arith, params, plan, tasks) -> {flat: partial}``: the brick pass of every
#: brick of the plan (in process, or on a cluster).
BrickPass = Callable[
    [SampleArithmetic, Any, BrickPlan, dict[int, BrickTask]], Mapping[int, np.ndarray]
]


def brick_tasks(
    arith: SampleArithmetic,
    params: Any,
    plan: BrickPlan,
    geometry: Geometry,
    camera: Camera,
    march: March,
) -> dict[int, BrickTask]:
    """The :class:`BrickTask` of every brick with segments, by flat number."""
    cam = RayCamera.of(camera, geometry)
    g = plan.grid
    name = getattr(arith, "__name__", "")
    return {
        f: BrickTask(name, params, g.shape, g.size, g.unflat(f), cam, march, plan.segments(f))
        for f in plan.bricks()
    }


def cast_sort_last(
    arith: SampleArithmetic,
    params: Any,
    grids: OpacityGrids,
    geometry: Geometry,
    camera: Camera,
    march: March,
    grid: BrickGrid,
    channels: int,
    render_parts: BrickPass,
    timings: dict[str, float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Opacity pass, brick passes (``render_parts``), compositing: what ``cast_rays``
    returns for the same view, ``(C (H, W, channels), A (H, W))`` (module doc).

    ``timings``: filled with the seconds of each step (``plan_s``, ``bricks_s``,
    ``composite_s``) and the counts ``bricks`` and ``segments``."""
    if arith.COMPOSITES and not hasattr(arith, "merge"):
        raise ValueError(f"{arith!r} has no merge: it cannot be rendered in bricks")
    t0 = time.perf_counter()
    plan = plan_bricks(grids, geometry, camera, march, grid, composites=arith.COMPOSITES)
    tasks = brick_tasks(arith, params, plan, geometry, camera, march)
    t1 = time.perf_counter()
    parts = render_parts(arith, params, plan, tasks)
    t2 = time.perf_counter()
    out = composite_partials(arith, params, plan, parts, channels)
    if timings is not None:
        timings.update(
            plan_s=t1 - t0, bricks_s=t2 - t1, composite_s=time.perf_counter() - t2,
            bricks=float(len(tasks)), segments=float(plan.nsegments),
        )  # fmt: skip
    return out


class BrickSource(Protocol):
    """What may stand in for a values array (nz, ny, nx, C) in every renderer: ``cast_rays``
    calls :meth:`cast_bricked` instead of the one loop."""

    @property
    def shape(self) -> tuple[int, int, int, int]: ...

    @property
    def dtype(self) -> np.dtype[Any]: ...

    @property
    def ndim(self) -> int: ...

    @property
    def nbytes(self) -> int: ...

    def cast_bricked(
        self,
        arith: SampleArithmetic,
        params: Any,
        grids: OpacityGrids,
        geometry: Geometry,
        camera: Camera,
        march: March,
    ) -> tuple[np.ndarray, np.ndarray]: ...


class LocalBricks:
    """An in-process :class:`BrickSource` over a whole values array: every brick rendered
    here from its own box (the reference the distributed backend is tested against)."""

    def __init__(self, values: np.ndarray, size: int = BRICK) -> None:
        if values.ndim != 4:
            raise ValueError(f"values must be (nz, ny, nx, C), got {values.shape}")
        self.values = values
        self.grid = BrickGrid(values.shape[:3], size)
        self.rendered: list[int] = []  # bricks rendered by the last view (for tests)

    @property
    def shape(self) -> tuple[int, int, int, int]:
        s = self.values.shape
        return (int(s[0]), int(s[1]), int(s[2]), int(s[3]))

    @property
    def dtype(self) -> np.dtype[Any]:
        return self.values.dtype

    @property
    def ndim(self) -> int:
        return 4

    @property
    def nbytes(self) -> int:
        return int(self.values.nbytes)

    def _parts(
        self, arith: SampleArithmetic, params: Any, plan: BrickPlan, tasks: dict[int, BrickTask],
        alpha: np.ndarray,
    ) -> dict[int, np.ndarray]:  # fmt: skip
        out = {}
        for f, t in tasks.items():
            box = brick_box(self.grid, t.brick)
            a = alpha[box] if arith.COMPOSITES else None
            out[f] = render_brick(t, self.values[box], a)
        self.rendered = sorted(out)
        return out

    def cast_bricked(
        self,
        arith: SampleArithmetic,
        params: Any,
        grids: OpacityGrids,
        geometry: Geometry,
        camera: Camera,
        march: March,
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.values.shape[:3] != geometry.shape:
            raise ValueError(f"values {self.values.shape} do not match {geometry.shape}")

        def parts(
            a: SampleArithmetic, p: Any, plan: BrickPlan, tasks: dict[int, BrickTask]
        ) -> dict[int, np.ndarray]:
            # the dense opacity layout (cast_sort_last checks it), seen as (nz, ny, nx)
            return self._parts(a, p, plan, tasks, grids.alpha.reshape(geometry.shape))

        return cast_sort_last(
            arith, params, grids, geometry, camera, march, self.grid, self.values.shape[3], parts
        )


def bricked_values(values: np.ndarray, size: int = BRICK) -> np.ndarray:
    """``values`` wrapped as a :class:`LocalBricks` source, typed as the array it stands in
    for (pass it wherever a renderer takes the share or colour values)."""
    src: Any = LocalBricks(values, size)
    return src  # type: ignore[no-any-return]


__all__ = [
    "BrickPlan",
    "BrickSource",
    "BrickTask",
    "LocalBricks",
    "Segments",
    "brick_box",
    "brick_tasks",
    "bricked_values",
    "cast_sort_last",
    "composite_partials",
    "plan_bricks",
    "render_brick",
]
