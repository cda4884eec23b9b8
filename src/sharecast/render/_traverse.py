"""The shared ray traversal: rays, clipping, sample positions, trilinear weights, skipping.

Every renderer (plain float, share float, fixed-point mod q) runs the one per-ray loop of
:mod:`sharecast.render._loop`, built from these inlined numba helpers, so all of them visit
bit-identical sample positions with bit-identical trilinear weights D_v and opacities A_s
(DESIGN §1).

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
absent corners read as 0 (:func:`cell_index`). A cell whose corner-0 brick is absent has
A_v = 0 at all its corners (each lies within one voxel of that brick:
:mod:`sharecast.volume.bricks`)
and so A_s = 0: the loop skips it, which is exact for every compositing scheme. The dense
volume is the special case of one brick holding the whole grid (shift 62, mask 2^62 − 1,
strides n_x and n_x·n_y, table [0]), so there is one code path. Opacity is float32, or
uint8 u with the exact float32 lookup ``lut[u] = float32(u)/255`` (what the wire's uint8
opacity decodes to), chosen at compile time from the pool's dtype (:func:`alpha_value`).

Empty-space skipping (block-maximum and distance grids, exact) is :mod:`._skip`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit, types
from numba.extending import overload

from .rays import RayCamera

INF = math.inf

#: Trilinear weights (or their fixed-point roundings) of the 8 corners, corner index
#: c = 4·dz + 2·dy + dx for the corner ``(x0 + dx, y0 + dy, z0 + dz)``.
Weights = tuple[float, float, float, float, float, float, float, float]
FixedWeights = tuple[int, int, int, int, int, int, int, int]


class Ray(NamedTuple):
    """A ray ``p(t) = o + t·d`` in voxel-index space, with ``i = 1/d`` per axis (0 where
    the ray does not move along the axis)."""

    ox: float
    oy: float
    oz: float
    dx: float
    dy: float
    dz: float
    ix: float
    iy: float
    iz: float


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


class Voxels(NamedTuple):
    """What a sample arithmetic reads at a sample: the voxel values (rows, C) and opacity
    (rows,) of the brick pool (the whole volume flattened when dense), the y and z strides
    inside a brick (uint64), and the brick addressing of :class:`OpacityGrids` (module
    doc). ``channel_at(vox, ch, b, w)`` and ``opacity_at(vox, b, w)`` read the 8 corners of
    the cell whose corner 0 is row ``b`` at ``b``, ``b + 1``, ``b + sy``, … ``b + sz + sy + 1``
    (:func:`cell_index` makes that true for every cell)."""

    values: np.ndarray
    alpha: np.ndarray
    sy: np.uint64
    sz: np.uint64
    lut: np.ndarray
    table: np.ndarray
    shift: np.uint64
    mask: np.uint64
    tby: np.uint64
    tbz: np.uint64
    bvol: np.uint64


@njit(inline="always", cache=True)
def voxels_of(values: np.ndarray, grids: OpacityGrids) -> Voxels:
    """The :class:`Voxels` of pool ``values`` (rows, C) read through ``grids``."""
    return Voxels(
        values,
        grids.alpha,
        grids.sy,
        grids.sz,
        grids.lut,
        grids.table,
        grids.shift,
        (np.uint64(1) << grids.shift) - np.uint64(1),
        grids.tby,
        grids.tbz,
        grids.bvol,
    )


#: float32(u) / 255 for every uint8 opacity u: exactly what the wire's uint8 opacity
#: decodes to (``u8.astype(float32) / float32(255)``)
ALPHA_LUT = np.arange(256, dtype=np.float32) / np.float32(255)


@njit(inline="always", cache=True)
def dense_voxels(values: np.ndarray, alpha: np.ndarray, sy: np.uint64, sz: np.uint64) -> Voxels:
    """The :class:`Voxels` of one dense block: ``values`` (rows, C) and ``alpha`` (rows,)
    with strides ``sy``, ``sz`` (row b's cell corners at b + 1, b + sy, b + sz, …), no
    brick table (the dense layout: one brick). Used by brick renderers that address a
    brick's own arrays (:mod:`sharecast.render.bricked`)."""
    one = np.uint64(1)
    return Voxels(
        values,
        alpha,
        sy,
        sz,
        ALPHA_LUT,
        np.zeros(1, dtype=np.int64),
        np.uint64(62),
        (one << np.uint64(62)) - one,
        one,
        one,
        np.uint64(alpha.shape[0]),
    )


def alpha_value(a: np.ndarray, lut: np.ndarray, k: Any) -> Any:
    """Opacity A_v at pool row ``k``: ``lut[a[k]]`` for uint8 ``a``, else ``a[k]`` (numba
    picks the branch at compile time from ``a``'s dtype)."""
    return lut[a[k]] if a.dtype == np.uint8 else a[k]


@overload(alpha_value, inline="always")
def _alpha_value(a: Any, lut: Any, k: Any) -> Any:
    if isinstance(a.dtype, types.Integer):

        def by_lut(a: Any, lut: Any, k: Any) -> Any:
            return lut[a[k]]

        return by_lut

    def direct(a: Any, lut: Any, k: Any) -> Any:
        return a[k]

    return direct


@njit(inline="always", cache=True)
def inverse(d: float) -> float:
    """1/d, or 0 for an axis the ray does not move along."""
    return 1.0 / d if d != 0.0 else 0.0


@njit(inline="always", cache=True)
def ray_at(cam: RayCamera, r: int) -> Ray:
    """Ray r (pixel row r // W, column r % W) in voxel-index space.

    The same formulas as :func:`sharecast.render.rays.generate_rays` (numpy), evaluated
    per ray inside the parallel kernels: u = (2(c + ½)/W − 1)·aspect, v = 1 − 2(row + ½)/H;
    perspective: o = eye, d = normalize(f + tan(fov/2)(u·right + v·up)); parallel:
    o = eye + scale·(u·right + v·up), d = f; then o ← (o − origin)/spacing, d ← d/spacing.
    """
    row = r // cam.width
    col = r - row * cam.width
    u = ((2.0 * (col + 0.5) / cam.width) - 1.0) * cam.aspect
    v = 1.0 - 2.0 * (row + 0.5) / cam.height
    e, f, rt, up = cam.eye, cam.forward, cam.right, cam.up
    if cam.parallel:
        s = cam.parallel_scale
        ox = e[0] + s * (u * rt[0] + v * up[0])
        oy = e[1] + s * (u * rt[1] + v * up[1])
        oz = e[2] + s * (u * rt[2] + v * up[2])
        dx, dy, dz = f[0], f[1], f[2]
    else:
        th = cam.tan_half_fov
        ox, oy, oz = e[0], e[1], e[2]
        dx = f[0] + th * (u * rt[0] + v * up[0])
        dy = f[1] + th * (u * rt[1] + v * up[1])
        dz = f[2] + th * (u * rt[2] + v * up[2])
        nrm = np.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / nrm, dy / nrm, dz / nrm
    org, sp = cam.origin, cam.spacing
    dx, dy, dz = dx / sp[0], dy / sp[1], dz / sp[2]
    return Ray(
        (ox - org[0]) / sp[0],
        (oy - org[1]) / sp[1],
        (oz - org[2]) / sp[2],
        dx,
        dy,
        dz,
        inverse(dx),
        inverse(dy),
        inverse(dz),
    )


@njit(inline="always", cache=True)
def slab(o: float, d: float, hi: float, tn: float, tf: float) -> tuple[float, float]:
    """Intersect the running interval [tn, tf] with the slab 0 ≤ o + t·d ≤ hi."""
    if d == 0.0:
        if o < 0.0 or o > hi:
            return 1.0, 0.0
        return tn, tf
    t1 = (0.0 - o) / d
    t2 = (hi - o) / d
    if t1 > t2:
        t1, t2 = t2, t1
    if t1 > tn:
        tn = t1
    if t2 < tf:
        tf = t2
    return tn, tf


@njit(inline="always", cache=True)
def slab_range(
    o: float, d: float, lo: float, hi: float, tn: float, tf: float
) -> tuple[float, float]:
    """Intersect the running interval [tn, tf] with the slab lo ≤ o + t·d ≤ hi."""
    return slab(o - lo, d, hi - lo, tn, tf)


@njit(inline="always", cache=True)
def half_space(ray: Ray, pl: np.ndarray, k: int, tn: float, tf: float) -> tuple[float, float]:
    """Intersect [tn, tf] with the half-space a·p(t) + b ≥ 0 of plane row k."""
    g0 = pl[k, 0] * ray.ox + pl[k, 1] * ray.oy + pl[k, 2] * ray.oz + pl[k, 3]
    g1 = pl[k, 0] * ray.dx + pl[k, 1] * ray.dy + pl[k, 2] * ray.dz
    if g1 == 0.0:
        if g0 < 0.0:
            return 1.0, 0.0
        return tn, tf
    t = -g0 / g1
    if g1 > 0.0:
        if t > tn:
            tn = t
    elif t < tf:
        tf = t
    return tn, tf


@njit(inline="always", cache=True)
def jitter_offset(col: int, row: int) -> float:
    """The pixel's ray-start offset j ∈ [0, 1): MurmurHash3's 32-bit finaliser of
    (c·0x9E3779B1 + r·0x85EBCA77) mod 2^32, divided by 2^32 (public: pixel index only)."""
    m = np.uint64(0xFFFFFFFF)
    h = (np.uint64(col) * np.uint64(0x9E3779B1) + np.uint64(row) * np.uint64(0x85EBCA77)) & m
    h = h ^ (h >> np.uint64(16))
    h = (h * np.uint64(0x85EBCA6B)) & m
    h = h ^ (h >> np.uint64(13))
    h = (h * np.uint64(0xC2B2AE35)) & m
    h = h ^ (h >> np.uint64(16))
    return float(h) * (1.0 / 4294967296.0)


@njit(inline="always", cache=True)
def sample_range(ray: Ray, march: March, jit: float) -> tuple[int, int]:
    """First and last sample index ``(i0, i1)`` of a ray (``i1 < i0`` when it misses):
    the ray's interval inside the (cropped) box and the clip half-spaces, then
    ``i0 = ⌈tn/step − j⌉``, ``i1 = ⌊tf/step − j⌋``."""
    bx = march.box
    if bx[0, 0] > bx[1, 0] or bx[0, 1] > bx[1, 1] or bx[0, 2] > bx[1, 2]:
        return 1, 0  # the crop box misses the volume
    tn, tf = 0.0, INF
    tn, tf = slab_range(ray.ox, ray.dx, bx[0, 0], bx[1, 0], tn, tf)
    tn, tf = slab_range(ray.oy, ray.dy, bx[0, 1], bx[1, 1], tn, tf)
    tn, tf = slab_range(ray.oz, ray.dz, bx[0, 2], bx[1, 2], tn, tf)
    for k in range(march.planes.shape[0]):
        tn, tf = half_space(ray, march.planes, k, tn, tf)
    if not (tf >= tn):
        return 1, 0
    return int(math.ceil(tn / march.step - jit)), int(math.floor(tf / march.step - jit))


@njit(inline="always", cache=True)
def adjust_opacity(march: March, a: float) -> float:
    """A' = min(1, s·g(A)): g piecewise linear through (curve_a, curve_g), segment k the
    first with A ≤ a_{k+1} (identity when there is no curve)."""
    m = march.curve_a.size
    if m > 0:
        k = 0
        while k < m - 2 and a > march.curve_a[k + 1]:
            k += 1
        a = march.curve_g[k] + (a - march.curve_a[k]) * march.curve_slope[k]
        if a < 0.0:
            a = 0.0
    a = a * march.opacity_scale
    return 1.0 if a > 1.0 else a


@njit(inline="always", cache=True)
def cell(o: float, d: float, t: float, n: int) -> tuple[np.uint64, float]:
    """Cell index x0 (uint64) and fraction f of coordinate ``o + t·d`` clamped to [0, n−1].

    Unsigned indices spare numba's negative-index wraparound checks in the hot loop.
    """
    p = o + t * d
    if p < 0.0:
        p = 0.0
    elif p > n - 1.0:
        p = n - 1.0
    i0 = np.uint64(p)
    if i0 > np.uint64(n - 2):
        i0 = np.uint64(n - 2)
    return i0, p - float(i0)


@njit(inline="always", cache=True)
def locate(
    ray: Ray, t: float, nx: int, ny: int, nz: int
) -> tuple[np.uint64, np.uint64, np.uint64, float, float, float]:
    """Sample position at parameter t: cell corner (x0, y0, z0) and fractions."""
    x0, fx = cell(ray.ox, ray.dx, t, nx)
    y0, fy = cell(ray.oy, ray.dy, t, ny)
    z0, fz = cell(ray.oz, ray.dz, t, nz)
    return x0, y0, z0, fx, fy, fz


@njit(inline="always", cache=True)
def weights(fx: float, fy: float, fz: float) -> Weights:
    """Trilinear weights D_v of the 8 corners (paper eq. 1), corner order of :data:`Weights`."""
    gx = 1.0 - fx
    gy = 1.0 - fy
    gz = 1.0 - fz
    return (
        gx * gy * gz,
        fx * gy * gz,
        gx * fy * gz,
        fx * fy * gz,
        gx * gy * fz,
        fx * gy * fz,
        gx * fy * fz,
        fx * fy * fz,
    )


@njit(inline="always", cache=True)
def opacity_at(vox: Voxels, b: np.uint64, w: Weights) -> float:
    """A_s = min(Σ_v D_v A_v, 1) over the 8 corners (paper eq. 2), float64, corners in
    order 0..7; ``b`` is the linear index of corner 0."""
    a, lut, sy, sz = vox.alpha, vox.lut, vox.sy, vox.sz
    one = np.uint64(1)
    a_s = (
        w[0] * alpha_value(a, lut, b)
        + w[1] * alpha_value(a, lut, b + one)
        + w[2] * alpha_value(a, lut, b + sy)
        + w[3] * alpha_value(a, lut, b + sy + one)
        + w[4] * alpha_value(a, lut, b + sz)
        + w[5] * alpha_value(a, lut, b + sz + one)
        + w[6] * alpha_value(a, lut, b + sz + sy)
        + w[7] * alpha_value(a, lut, b + sz + sy + one)
    )
    return 1.0 if a_s > 1.0 else float(a_s)


@njit(inline="always", cache=True)
def channel_at(vox: Voxels, ch: int, b: np.uint64, w: Weights | FixedWeights) -> Any:
    """C_s = Σ_v D_v C_v for one channel (paper eq. 1), corners in order 0..7: float64 for
    float weights; int64 for integer weights D_v^(d) and int64 values (exact while it fits).
    """
    v, sy, sz = vox.values, vox.sy, vox.sz
    one = np.uint64(1)
    return (
        w[0] * v[b, ch]
        + w[1] * v[b + one, ch]
        + w[2] * v[b + sy, ch]
        + w[3] * v[b + sy + one, ch]
        + w[4] * v[b + sz, ch]
        + w[5] * v[b + sz + one, ch]
        + w[6] * v[b + sz + sy, ch]
        + w[7] * v[b + sz + sy + one, ch]
    )


@njit(inline="always", cache=True)
def corner_index(vox: Voxels, b: np.uint64, c: int) -> np.uint64:
    """Linear index of corner c (= 4·dz + 2·dy + dx) of the cell whose corner 0 is b."""
    k = b
    if c & 1:
        k += np.uint64(1)
    if c & 2:
        k += vox.sy
    if c & 4:
        k += vox.sz
    return k


@njit(inline="always", cache=True)
def scratch_of(vox: Voxels) -> Voxels:
    """An 8-voxel scratch cell with :func:`cell_voxels`'s strides 2 and 4 (one per worker
    item; never read before :func:`gather_cell` fills it)."""
    return Voxels(
        np.empty((8, vox.values.shape[1]), dtype=vox.values.dtype),
        np.empty(8, dtype=vox.alpha.dtype),
        np.uint64(2),
        np.uint64(4),
        vox.lut,
        vox.table,
        vox.shift,
        vox.mask,
        vox.tby,
        vox.tbz,
        vox.bvol,
    )


@njit(cache=True)
def gather_cell(vox: Voxels, cell8: Voxels, x0: np.uint64, y0: np.uint64, z0: np.uint64) -> None:
    """Copy the 8 corners of the cell at (x0, y0, z0) into ``cell8`` (corner c at row c),
    reading a corner in an absent brick as value 0 and opacity 0 (a compiled call, not
    inlined: see :func:`cell_index`)."""
    s, m = vox.shift, vox.mask
    one = np.uint64(1)
    for c in range(8):
        x = x0 + one if c & 1 else x0
        y = y0 + one if c & 2 else y0
        z = z0 + one if c & 4 else z0
        slot = vox.table[(z >> s) * vox.tbz + (y >> s) * vox.tby + (x >> s)]
        if slot < 0:
            cell8.alpha[c] = 0
            for ch in range(vox.values.shape[1]):
                cell8.values[c, ch] = 0
        else:
            k = np.uint64(slot) * vox.bvol + (z & m) * vox.sz + (y & m) * vox.sy + (x & m)
            cell8.alpha[c] = vox.alpha[k]
            for ch in range(vox.values.shape[1]):
                cell8.values[c, ch] = vox.values[k, ch]


#: :func:`cell_index` codes besides a pool row: corner 0's brick absent, cell gathered
ABSENT = np.int64(-1)
GATHERED = np.int64(-2)


@njit(inline="always", cache=True)
def cell_index(vox: Voxels, cell8: Voxels, x0: np.uint64, y0: np.uint64, z0: np.uint64) -> np.int64:
    """Where the cell at (x0, y0, z0) is read: its corner-0 row ``b ≥ 0`` in the pool
    (all 8 corners in one brick), :data:`GATHERED` (a cell on a brick's far face, its
    corners copied into ``cell8``, read at row 0 there) or :data:`ABSENT` (corner 0's
    brick is absent: A_s = 0). An index, not a Voxels: the common path stays free of
    struct copies."""
    # gather_cell is a real call, not inlined: numba 0.68's inliner loses its writes to
    # cell8 when it is inlined inside this inlined function (the gathered cell read garbage)
    s, m = vox.shift, vox.mask
    slot = vox.table[(z0 >> s) * vox.tbz + (y0 >> s) * vox.tby + (x0 >> s)]
    out = ABSENT
    if slot >= 0:
        one = np.uint64(1)
        lx, ly, lz = x0 & m, y0 & m, z0 & m
        if ((lx + one) | (ly + one) | (lz + one)) >> s:  # some local coordinate is m
            gather_cell(vox, cell8, x0, y0, z0)
            out = GATHERED
        else:
            out = np.int64(np.uint64(slot) * vox.bvol + lz * vox.sz + ly * vox.sy + lx)
    return out
