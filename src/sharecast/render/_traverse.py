"""The shared ray traversal: rays, clipping, sample positions, trilinear weights, skipping.

Every renderer (plain float, share float, fixed-point mod q) runs the one traversal of the
compiled engine (:mod:`sharecast.engine`, ``csrc/traverse.hpp`` and ``csrc/loop.hpp``), so all
of them visit bit-identical sample positions with bit-identical trilinear weights D_v and
opacities A_s (DESIGN §1). This module holds what the engine reads — the public,
view-independent :class:`OpacityGrids` and the per-view :class:`March` — and states the
rules the engine implements.

Sample i of a ray sits at ``t_i = (i + j)·step`` (world units) for every integer i with
``t_near ≤ t_i ≤ t_far``, the ray's interval inside the box of voxel centres
``[0, n_x−1] × [0, n_y−1] × [0, n_z−1]`` (index space) intersected with the view's crop
box and clip half-spaces (:class:`sharecast.render.options.ViewOptions`); ``j ∈ [0, 1)`` is
the pixel's ray-start offset (:func:`jitter_offset`, 0 with jitter off). A sample's cell is
``x0 = min(⌊p_x⌋, n_x−2)`` (likewise y, z) and its weights are the products of
``f_x = p_x − x0`` and ``1 − f_x`` (paper eq. 1–2).

**Voxel storage (bricks).** The voxels are read through a brick table: the volume is cut
into bricks of 2^s voxels per side (:class:`sharecast.volume.BrickGrid`), the *pool* holds
the present bricks only, each as a contiguous B³ block (edge bricks padded) of values
(rows, C) and opacity (rows,), and the *table* gives each brick's slot in the pool or −1.
Voxel (x, y, z) of a present brick is pool row ``slot·B³ + (z & m)·B² + (y & m)·B + (x & m)``
(m = B − 1). A cell whose 8 corners lie in one brick (local x, y, z < m: all but about
3 of every 64 cells along an axis) is read in place with the strides B and B²; a cell on
a brick's far face is first gathered into an 8-voxel scratch cell (strides 2 and 4) with
absent corners read as 0. A cell whose corner-0 brick is absent has
A_v = 0 at all its corners (each lies within one voxel of that brick:
:mod:`sharecast.volume.bricks`)
and so A_s = 0: the loop skips it, which is exact for every compositing scheme. The dense
volume is the special case of one brick holding the whole grid (shift 62, mask 2^62 − 1,
strides n_x and n_x·n_y, table [0]), so there is one code path. Opacity is float32, or
uint8 u with the exact float32 lookup ``lut[u] = float32(u)/255`` (what the wire's uint8
opacity decodes to), the engine's template instance chosen from the pool's dtype.

Empty-space skipping (block-maximum and distance grids, exact) is :mod:`._skip`.

The ray ``p(t) = o + t·d`` of pixel (row, column) is built per ray in the engine with the
formulas of :func:`sharecast.render.rays.generate_rays`; the pixel's jitter offset j is
MurmurHash3's 32-bit finaliser of (c·0x9E3779B1 + r·0x85EBCA77) mod 2^32, divided by 2^32
(public: the pixel index only); the opacity adjustment is A' = min(1, s·g(A_s)) with g
piecewise linear through the curve's points.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

INF = math.inf

#: "No distance grid": one block that may hold opacity, addressed with a shift that maps
#: every cell to it (the loop then uses the coarse and fine grids).
NO_DIST = np.zeros((1, 1, 1), dtype=np.uint8)
NO_DIST_SHIFT = 63


class OpacityGrids(NamedTuple):
    """The public, view-independent arrays the loop reads: the opacity pool and brick
    table of the voxel storage (module doc), the two block-maximum grids (blocks of
    2^shift cells) for empty-space skipping and, optionally, the empty-space distance grid
    over blocks of 2^dist_shift cells (:func:`._skip.empty_distance`; :data:`NO_DIST` /
    :data:`NO_DIST_SHIFT`: none)."""

    alpha: np.ndarray  # (rows,) float32, or uint8 read through lut
    lut: np.ndarray  # (256,) float32: lut[u] = float32(u) / 255
    table: np.ndarray  # (bricks,) int64: slot of each brick in the pool, −1 = absent
    shift: np.uint64  # log2 of the brick edge (62: one brick, the dense volume)
    tby: np.uint64  # table strides: bricks per row (nbx) and per plane (nbx·nby)
    tbz: np.uint64
    sy: np.uint64  # voxel strides inside a brick (B and B², dense: n_x and n_x·n_y)
    sz: np.uint64
    bvol: np.uint64  # pool rows per slot
    nz: int  # the whole grid's size
    ny: int
    nx: int
    coarse: np.ndarray
    coarse_shift: int
    fine: np.ndarray
    fine_shift: int
    dist: np.ndarray = NO_DIST  # uint8
    dist_shift: int = NO_DIST_SHIFT


class March(NamedTuple):
    """How a ray is walked: sample spacing (world units), termination threshold τ (stop
    once T < τ), whether to skip empty blocks, and the view-time controls in index space
    (:class:`sharecast.render.options.ViewOptions`): per-pixel jitter on/off, the crop box
    ``box`` (2, 3) = [lo, hi] (already inside the grid's box), clip ``planes`` (m, 4) rows
    (a, b) keeping a·idx + b ≥ 0, and the opacity adjustment A' = min(1, s·g(A)) with g
    piecewise linear through (curve_a, curve_g) (identity when empty)."""

    step: float
    tau: float
    skip: bool
    jitter: bool
    box: np.ndarray
    planes: np.ndarray
    opacity_scale: float
    curve_a: np.ndarray
    curve_g: np.ndarray
    curve_slope: np.ndarray


def march_of(
    step: float,
    tau: float,
    skip: bool,
    shape: tuple[int, int, int],
    spacing: Any,
    origin: Any,
    options: Any = None,
) -> March:
    """The :class:`March` of a view: ``options`` a ``ViewOptions`` or ``None`` (no jitter,
    no clipping, no opacity change; ``tau`` as given)."""
    from .options import PLAIN_OPTIONS

    o = PLAIN_OPTIONS if options is None else options
    ca, cg, cs = o.curve_arrays()
    return March(
        float(step),
        float(o.resolve_tau(tau)),
        bool(skip),
        bool(o.jitter),
        o.index_box(shape, spacing, origin),
        np.ascontiguousarray(o.index_planes(spacing, origin), dtype=np.float64),
        float(o.opacity_scale),
        ca,
        cg,
        cs,
    )


#: float32(u) / 255 for every uint8 opacity u: exactly what the wire's uint8 opacity
#: decodes to (``u8.astype(float32) / float32(255)``)
ALPHA_LUT = np.arange(256, dtype=np.float32) / np.float32(255)
