"""Empty-space skipping for the one loop (:mod:`sharecast.render._loop`): the grids the
engine's jumps read (``engine/csrc/traverse.hpp``: ``empty_skip``, ``skip_cube``), built
once per volume from its public opacity.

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
where it leaves that cube of (2r − 1)^3 blocks (``skip_cube``:
``i_next = max(i + 1, ⌊t_exit/step − j⌋)``, t_exit the nearest of the three slab
exits): through large empty regions and along thin structures alike, with one lookup per
step. Exact for the same reason: every skipped sample lies in an empty block.
"""

from __future__ import annotations

import numpy as np

from .. import engine
from ._traverse import ALPHA_LUT

#: Distances are stored as uint8; a smaller r only shortens a jump, so saturating is exact.
MAX_DIST = 255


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
    a = _opacity(alpha)
    out = np.zeros(block_grid_shape(a.shape, shift), dtype=np.float32)
    block_max_into(out, a, (0, 0, 0), a.shape, shift)
    return out


def _opacity(alpha: np.ndarray) -> np.ndarray:
    """``alpha`` as the engine reads it: C-contiguous uint8 (the lut's u/255) or float32."""
    a = np.asarray(alpha)
    if a.ndim != 3:
        raise ValueError(f"opacity must be 3-D, got shape {a.shape}")
    return np.ascontiguousarray(a if a.dtype == np.uint8 else a.astype(np.float32, copy=False))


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
    (opacity 0) add nothing.

    A voxel at index v along an axis belongs to the blocks of its own cell and of the cell
    before it, ``min(⌊v/B⌋, n_b − 1)`` and ``min(⌊(v − 1)/B⌋, n_b − 1)``.
    """
    if out.dtype != np.float32 or not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError("the block-maximum grid must be a writeable C-contiguous float32 array")
    z0, y0, x0 = (int(v) for v in origin)
    nz, ny, nx = (int(v) for v in shape)
    a = _opacity(alpha)
    engine.block_max(out, a, ALPHA_LUT, z0, y0, x0, nz, ny, nx, int(shift))


def empty_distance(bmax: np.ndarray) -> np.ndarray:
    """Chessboard distance from every block of a block-maximum grid
    (:func:`block_max_opacity`) to the nearest block with opacity > 0, uint8 of the same
    shape: 0 for a block that may hold opacity, r ≥ 1 when every block within chessboard
    distance r − 1 is empty (blocks outside the grid count as empty: no sample lies
    there), saturated at :data:`MAX_DIST`; all :data:`MAX_DIST` when no block holds
    opacity.

    The two raster passes of the 3×3×3 chamfer transform with unit weights (forward over
    the 13 neighbours before a block in raster order, backward over the 13 after it),
    which is exact for the chessboard metric:
    d(b) = min(d(b), min_{n ∈ N±(b)} d(n) + 1).
    """
    occ = np.ascontiguousarray(bmax, dtype=np.float32)
    if occ.ndim != 3:
        raise ValueError(f"the block grid must be 3-D, got shape {occ.shape}")
    out = np.empty(occ.shape, dtype=np.uint8)
    engine.chessboard(occ, MAX_DIST, out)
    return out
