"""Empty-space skipping for the one loop (:mod:`sharecast.render._loop`): the inlined
jumps and the grids they read, built once per volume from its public opacity.

Empty-space skipping uses grids of block-maximum opacity over cells: block
``(bz, by, bx)`` holds the maximum A_v over the voxels of the cells whose
``x0 >> shift == bx`` (etc.). Where that maximum is 0 every sample in the block has
A_s = 0 exactly, hence O_i = 0 and a zero colour contribution in every compositing
scheme: skipping those samples leaves the image bit-identical. Two grids are used, a
coarse one (32-cell blocks) for long jumps through empty space and a fine one (8-cell
blocks) inside occupied coarse blocks.

Where the grids carry an **empty-space distance** grid (:func:`empty_distance`, built by
:class:`sharecast.render.PreparedOpacity`), it replaces both: over blocks of 2^s cells
(s = 2 by default) it holds the chessboard distance r from the block to the nearest
block of opacity > 0 (0: the block itself may hold opacity; saturated at 255). The
r − 1 rings of blocks around an empty block are empty, so the ray jumps in one step to
where it leaves that cube of (2r − 1)^3 blocks (:func:`skip_cube`): through large empty
regions and along thin structures alike, with one lookup per step. Exact for the same
reason: every skipped sample lies in an empty block.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._traverse import ALPHA_LUT, INF, NO_DIST_SHIFT, OpacityGrids, Ray, alpha_value

#: Distances are stored as uint8; a smaller r only shortens a jump, so saturating is exact.
MAX_DIST = 255


@njit(inline="always", cache=True)
def cube_exit(o: float, inv: float, b: int, r: int, bsize: int) -> float:
    """Ray parameter where it leaves the slab of blocks b − r + 1 … b + r − 1, i.e.
    [(b − r + 1)·B, (b + r)·B], along one axis (``inv`` = 1/d, 0: the ray does not move
    along the axis). r = 1 is block b's own slab [b·B, (b+1)·B]."""
    if inv > 0.0:
        return ((b + r) * bsize - o) * inv
    if inv < 0.0:
        return ((b - r + 1) * bsize - o) * inv
    return INF


@njit(inline="always", cache=True)
def skip_cube(
    ray: Ray,
    bx: np.uint64,
    by: np.uint64,
    bz: np.uint64,
    r: int,
    bsize: int,
    i: int,
    inv_step: float,
    jit: float,
) -> int:
    """Index of the first sample that may lie outside the empty cube of blocks within
    chessboard distance r − 1 of block (bx, by, bz) (r = 1: the block itself).

    ``i_next = ⌊t_exit/step − j⌋``: every sample strictly between ``i`` and the result
    lies inside the cube's box (the box is convex and ``(i_next − 1 + j)·step ≤
    t_exit − step``), so skipping them is exact. Always returns at least ``i + 1``.
    """
    te = cube_exit(ray.ox, ray.ix, int(np.int64(bx)), r, bsize)
    ty = cube_exit(ray.oy, ray.iy, int(np.int64(by)), r, bsize)
    tz = cube_exit(ray.oz, ray.iz, int(np.int64(bz)), r, bsize)
    if ty < te:
        te = ty
    if tz < te:
        te = tz
    nxt = int(math.floor(te * inv_step - jit))
    if nxt <= i:
        nxt = i + 1
    return nxt


@njit(inline="always", cache=True)
def empty_skip(
    grids: OpacityGrids,
    ray: Ray,
    x0: np.uint64,
    y0: np.uint64,
    z0: np.uint64,
    i: int,
    inv_step: float,
    jit: float,
) -> int:
    """−1 if the sample's blocks may hold opacity, else the next sample index to visit.

    With a distance grid: one lookup, and a jump out of the empty cube around the block
    (:func:`skip_cube`). Without: two levels, the coarse grid (2^coarse_shift cells)
    skips large empty regions in one jump, the fine grid (2^fine_shift cells) the empty
    corners of occupied coarse blocks.
    """
    if grids.dist_shift < NO_DIST_SHIFT:
        ud = np.uint64(grids.dist_shift)
        bx, by, bz = x0 >> ud, y0 >> ud, z0 >> ud
        r = grids.dist[bz, by, bx]
        if r > 0:
            return skip_cube(ray, bx, by, bz, int(r), 1 << grids.dist_shift, i, inv_step, jit)
        return -1
    uc = np.uint64(grids.coarse_shift)
    bx, by, bz = x0 >> uc, y0 >> uc, z0 >> uc
    if grids.coarse[bz, by, bx] <= 0.0:
        return skip_cube(ray, bx, by, bz, 1, 1 << grids.coarse_shift, i, inv_step, jit)
    uf = np.uint64(grids.fine_shift)
    bx, by, bz = x0 >> uf, y0 >> uf, z0 >> uf
    if grids.fine[bz, by, bx] <= 0.0:
        return skip_cube(ray, bx, by, bz, 1, 1 << grids.fine_shift, i, inv_step, jit)
    return -1


def block_grid_shape(shape: tuple[int, int, int], shift: int) -> tuple[int, int, int]:
    """Shape of the block-maximum grid of 2^shift-cell blocks: ⌈(n − 1)/B⌉ per axis."""
    bsize = 1 << shift
    nz, ny, nx = shape
    return ((nz - 2) // bsize + 1, (ny - 2) // bsize + 1, (nx - 2) // bsize + 1)


def block_max_opacity(alpha: np.ndarray, shift: int = 4) -> np.ndarray:
    """Block-maximum opacity over cells, float32 ``(⌈(nz−1)/B⌉, ⌈(ny−1)/B⌉, ⌈(nx−1)/B⌉)``.

    Block b along an axis covers cells ``b·B … b·B+B−1`` and therefore voxels
    ``b·B … min(b·B+B, n−1)`` (one voxel of overlap with the next block).
    """
    a = np.ascontiguousarray(alpha)
    if a.dtype != np.uint8:
        a = np.ascontiguousarray(a, dtype=np.float32)
    out = np.zeros(block_grid_shape(a.shape, shift), dtype=np.float32)
    block_max_into(out, a, (0, 0, 0), a.shape, shift)
    return out


def block_max_into(
    out: np.ndarray,
    alpha: np.ndarray,
    origin: tuple[int, int, int],
    shape: tuple[int, int, int],
    shift: int,
) -> None:
    """Raise ``out`` (the block-maximum grid of a volume of ``shape``) to the block maxima
    of the voxels of one brick ``alpha`` (float32 or uint8, possibly padded) whose first
    voxel is ``origin`` (z, y, x). The maximum is associative, so the grid of the whole
    volume is the same whether it is built at once or brick by brick, and absent bricks
    (opacity 0) add nothing."""
    z0, y0, x0 = (int(v) for v in origin)
    nz, ny, nx = (int(v) for v in shape)
    _block_max(out, alpha, ALPHA_LUT, z0, y0, x0, nz, ny, nx, 1 << shift)


@njit(cache=True)
def _block_max(
    out: np.ndarray,
    alpha: np.ndarray,
    lut: np.ndarray,
    oz: int,
    oy: int,
    ox: int,
    nz: int,
    ny: int,
    nx: int,
    bsize: int,
) -> None:
    bz, by, bx = out.shape
    ez = min(alpha.shape[0], nz - oz)
    ey = min(alpha.shape[1], ny - oy)
    ex = min(alpha.shape[2], nx - ox)
    for lz in range(ez):
        z = oz + lz
        zl = min(z // bsize, bz - 1)
        zh = (z - 1) // bsize if z > 0 else 0
        for ly in range(ey):
            y = oy + ly
            yl = min(y // bsize, by - 1)
            yh = (y - 1) // bsize if y > 0 else 0
            for lx in range(ex):
                a = alpha_value(alpha, lut, (lz, ly, lx))
                if a <= 0.0:
                    continue
                x = ox + lx
                xl = min(x // bsize, bx - 1)
                xh = (x - 1) // bsize if x > 0 else 0
                # a voxel belongs to the block of its own cell and of the cell before it
                for kz in (zl, min(zh, bz - 1)):
                    for ky in (yl, min(yh, by - 1)):
                        for kx in (xl, min(xh, bx - 1)):
                            if a > out[kz, ky, kx]:
                                out[kz, ky, kx] = a


def empty_distance(bmax: np.ndarray) -> np.ndarray:
    """Chessboard distance from every block of a block-maximum grid
    (:func:`block_max_opacity`) to the nearest block with opacity > 0, uint8 of the same
    shape: 0 for a block that may hold opacity, r ≥ 1 when every block within chessboard
    distance r − 1 is empty (blocks outside the grid count as empty: no sample lies
    there), saturated at :data:`MAX_DIST`; all :data:`MAX_DIST` when no block holds
    opacity.

    The two raster passes of the 3×3×3 chamfer transform with unit weights (forward over
    the 13 neighbours before a block in raster order, backward over the 13 after it),
    which is exact for the chessboard metric.
    """
    occ = np.ascontiguousarray(bmax, dtype=np.float32)
    out: np.ndarray = _chessboard(occ, MAX_DIST)
    return out


@njit(cache=True)
def _chessboard(occ: np.ndarray, cap: int) -> np.ndarray:
    nz, ny, nx = occ.shape
    d = np.empty((nz, ny, nx), dtype=np.int32)
    for z in range(nz):
        for y in range(ny):
            for x in range(nx):
                d[z, y, x] = 0 if occ[z, y, x] > 0.0 else cap
    for sweep in range(2):
        sign = 1 if sweep == 0 else -1
        for zi in range(nz):
            z = zi if sweep == 0 else nz - 1 - zi
            for yi in range(ny):
                y = yi if sweep == 0 else ny - 1 - yi
                for xi in range(nx):
                    x = xi if sweep == 0 else nx - 1 - xi
                    v = d[z, y, x]
                    if v == 0:
                        continue
                    # the 13 neighbours that precede (z, y, x) in this sweep's order
                    for k in range(13):
                        dz = k // 9 - 1
                        dy = (k // 3) % 3 - 1
                        dx = k % 3 - 1
                        zz, yy, xx = z + sign * dz, y + sign * dy, x + sign * dx
                        if 0 <= zz < nz and 0 <= yy < ny and 0 <= xx < nx:
                            w = d[zz, yy, xx] + 1
                            if w < v:
                                v = w
                    d[z, y, x] = v
    return d.astype(np.uint8)
