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

from .. import engine
from ..volume.bricks import BRICK, BrickGrid, BrickIndex
from ._lock import KERNEL_LOCK
from ._loop import SampleArithmetic
from ._traverse import ALPHA_LUT, March, OpacityGrids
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
    err = False
    for r0 in range(0, n, chunk):
        m = min(chunk, n - r0)
        sb = np.empty((m, cap), dtype=np.int64)
        st = np.empty((m, cap), dtype=np.float64)
        s0 = np.empty((m, cap), dtype=np.int64)
        s1 = np.empty((m, cap), dtype=np.int64)
        with KERNEL_LOCK:
            err |= not engine.plan(
                grids, cam, march, bool(composites), grid.shift, counts, r0,
                nseg[r0 : r0 + m], sb, st, s0, s1, alpha[r0 : r0 + m],
            )  # fmt: skip
        keep = np.arange(cap)[None, :] < nseg[r0 : r0 + m, None]
        parts.append((sb[keep], st[keep], s0[keep], s1[keep]))
    if err:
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


def _float_opacity(alpha: np.ndarray) -> np.ndarray:
    """A brick's opacity as float32 A_v: uint8 u through the lut (float32(u)/255, what the
    one loop reads for the same voxel), anything else converted to float32."""
    if alpha.dtype == np.uint8:
        return np.ascontiguousarray(ALPHA_LUT[alpha])
    return np.ascontiguousarray(alpha, dtype=np.float32)


def render_brick(task: BrickTask, values: np.ndarray, alpha: np.ndarray | None) -> np.ndarray:
    """The partials ``(m, C)`` of one brick's segments (module doc, step 2): the one
    traversal's brick instance (``engine/csrc/loop.hpp``: ``brick_loop``). For every
    segment, T restarts at ``T_entry`` and the samples ``i_first … i_last`` are walked with
    their global indices, so positions, weights and every O_i = A_s·T are the single pass's;
    the engine refuses (``ValueError``) a segment with a sample outside the brick.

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
    with KERNEL_LOCK:
        inside = engine.brick(
            arith.KIND, engine.values(values), _float_opacity(alpha),
            np.asarray([s.start for s in box], dtype=np.int64),
            np.asarray(task.shape, dtype=np.int64), np.asarray(task.brick, dtype=np.int64),
            grid.shift, task.cam, task.march, task.params,
            np.ascontiguousarray(seg.pix), np.ascontiguousarray(seg.t_entry),
            np.ascontiguousarray(seg.i0), np.ascontiguousarray(seg.i1), out,
        )  # fmt: skip
    if not inside:
        raise ValueError(f"segments given to brick {task.brick} leave the brick (another grid?)")
    return out


# -- step 3: compositing ------------------------------------------------------------------


def composite_partials(
    arith: SampleArithmetic,
    params: Any,
    plan: BrickPlan,
    partials: Mapping[int, np.ndarray],
    channels: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The image ``(C (H, W, channels) of arith.ACC, A (H, W))`` from every brick's partials
    (``partials[flat]`` in :meth:`BrickPlan.segments` order); a brick of the plan with no
    partial is an error (never a hole in the image).

    Per pixel r, ``C_r = merge(… merge(P_1, P_2) …, P_m)`` over its segments front to back
    (the arithmetic's ``merge``: ``+`` in float, ``+ mod q`` for SR-MPVR); 0 without
    segments."""
    parts = np.zeros((plan.nsegments, channels), dtype=arith.ACC)
    for flat in plan.bricks():
        got = partials.get(flat)
        ids = plan.segment_ids(flat)
        if got is None or got.shape != (ids.size, channels):
            raise ValueError(f"brick {plan.grid.unflat(flat)}: partial image missing or wrong")
        parts[ids] = got
    out = np.empty((plan.width * plan.height, channels), dtype=arith.ACC)
    with KERNEL_LOCK:
        engine.composite(arith.KIND, params, plan.ptr, parts, out)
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
    if arith.KIND not in ("float", "fixed", "raysum", "xray"):
        raise ValueError(f"{arith!r} cannot be rendered in bricks (packed pools are not)")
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
