"""The per-ray loop, written once (``engine/csrc/loop.hpp``) and compiled ahead of time once
per sample arithmetic (``engine/csrc/arith.hpp``).

Every renderer walks the same samples (:mod:`sharecast.render._traverse`) front to back
over the ray's clipped interval and, when it composites by opacity (DESIGN §1; the
paper's eq. 5 indexes back to front, it is the same sum),

    O_i = A_{s_i} · T_i,   T_{i+1} = T_i · (1 − A_{s_i}),   T_1 = 1,   A = 1 − T,

skipping blocks of zero opacity (A_s = 0 there, so O_i = 0: exact) and stopping once
T < τ. What a renderer adds per sample — O_i·C_s in float, the fixed-point O_i^(f)·C'_s
mod q, a sum without opacity — is its **sample arithmetic**: a C++ struct in
``arith.hpp`` with ``add`` (the sample's contribution to the accumulators) and ``merge``
(two consecutive stretches of a ray combined), and a Python module here naming it
(:class:`SampleArithmetic`):

* ``KIND`` — the engine's name: ``float`` (:mod:`._float`), ``fixed`` (:mod:`._fixed`),
  ``packed`` (:mod:`._fixed_packed`), ``raysum`` (:mod:`._raysum`), ``xray`` (:mod:`._xray`);
* ``CHANNELS`` (optional) — the accumulators per ray when they are not one per pool
  column (a packed pool: 3 channels in 2 words);
* ``ACC`` — the accumulators' numpy dtype (float64 or int64), also ``out_c``'s;
* ``COMPOSITES`` — True: the loop runs the recurrence above and calls ``add`` for the
  samples with A_s > 0 with weight O_i; False: no opacity, no skipping, no termination,
  ``add`` for every sample with weight 1 (``out_a`` is then 0).

``cast_loop`` in ``loop.hpp`` is a template on the arithmetic (the galois pattern of one
algorithm compiled per field): the compiler inlines ``add`` into the loop and drops the
branches that do not apply. The brick planner and the brick pass of
:mod:`sharecast.render.bricked` are instances of the same template.

**Adding a specialisation** (e.g. a secret-shared X-ray sum Σ_i Σ_v D_v C_v·w^(f) mod q):
write a struct in ``arith.hpp`` with ``add``/``merge`` (``field.hpp`` has ``mulmod``,
``reduce_float``, ``mulred_float``), instantiate ``cast_loop`` for it in a ``loop_*.cpp``,
name it in ``module.cpp``'s ``arith_of``, and add a module here with ``KIND``; then call
``cast_rays(module, params, shares, grids, geometry, camera, step=…, tau=0.0,
skip=False, options=…)``. The loop itself is not copied or edited.

**Brick segments** (sort-last compositing, :mod:`sharecast.render.bricked`): a compositing
arithmetic accumulates each ray **per brick segment**: the bricks of
:class:`~sharecast.volume.bricks.BrickGrid` (edge ``segment``, default 64; a sample
belongs to the brick of its cell ``(x0, y0, z0) >> log2 segment``), ``acc`` restarting at
0 where the brick changes and the closed segments merged front to back,
``total = merge(… merge(P_1, P_2) …, P_m)``. A ray in one brick gives ``P_1`` itself,
bit-identical to an unsegmented loop; a brick renderer that computes the same ``P_b``
elsewhere and merges them in the same order gives the same bits (float) or the same
value mod q. A sum without opacity (``COMPOSITES = False``) is not segmented.

**View-time controls** (:class:`~sharecast.render.options.ViewOptions`, all public): the
ray's sample range is clipped to the crop box and clip half-spaces (every arithmetic:
public geometry), sample i sits at ``(i + j)·step`` with the pixel's jitter offset j, and
for compositing arithmetics the sample opacity is adjusted, A' = min(1, s·g(A_s)), before
O_i and T are formed; all of it inside this one loop, so every arithmetic sees the same.

**Threads**: one OpenMP team per render, at most :func:`sharecast.engine.threads`; rays
in work items of 64, handed out 4 at a time (ray costs vary a lot across an image).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, Protocol

import numpy as np

from .. import engine
from ..volume.bricks import BRICK, BrickGrid
from ._lock import KERNEL_LOCK
from ._traverse import OpacityGrids, march_of
from .camera import Camera
from .options import ViewOptions
from .rays import Geometry, RayCamera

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
    def KIND(self) -> str:
        """The engine's name of the arithmetic (:data:`sharecast.engine.ARITHMETICS`)."""
        ...

    @property
    def ACC(self) -> type[np.generic]:
        """The accumulators' dtype (also ``out_c``'s)."""
        ...

    @property
    def COMPOSITES(self) -> bool:
        """True: front-to-back compositing by opacity, with skipping and termination."""
        ...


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
        pool = engine.values(values).reshape(rows, values.shape[3])
    elif values.ndim == 2 and values.shape[0] == rows:
        pool = engine.values(values)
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
    seg_shift = current_segment().bit_length() - 1
    cam = RayCamera.of(camera, geometry)
    with KERNEL_LOCK:
        engine.cast(arith.KIND, pool, grids, cam, march, params, seg_shift, out_c, out_a)
    h, w = camera.height, camera.width
    return out_c.reshape(h, w, -1), out_a.reshape(h, w)
