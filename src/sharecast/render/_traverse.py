"""The shared ray traversal: clipping, sample positions, trilinear weights, skipping.

Every renderer (plain float, share float, fixed-point mod q) is built from these
inlined numba helpers, so all of them visit bit-identical sample positions with
bit-identical trilinear weights D_v and opacities A_s (DESIGN §1). The kernels
that use them live in :mod:`sharecast.render._kernels` and
:mod:`sharecast.render._fixed`.

Sample i of a ray sits at ``t_i = i·step`` (world units) for every integer i with
``t_near ≤ t_i ≤ t_far``, the ray's interval inside the box of voxel centres
``[0, n_x−1] × [0, n_y−1] × [0, n_z−1]`` (index space). A sample's cell is
``x0 = min(⌊p_x⌋, n_x−2)`` (likewise y, z) and its weights are the products of
``f_x = p_x − x0`` and ``1 − f_x`` (paper eq. 1–2).

Empty-space skipping uses grids of block-maximum opacity over cells: block
``(bz, by, bx)`` holds the maximum A_v over the voxels of the cells whose
``x0 >> shift == bx`` (etc.). Where that maximum is 0 every sample in the block has
A_s = 0 exactly, hence O_i = 0 and a zero colour contribution in every scheme:
skipping those samples leaves the image bit-identical. Two grids are used, a coarse
one (32-cell blocks) for long jumps through empty space and a fine one (8-cell blocks)
inside occupied coarse blocks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

INF = math.inf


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
def sample_range(ox, oy, oz, dx, dy, dz, nx, ny, nz, step):
    """First and last sample index ``(i0, i1)`` of a ray (``i1 < i0`` when it misses)."""
    tn, tf = 0.0, INF
    tn, tf = slab(ox, dx, nx - 1.0, tn, tf)
    tn, tf = slab(oy, dy, ny - 1.0, tn, tf)
    tn, tf = slab(oz, dz, nz - 1.0, tn, tf)
    if not (tf >= tn):
        return 1, 0
    return int(math.ceil(tn / step)), int(math.floor(tf / step))


@njit(inline="always", cache=True)
def cell(o: float, d: float, t: float, n: int):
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
    return i0, p - np.float64(i0)


@njit(inline="always", cache=True)
def inverse(d: float) -> float:
    """1/d, or 0 for an axis the ray does not move along."""
    return 1.0 / d if d != 0.0 else 0.0


@njit(inline="always", cache=True)
def block_exit(o: float, inv: float, b: int, bsize: int) -> float:
    """Ray parameter where it leaves block b's slab [b·B, (b+1)·B] along one axis
    (``inv`` = 1/d, 0 when the ray does not move along the axis)."""
    if inv > 0.0:
        return ((b + 1) * bsize - o) * inv
    if inv < 0.0:
        return (b * bsize - o) * inv
    return INF


@njit(inline="always", cache=True)
def skip_to(ox, oy, oz, ix, iy, iz, bx, by, bz, bsize, i, inv_step):
    """Index of the first sample that may lie outside the current empty block (bx, by, bz).

    Every sample strictly between ``i`` and the result lies inside the block's box
    (the box is convex and ``(i_next − 1)·step ≤ t_exit − step``), so skipping them
    is exact. Always returns at least ``i + 1``.
    """
    te = block_exit(ox, ix, np.int64(bx), bsize)
    ty = block_exit(oy, iy, np.int64(by), bsize)
    tz = block_exit(oz, iz, np.int64(bz), bsize)
    if ty < te:
        te = ty
    if tz < te:
        te = tz
    nxt = int(math.floor(te * inv_step))
    if nxt <= i:
        nxt = i + 1
    return nxt


@njit(inline="always", cache=True)
def weights(fx: float, fy: float, fz: float):
    """Trilinear weights D_v of the 8 corners (paper eq. 1) as a tuple, corner index
    c = 4·dz + 2·dy + dx for the corner ``(x0 + dx, y0 + dy, z0 + dz)``."""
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
def interp_alpha(a, b, sy, sz, w) -> float:
    """A_s = Σ_v D_v A_v over the 8 corners (paper eq. 2), float64, corners in order 0..7.

    ``a`` is the flattened opacity, ``b`` the linear index of corner 0, ``sy``/``sz``
    the strides of y and z (all uint64).
    """
    one = np.uint64(1)
    return (
        w[0] * a[b]
        + w[1] * a[b + one]
        + w[2] * a[b + sy]
        + w[3] * a[b + sy + one]
        + w[4] * a[b + sz]
        + w[5] * a[b + sz + one]
        + w[6] * a[b + sz + sy]
        + w[7] * a[b + sz + sy + one]
    )


@njit(inline="always", cache=True)
def interp_channel(v, ch, b, sy, sz, w) -> float:
    """C_s = Σ_v D_v C_v for one channel (paper eq. 1) of ``v`` flattened to (voxels, C)."""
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
def corner_index(b, sy, sz, c: int):
    """Linear index of corner c (= 4·dz + 2·dy + dx) of the cell whose corner 0 is b."""
    k = b
    if c & 1:
        k += np.uint64(1)
    if c & 2:
        k += sy
    if c & 4:
        k += sz
    return k


@njit(inline="always", cache=True)
def locate(ox, oy, oz, dx, dy, dz, t, nx, ny, nz):
    """Sample position at parameter t: cell corner (x0, y0, z0) and fractions."""
    x0, fx = cell(ox, dx, t, nx)
    y0, fy = cell(oy, dy, t, ny)
    z0, fz = cell(oz, dz, t, nz)
    return x0, y0, z0, fx, fy, fz


@njit(inline="always", cache=True)
def empty_skip(cmax, cshift, bmax, shift, ox, oy, oz, ix, iy, iz, x0, y0, z0, i, inv_step) -> int:
    """−1 if the sample's blocks may hold opacity, else the next sample index to visit.

    Two levels: the coarse grid (2^cshift cells) skips large empty regions in one jump,
    the fine grid (2^shift cells) the empty corners of occupied coarse blocks.
    """
    uc = np.uint64(cshift)
    bx, by, bz = x0 >> uc, y0 >> uc, z0 >> uc
    if cmax[bz, by, bx] <= 0.0:
        return skip_to(ox, oy, oz, ix, iy, iz, bx, by, bz, 1 << cshift, i, inv_step)
    uf = np.uint64(shift)
    bx, by, bz = x0 >> uf, y0 >> uf, z0 >> uf
    if bmax[bz, by, bx] <= 0.0:
        return skip_to(ox, oy, oz, ix, iy, iz, bx, by, bz, 1 << shift, i, inv_step)
    return -1


#: Layout of the camera vector the kernels take (built by
#: :func:`sharecast.render.rays.camera_vector`): eye 0:3, forward 3:6, right 6:9, up 9:12,
#: tan(fov/2) 12, aspect 13, parallel scale 14, parallel flag 15, W 16, H 17,
#: volume origin 18:21, spacing 21:24.
CAM_LEN = 24


@njit(inline="always", cache=True)
def ray(cam, r: int):
    """Ray r (pixel row r // W, column r % W) in voxel-index space, from the camera vector.

    The same formulas as :func:`sharecast.render.rays.generate_rays` (numpy), evaluated
    per ray inside the parallel kernels: u = (2(c + ½)/W − 1)·aspect, v = 1 − 2(row + ½)/H;
    perspective: o = eye, d = normalize(f + tan(fov/2)(u·right + v·up)); parallel:
    o = eye + scale·(u·right + v·up), d = f; then o ← (o − origin)/spacing, d ← d/spacing.
    """
    w = int(cam[16])
    h = int(cam[17])
    row = r // w
    col = r - row * w
    u = ((2.0 * (col + 0.5) / w) - 1.0) * cam[13]
    v = 1.0 - 2.0 * (row + 0.5) / h
    if cam[15] > 0.0:  # parallel
        s = cam[14]
        ox = cam[0] + s * (u * cam[6] + v * cam[9])
        oy = cam[1] + s * (u * cam[7] + v * cam[10])
        oz = cam[2] + s * (u * cam[8] + v * cam[11])
        dx, dy, dz = cam[3], cam[4], cam[5]
    else:
        th = cam[12]
        ox, oy, oz = cam[0], cam[1], cam[2]
        dx = cam[3] + th * (u * cam[6] + v * cam[9])
        dy = cam[4] + th * (u * cam[7] + v * cam[10])
        dz = cam[5] + th * (u * cam[8] + v * cam[11])
        nrm = np.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / nrm, dy / nrm, dz / nrm
    return (
        (ox - cam[18]) / cam[21],
        (oy - cam[19]) / cam[22],
        (oz - cam[20]) / cam[23],
        dx / cam[21],
        dy / cam[22],
        dz / cam[23],
    )


#: Rays per work item of the parallel loops (per-item scratch is allocated once).
RAYS_PER_ITEM = 64


def block_max_opacity(alpha: np.ndarray, shift: int = 4) -> np.ndarray:
    """Block-maximum opacity over cells, float32 ``(⌈(nz−1)/B⌉, ⌈(ny−1)/B⌉, ⌈(nx−1)/B⌉)``.

    Block b along an axis covers cells ``b·B … b·B+B−1`` and therefore voxels
    ``b·B … min(b·B+B, n−1)`` (one voxel of overlap with the next block).
    """
    bsize = 1 << shift
    nz, ny, nx = alpha.shape
    out = _block_max(np.ascontiguousarray(alpha, dtype=np.float32), bsize)
    assert out.shape == tuple(-(-(n - 1) // bsize) for n in (nz, ny, nx))
    return out


@njit(cache=True)
def _block_max(alpha: np.ndarray, bsize: int) -> np.ndarray:
    nz, ny, nx = alpha.shape
    bz, by, bx = (nz - 2) // bsize + 1, (ny - 2) // bsize + 1, (nx - 2) // bsize + 1
    out = np.zeros((bz, by, bx), dtype=np.float32)
    for z in range(nz):
        zl = min(z // bsize, bz - 1)
        zh = (z - 1) // bsize if z > 0 else 0
        for y in range(ny):
            yl = min(y // bsize, by - 1)
            yh = (y - 1) // bsize if y > 0 else 0
            for x in range(nx):
                a = alpha[z, y, x]
                if a <= 0.0:
                    continue
                xl = min(x // bsize, bx - 1)
                xh = (x - 1) // bsize if x > 0 else 0
                # a voxel belongs to the block of its own cell and of the cell before it
                for kz in (zl, min(zh, bz - 1)):
                    for ky in (yl, min(yh, by - 1)):
                        for kx in (xl, min(xh, bx - 1)):
                            if a > out[kz, ky, kx]:
                                out[kz, ky, kx] = a
    return out
