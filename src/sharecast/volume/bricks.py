"""The brick grid: how a volume is cut into bricks, and which bricks carry anything.

A volume of shape ``(nz, ny, nx)`` is cut into bricks of ``B`` voxels per side (``B`` a
power of two, default :data:`BRICK` = 64); brick ``(bz, by, bx)`` covers the voxels

    z ∈ [bz·B, min((bz+1)·B, nz)),  y ∈ [by·B, min((by+1)·B, ny)),  x ∈ [bx·B, min((bx+1)·B, nx))

so edge bricks are smaller. Bricks are numbered in C order, ``flat = (bz·nby + by)·nbx + bx``
(:meth:`BrickGrid.flat`); that is also the order in which they are written and sent.

**Occupancy (public: it is computed from the opacity alone).** A brick is *present* when
some voxel within one voxel of it (Chebyshev distance ≤ 1, i.e. its box grown by one voxel
on every side and clamped to the volume) has opacity > 0 (:meth:`BrickGrid.occupancy`).
Why the margin: a sample interpolates the 8 corners of its cell, and a sample contributes to
an image only when its interpolated opacity A_s > 0, i.e. when some corner of its cell has
A_v > 0 (the trilinear weights are ≥ 0); all 8 corners of such a cell lie within one voxel
of that corner, hence inside present bricks. So a renderer that reads an absent brick's
voxels as colour 0 and opacity 0 gives bit-identical images to the whole volume: every
sample that touches an absent voxel has A_s = 0 there and contributes O_i = 0 in every
compositing scheme (empty-space skipping relies on the same fact). This does **not** hold
for the X-ray mode (no opacity; every voxel counts): X-ray volumes are never sparse.

Nothing here is secret: shape, brick size and occupancy follow from the public opacity
(DESIGN §4), so not sharing, storing, sending or loading absent bricks reveals nothing new.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

#: default brick edge in voxels (a power of two)
BRICK = 64

BrickIndex = tuple[int, int, int]


def _check_size(size: int) -> int:
    if not isinstance(size, int | np.integer) or size < 2 or (int(size) & (int(size) - 1)):
        raise ValueError(f"brick size must be a power of two >= 2, got {size!r}")
    return int(size)


@dataclass(frozen=True)
class BrickGrid:
    """The bricks of a volume of ``shape`` (nz, ny, nx) with edge ``size`` (module doc)."""

    shape: tuple[int, int, int]
    size: int = BRICK

    def __post_init__(self) -> None:
        _check_size(self.size)
        if len(self.shape) != 3 or any(int(n) < 1 for n in self.shape):
            raise ValueError(f"volume shape must be three positive sizes, got {self.shape!r}")
        object.__setattr__(self, "shape", tuple(int(n) for n in self.shape))

    @property
    def shift(self) -> int:
        """log2 of the brick size: voxel ``i`` lies in brick ``i >> shift``."""
        return self.size.bit_length() - 1

    @property
    def counts(self) -> tuple[int, int, int]:
        """Bricks per axis (nbz, nby, nbx) = ⌈n / B⌉."""
        b = self.size
        nz, ny, nx = self.shape
        return (-(-nz // b), -(-ny // b), -(-nx // b))

    @property
    def nbricks(self) -> int:
        """Total number of bricks, present or not."""
        a, b, c = self.counts
        return a * b * c

    def flat(self, index: BrickIndex) -> int:
        """C-order number of brick ``(bz, by, bx)``."""
        _, nby, nbx = self.counts
        bz, by, bx = index
        return (int(bz) * nby + int(by)) * nbx + int(bx)

    def unflat(self, flat: int) -> BrickIndex:
        """Inverse of :meth:`flat`."""
        _, nby, nbx = self.counts
        bz, rest = divmod(int(flat), nby * nbx)
        by, bx = divmod(rest, nbx)
        return (bz, by, bx)

    def bounds(self, index: BrickIndex) -> tuple[tuple[int, int], tuple[int, int], tuple[int, int]]:
        """``((z0, z1), (y0, y1), (x0, x1))``, half-open voxel ranges of the brick."""
        b = self.size
        out = []
        for i, n in zip(index, self.shape, strict=True):
            lo = int(i) * b
            if not 0 <= lo < n:
                raise IndexError(f"brick {index} outside the grid {self.counts}")
            out.append((lo, min(lo + b, n)))
        return (out[0], out[1], out[2])

    def slices(self, index: BrickIndex) -> tuple[slice, slice, slice]:
        """Slices selecting brick ``index`` from a (nz, ny, nx, …) array."""
        (z0, z1), (y0, y1), (x0, x1) = self.bounds(index)
        return (slice(z0, z1), slice(y0, y1), slice(x0, x1))

    def brick_shape(self, index: BrickIndex) -> tuple[int, int, int]:
        """Voxels of brick ``index`` per axis (B, or less at the far edges)."""
        (z0, z1), (y0, y1), (x0, x1) = self.bounds(index)
        return (z1 - z0, y1 - y0, x1 - x0)

    def indices(self) -> Iterator[BrickIndex]:
        """Every brick index in C order (:meth:`flat` order)."""
        nbz, nby, nbx = self.counts
        for bz in range(nbz):
            for by in range(nby):
                for bx in range(nbx):
                    yield (bz, by, bx)

    def present_indices(self, occupancy: np.ndarray) -> Iterator[BrickIndex]:
        """The present bricks of ``occupancy`` (bool ``counts``) in C order."""
        occ = self.check_occupancy(occupancy)
        for flat in np.flatnonzero(occ.reshape(-1)):
            yield self.unflat(int(flat))

    def check_occupancy(self, occupancy: np.ndarray) -> np.ndarray:
        """``occupancy`` as a bool array of shape :attr:`counts`, or ValueError."""
        occ = np.asarray(occupancy)
        if occ.shape != self.counts or occ.dtype != np.bool_:
            raise ValueError(
                f"brick occupancy must be a bool array of shape {self.counts}, "
                f"got {occ.dtype} {occ.shape}"
            )
        return occ

    def occupancy(self, opaque: np.ndarray) -> np.ndarray:
        """Which bricks are present: bool (nbz, nby, nbx).

        ``opaque`` is any (nz, ny, nx) array whose nonzero entries mark voxels with opacity
        > 0 (the uint8 wire opacity, the float32 opacity, or a bool mask). Brick ``β`` is
        present iff some nonzero voxel lies in β's box grown by one voxel per side (module
        doc). Cost: one pass over ``opaque`` (:meth:`mark_box` of the whole volume).
        """
        a = np.asarray(opaque)
        if a.shape != self.shape:
            raise ValueError(f"opacity shape {a.shape} does not match the grid's {self.shape}")
        return self.occupancy_of_slab(a, 0)

    def occupancy_of_slab(self, opaque: np.ndarray, z0: int) -> np.ndarray:
        """The bricks made present by the voxels of a z-slab ``opaque`` = rows
        ``z0 … z0 + len(opaque) − 1`` of the volume (any slab: bricked sharing streams the
        volume and ORs the slabs' answers). Bool (nbz, nby, nbx)."""
        a = np.asarray(opaque)
        nz, ny, nx = self.shape
        if a.ndim != 3 or a.shape[1:] != (ny, nx) or not 0 <= z0 <= nz - a.shape[0]:
            raise ValueError(
                f"slab of shape {a.shape} at z0={z0} does not fit the volume {self.shape}"
            )
        occ = _zeros(self.counts)
        self.mark_box(occ, a, (z0, 0, 0))
        return occ

    def mark_box(self, occ: np.ndarray, opaque: np.ndarray, origin: tuple[int, int, int]) -> None:
        """OR into ``occ`` (bool :attr:`counts`) the bricks made present by the voxels of
        the box ``opaque`` (ez, ey, ex) whose first voxel is ``origin`` (z, y, x): those
        whose box grown by one voxel meets a nonzero voxel of it. Marking every box of a
        partition of the volume (e.g. the bricks of a coarser grid, as a datacenter stores
        them) gives exactly :meth:`occupancy` of the whole volume."""
        m = np.asarray(opaque) != 0
        occ = self.check_occupancy(occ)
        if m.ndim != 3 or any(
            o < 0 or o + e > n for o, e, n in zip(origin, m.shape, self.shape, strict=True)
        ):
            raise ValueError(f"box {m.shape} at {origin} does not fit the volume {self.shape}")
        if not m.any():
            return
        # every voxel within one voxel of an opaque one (a 3×3×3 box, separably), in a box
        # one voxel larger per side, then clipped to the volume
        g = m
        for axis in range(3):
            e = g.shape[axis]
            grown = np.zeros(g.shape[:axis] + (e + 2,) + g.shape[axis + 1 :], dtype=np.bool_)
            for off in range(3):
                idx = [slice(None)] * 3
                idx[axis] = slice(off, off + e)
                grown[tuple(idx)] |= g
            g = grown
        crop: list[slice] = []
        starts: list[np.ndarray] = []
        ids: list[np.ndarray] = []
        for axis in range(3):
            lo = max(0, origin[axis] - 1)
            hi = min(self.shape[axis], origin[axis] + m.shape[axis] + 1)
            crop.append(slice(lo - origin[axis] + 1, hi - origin[axis] + 1))
            brick = np.arange(lo, hi) // self.size
            first = np.concatenate(([0], np.flatnonzero(np.diff(brick)) + 1))
            starts.append(first)
            ids.append(brick[first])
        red = g[tuple(crop)]
        for axis in range(3):
            red = np.logical_or.reduceat(red, starts[axis], axis=axis)
        occ[np.ix_(ids[0], ids[1], ids[2])] |= red


def _zeros(counts: tuple[int, int, int]) -> np.ndarray:
    return np.zeros(counts, dtype=np.bool_)


def occupancy_reference(opaque: np.ndarray, size: int = BRICK) -> np.ndarray:
    """Slow, obviously correct occupancy (for tests): grow each brick's box by one voxel
    and look for a nonzero voxel in it."""
    a = np.asarray(opaque) != 0
    nz, ny, nx = a.shape
    grid = BrickGrid((nz, ny, nx), size)
    occ = _zeros(grid.counts)
    for idx in grid.indices():
        (z0, z1), (y0, y1), (x0, x1) = grid.bounds(idx)
        box = a[max(0, z0 - 1) : z1 + 1, max(0, y0 - 1) : y1 + 1, max(0, x0 - 1) : x1 + 1]
        occ[idx] = bool(box.any())
    return occ
