"""The per-ray loop, written once and compiled once per sample arithmetic.

Every renderer walks the same samples (:mod:`sharecast.render._traverse`) front to back
over the ray's clipped interval and, when it composites by opacity (DESIGN §1; the
paper's eq. 5 indexes back to front, it is the same sum),

    O_i = A_{s_i} · T_i,   T_{i+1} = T_i · (1 − A_{s_i}),   T_1 = 1,   A = 1 − T,

skipping blocks of zero opacity (A_s = 0 there, so O_i = 0: exact) and stopping once
T < τ. What a renderer adds per sample — O_i·C_s in float, the fixed-point O_i^(f)·C'_s
mod q, or a future sum without opacity — is its **sample arithmetic**, a module (see
:class:`SampleArithmetic`) holding

* ``CHANNELS`` (optional) — the accumulators per ray when they are not one per pool
  column (a packed pool, :mod:`._fixed_packed`: 3 channels in 2 words);
* ``ACC`` — the accumulators' numpy dtype (float64, int64 …): one per channel, zeroed at
  the start of each ray, written to ``out_c[ray]`` at its end;
* ``COMPOSITES`` — True: the loop runs the recurrence above and calls ``add`` for the
  samples with A_s > 0 with weight O_i; False: no opacity, no skipping, no termination,
  ``add`` for every sample with weight 1 (``out_a`` is then 0);
* ``add(params, acc, vox, b, w, weight)`` — an ``njit(inline="always")`` function adding
  the sample's contribution to ``acc`` (the corner-0 voxel index ``b`` and the trilinear
  weights ``w`` locate the sample in ``vox``; ``params`` is the arithmetic's own
  NamedTuple of constants).

:func:`traversal_kernel` closes the loop over the arithmetic module — the galois pattern
of one algorithm compiled per field: numba sees ``arith.add`` and ``arith.COMPOSITES`` as
compile-time constants, inlines ``add`` into the loop and drops the branches that do not
apply. The closure holds the module, not the jitted functions, so numba's on-disk cache
keys it by the module's name and survives processes; numba checks only this file's time
stamp, so the closure also holds a hash of the sources the kernel inlines (the
arithmetic's module, ``render/``, ``field/``), and an edit there recompiles.
:func:`cast_rays` is the Python entry: it allocates the outputs and runs the kernel under
the process-wide kernel lock.

**Adding a specialisation** (e.g. a secret-shared X-ray sum Σ_i Σ_v D_v C_v·w^(f) mod q):
write a module with ``ACC = np.int64``, ``COMPOSITES = False``, a NamedTuple of its
constants (q, the fixed-point step weight w^(f)) and an ``add`` that reduces the 8-corner
sum mod q and adds its product with w^(f) into ``acc`` mod q (the ``_fixed`` helpers
``fixed_weights``, ``channel_mod`` and :func:`sharecast.field.reduce_float` do the
arithmetic); then call ``cast_rays(module, params, shares, grids, geometry, camera,
step=…, tau=0.0, skip=False, options=…)``. The loop itself is not copied or edited.

**Brick segments** (sort-last compositing, :mod:`sharecast.render.bricked`): every
arithmetic defines ``merge(params, total, part)`` (how the accumulators of two consecutive
stretches of a ray combine: ``total + part`` in float, mod q for SR-MPVR); a compositing
one accumulates each ray **per brick segment**: the bricks of :class:`~sharecast.volume.bricks.
BrickGrid` (edge ``segment``, default 64; a sample belongs to the brick of its cell
``(x0, y0, z0) >> log2 segment``), ``acc`` restarting at 0 where the brick changes and the
closed segments merged front to back, ``total = merge(… merge(P_1, P_2) …, P_m)``. A ray
in one brick gives ``P_1`` itself, bit-identical to an unsegmented loop; a brick renderer
that computes the same ``P_b`` elsewhere and merges them in the same order gives the
same bits (float) or the same value mod q. A sum without opacity (``COMPOSITES = False``)
is not segmented. The kernel reaches ``add`` and ``merge`` through the module, never as
captured functions: numba keys its on-disk cache by the pickled closure, and a captured
dispatcher pickles with a per-process id (every process would compile again).

**View-time controls** (:class:`~sharecast.render.options.ViewOptions`, all public): the
ray's sample range is clipped to the crop box and clip half-spaces (every arithmetic:
public geometry), sample i sits at ``(i + j)·step`` with the pixel's jitter offset j, and
for compositing arithmetics the sample opacity is adjusted, A' = min(1, s·g(A_s)), before
O_i and T are formed; all of it inside this one loop, so every arithmetic sees the same.
"""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Any, Protocol

import numba
import numpy as np
from numba import njit, prange

from ..volume.bricks import BRICK, BrickGrid
from ._lock import KERNEL_LOCK
from ._skip import empty_skip
from ._traverse import (
    ABSENT,
    March,
    OpacityGrids,
    Voxels,
    Weights,
    adjust_opacity,
    cell_index,
    jitter_offset,
    locate,
    march_of,
    opacity_at,
    ray_at,
    sample_range,
    scratch_of,
    voxels_of,
    weights,
)
from .camera import Camera
from .options import ViewOptions
from .rays import Geometry, RayCamera

#: Rays per work item of the parallel loop (per-item scratch is allocated once).
RAYS_PER_ITEM = 64
#: Work items handed to a worker thread at a time: small, because ray costs vary a lot
#: across the image.
ITEM_CHUNK = 4
#: Segment (brick) edge of every compositing loop, unless :func:`segment_size` says otherwise.
_SEGMENT: ContextVar[int] = ContextVar("sharecast_render_segment", default=BRICK)


@contextmanager
def segment_size(size: int) -> Iterator[None]:
    """Render with brick segments of edge ``size`` (a power of two ≥ 2) inside the block
    (module doc): a bricked render with ``BrickGrid(shape, size)`` matches it bit for bit."""
    BrickGrid((2, 2, 2), size)  # validates
    token = _SEGMENT.set(int(size))
    try:
        yield
    finally:
        _SEGMENT.reset(token)


def current_segment() -> int:
    """The brick segment edge renders use now (default :data:`~sharecast.volume.bricks.BRICK`)."""
    return _SEGMENT.get()


class SampleArithmetic(Protocol):
    """What a sample arithmetic module provides (module docstring)."""

    @property
    def ACC(self) -> type[np.generic]:
        """The accumulators' dtype (also ``out_c``'s)."""
        ...

    @property
    def COMPOSITES(self) -> bool:
        """True: front-to-back compositing by opacity, with skipping and termination."""
        ...

    @property
    def add(self) -> Callable[[Any, np.ndarray, Voxels, np.uint64, Weights, float], None]:
        """``add(params, acc, vox, b, w, weight)``, ``njit(inline="always")``."""
        ...

    @property
    def merge(self) -> Callable[[Any, Any, Any], Any]:
        """``merge(params, total, part)``: two consecutive stretches' accumulators combined."""
        ...


def _source_hash(arith: object) -> int:
    """A 63-bit hash of the arithmetic's source file and of every module of ``render/``
    and ``field/`` (what the kernel inlines or links)."""
    here = Path(__file__).resolve().parent
    files = [Path(inspect.getfile(arith)).resolve()]  # type: ignore[arg-type]
    files += sorted(here.glob("*.py")) + sorted((here.parent / "field").glob("*.py"))
    h = hashlib.sha256()
    for f in files:
        h.update(f.read_bytes())
    return int.from_bytes(h.digest()[:8], "little") >> 1


_KERNELS: dict[SampleArithmetic, Any] = {}


def traversal_kernel(arith: SampleArithmetic) -> Any:
    """The parallel ray-casting kernel specialised to ``arith`` (compiled on first call;
    one per arithmetic and process).

    ``kernel(values, grids, cam, march, params, out_c, out_a)`` renders every ray of
    ``cam`` through the pool ``values`` (rows, C) addressed by ``grids`` into ``out_c``
    (N, C) of dtype ``arith.ACC`` and ``out_a`` (N,) float64 = 1 − T.
    """
    if arith in _KERNELS:
        return _KERNELS[arith]
    sources = _source_hash(arith)
    # the closure holds the module and plain values only (module doc: numba's cache key)
    segmented = arith.COMPOSITES
    channels = int(getattr(arith, "CHANNELS", 0))  # 0: one per pool column
    none = np.uint64(0xFFFFFFFFFFFFFFFF)

    def kernel(
        values: np.ndarray,
        grids: OpacityGrids,
        cam: RayCamera,
        march: March,
        params: Any,
        seg_shift: int,
        out_c: np.ndarray,
        out_a: np.ndarray,
    ) -> None:
        if sources < 0:  # never: it puts the source hash into numba's cache key
            return
        us = np.uint64(seg_shift)
        nz, ny, nx = grids.nz, grids.ny, grids.nx
        nch = channels if channels > 0 else values.shape[1]
        vox = voxels_of(values, grids)
        nrays = out_a.size
        adjust = march.opacity_scale != 1.0 or march.curve_a.size > 0
        step = march.step
        inv_step = 1.0 / step
        nitems = (nrays + RAYS_PER_ITEM - 1) // RAYS_PER_ITEM
        for item in prange(nitems):
            acc = np.zeros(nch, dtype=arith.ACC)
            tot = np.zeros(nch, dtype=arith.ACC)
            cell8 = scratch_of(vox)
            for r in range(item * RAYS_PER_ITEM, min(nrays, (item + 1) * RAYS_PER_ITEM)):
                acc[:] = 0
                cur = none  # the brick of the open segment (none yet)
                closed = 0  # segments merged into tot
                ray = ray_at(cam, r)
                jit = 0.0
                if march.jitter:
                    row = r // cam.width
                    jit = jitter_offset(r - row * cam.width, row)
                i0, i1 = sample_range(ray, march, jit)
                trans = 1.0
                i = i0
                while i <= i1:
                    x0, y0, z0, fx, fy, fz = locate(ray, (i + jit) * step, nx, ny, nz)
                    if arith.COMPOSITES and march.skip:
                        nxt = empty_skip(grids, ray, x0, y0, z0, i, inv_step, jit)
                        if nxt >= 0:
                            i = nxt
                            continue
                    k = cell_index(vox, cell8, x0, y0, z0)
                    if k == ABSENT:  # corner 0's brick is absent: A_s = 0 (exact skip)
                        i += 1
                        continue
                    w = weights(fx, fy, fz)
                    # the cell's voxels: the pool at row b, or the gathered cell at row 0
                    # (two calls, not one Voxels variable: no struct copies per sample)
                    b = np.uint64(k) if k >= 0 else np.uint64(0)
                    if arith.COMPOSITES:
                        a_s = opacity_at(vox, b, w) if k >= 0 else opacity_at(cell8, b, w)
                        if adjust and a_s > 0.0:
                            a_s = adjust_opacity(march, a_s)
                        if a_s > 0.0:
                            if segmented:
                                key = ((z0 >> us) << np.uint64(42)) | ((y0 >> us) << np.uint64(21))
                                key |= x0 >> us
                                if key != cur:
                                    if cur != none:
                                        for ch in range(nch):
                                            tot[ch] = (
                                                acc[ch]
                                                if closed == 0
                                                else arith.merge(params, tot[ch], acc[ch])
                                            )
                                            acc[ch] = 0
                                        closed += 1
                                    cur = key
                            if k >= 0:
                                arith.add(params, acc, vox, b, w, a_s * trans)
                            else:
                                arith.add(params, acc, cell8, b, w, a_s * trans)
                            trans = trans * (1.0 - a_s)
                            if trans < march.tau:
                                break
                    elif k >= 0:
                        arith.add(params, acc, vox, b, w, 1.0)
                    else:
                        arith.add(params, acc, cell8, b, w, 1.0)
                    i += 1
                for ch in range(nch):
                    out_c[r, ch] = acc[ch] if closed == 0 else arith.merge(params, tot[ch], acc[ch])
                out_a[r] = 1.0 - trans

    # one cache index per arithmetic (numba names it after the qualname): an index holds
    # the signatures, whose NamedTuple types another process could not always import
    kernel.__qualname__ = "kernel_" + getattr(arith, "__name__", "arith").replace(".", "_")
    compiled = njit(parallel=True, cache=True)(kernel)
    _KERNELS[arith] = compiled
    return compiled


def cast_rays(
    arith: SampleArithmetic,
    params: Any,
    values: np.ndarray,
    grids: OpacityGrids,
    geometry: Geometry,
    camera: Camera,
    *,
    step: float,
    tau: float,
    skip: bool,
    options: ViewOptions | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Run the loop with ``arith`` over ``values``: returns the per-pixel accumulators
    (H, W, C) of dtype ``arith.ACC`` and the pixel opacity 1 − T (H, W).

    ``values``: the dense volume (nz, ny, nx, C) when ``grids`` is dense (one brick), or
    the brick pool (rows, C) that ``grids`` addresses (:mod:`._traverse`). ``options``
    (:class:`~sharecast.render.options.ViewOptions`) adds the view-time controls: crop box
    and clip planes (every arithmetic), jitter (every arithmetic), the opacity adjustment
    (compositing arithmetics only) and ``options.tau`` (overrides ``tau`` when set).
    ``None``: none of them (fixed ray start, ``tau`` as given).
    """
    march = march_of(step, tau, skip, geometry.shape, geometry.spacing, geometry.origin, options)
    bricked = getattr(values, "cast_bricked", None)
    if bricked is not None:  # a brick source (sharecast.render.bricked): sort-last
        out: tuple[np.ndarray, np.ndarray] = bricked(arith, params, grids, geometry, camera, march)
        return out
    rows = int(grids.alpha.shape[0])
    if (grids.nz, grids.ny, grids.nx) != tuple(geometry.shape):
        raise ValueError(f"opacity grids of another grid than {geometry.shape}")
    if values.ndim == 4:
        if values.shape[:3] != geometry.shape or rows != int(np.prod(geometry.shape)):
            raise ValueError(
                f"colour or share values must have shape {geometry.shape} + (C,) "
                f"(or be the brick pool of a bricked volume), got {values.shape}"
            )
        pool = np.ascontiguousarray(values).reshape(rows, values.shape[3])
    elif values.ndim == 2 and values.shape[0] == rows:
        pool = np.ascontiguousarray(values)
    else:
        raise ValueError(
            f"values of shape {values.shape} are neither the volume {geometry.shape} + (C,) "
            f"nor the brick pool ({rows}, C) of its opacity grids"
        )
    if not arith.COMPOSITES and bool((grids.table < 0).any()):
        raise ValueError("a sum without opacity reads every voxel: it needs a dense volume")
    n = camera.width * camera.height
    channels = int(getattr(arith, "CHANNELS", 0)) or pool.shape[1]
    out_c = np.empty((n, channels), dtype=arith.ACC)
    out_a = np.empty(n, dtype=np.float64)
    kernel = traversal_kernel(arith)
    seg_shift = current_segment().bit_length() - 1
    with KERNEL_LOCK, numba.parallel_chunksize(ITEM_CHUNK):
        kernel(
            pool,
            grids,
            RayCamera.of(camera, geometry),
            march,
            params,
            seg_shift,
            out_c,
            out_a,
        )
    h, w = camera.height, camera.width
    return out_c.reshape(h, w, -1), out_a.reshape(h, w)
