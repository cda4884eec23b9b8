"""Brick pools: the bricked voxel storage the ray loop reads (:mod:`._traverse`).

A :class:`BrickPool` holds up to ``slots`` bricks of edge B (``B³`` rows each, C order
inside the brick, edge bricks zero-padded) of share or colour values (rows, C) and their
opacity (rows,) — uint8 u (read as float32(u)/255, exactly the wire's uint8 opacity) or
float32 — plus the brick table (slot per brick, −1 = not held). The renderer reads a brick
that is not held as colour 0 and opacity 0, which is exact for every absent brick
(:mod:`sharecast.volume.bricks`); a caller that holds only some present bricks (a lazily
loaded datacenter volume) must hold every present brick a view can touch.

:func:`bricked` cuts a dense volume into the pool of its present bricks (tests, and
uploads in the dense format). Memory: ``B³·(C·itemsize + alpha itemsize)`` bytes per held
brick (SR-MPVR, uint8 opacity: 25 bytes per voxel; 17 with ``packed=True``, three 42-bit
shares in two int64 words, :mod:`.packing`) plus the table (8 bytes per brick) and the skip
grids (4 bytes per 8³ cells).
"""

from __future__ import annotations

import numpy as np

from ..volume.bricks import BRICK, BrickGrid, BrickIndex
from ._skip import block_grid_shape, block_max_into
from .packing import WORDS, PackedShares, pack
from .raycast import DEFAULT_BLOCK_SHIFT, DEFAULT_COARSE_SHIFT, PreparedOpacity
from .rays import Geometry


def exact_u8(alpha: np.ndarray) -> np.ndarray | None:
    """``alpha`` as uint8 u with float32(u)/255 == alpha bit for bit, or None if some
    value is not such a k/255."""
    a = np.asarray(alpha)
    if a.dtype == np.uint8:
        return a
    u8 = np.rint(a.astype(np.float64) * 255.0).clip(0, 255).astype(np.uint8)
    back = u8.astype(np.float32) / np.float32(255)
    if not np.array_equal(back.view(np.uint32), np.asarray(a, np.float32).view(np.uint32)):
        return None
    return u8


class BrickPool:
    """A pool of ``slots`` bricks of one volume (module doc); filled with :meth:`put`.

    ``packed``: hold 3-channel int64 values below 2^42 as :class:`~.packing.PackedShares`
    (two words per voxel); :meth:`put` still takes the values (…, 3)."""

    def __init__(
        self,
        geometry: Geometry,
        *,
        slots: int,
        channels: int,
        dtype: np.dtype | type,
        alpha_dtype: np.dtype | type = np.uint8,
        size: int = BRICK,
        fine: np.ndarray | None = None,
        coarse: np.ndarray | None = None,
        shift: int = DEFAULT_BLOCK_SHIFT,
        coarse_shift: int = DEFAULT_COARSE_SHIFT,
        packed: bool = False,
    ) -> None:
        if packed and (int(channels) != 3 or np.dtype(dtype) != np.int64):
            raise ValueError("a packed pool holds 3 channels of int64 values")
        self.packed = bool(packed)
        self.grid = BrickGrid(geometry.shape, size)
        self.geometry = geometry
        self.bvol = size**3
        self.slots = int(slots)
        # np.empty: pages of slots never filled are never touched (no memory)
        cols = WORDS if packed else int(channels)
        self.values = np.empty((self.slots * self.bvol, cols), dtype=dtype)
        if packed:
            self.values = self.values.view(PackedShares)
        self.alpha = np.empty(self.slots * self.bvol, dtype=alpha_dtype)
        self.table = np.full(self.grid.nbricks, -1, dtype=np.int64)
        self._owner = np.full(self.slots, -1, dtype=np.int64)  # slot -> brick it holds
        self.shift, self.coarse_shift = shift, max(coarse_shift, shift)
        self.build_grids = fine is None
        self.fine = np.zeros(block_grid_shape(geometry.shape, shift), np.float32)
        self.coarse = np.zeros(block_grid_shape(geometry.shape, self.coarse_shift), np.float32)
        if fine is not None:
            self.fine[...] = fine
        if coarse is not None:
            self.coarse[...] = coarse
        self._prepared: PreparedOpacity | None = None

    @property
    def brick_bytes(self) -> int:
        """Bytes one held brick takes."""
        return self.bvol * (self.values.shape[1] * self.values.itemsize + self.alpha.itemsize)

    def slot_of(self, index: BrickIndex) -> int:
        return int(self.table[self.grid.flat(index)])

    def put(self, slot: int, index: BrickIndex, values: np.ndarray, alpha: np.ndarray) -> None:
        """Hold brick ``index`` in ``slot``: ``values`` (bz, by, bx, C) and ``alpha``
        (bz, by, bx), the brick's voxels (or a padded B³ block); the block-maximum grids
        are raised by its opacity unless they were given whole."""
        if not 0 <= slot < self.slots:
            raise IndexError(f"slot {slot} outside the pool of {self.slots}")
        b = self.grid.size
        ez, ey, ex = self.grid.brick_shape(index)
        flat = self.grid.flat(index)
        old = int(self._owner[slot])  # the brick this slot held, if it still does
        if old >= 0 and self.table[old] == slot:
            self.table[old] = -1
        rows = slice(slot * self.bvol, (slot + 1) * self.bvol)
        v = self.values[rows].reshape(b, b, b, -1)
        a = self.alpha[rows].reshape(b, b, b)
        if (ez, ey, ex) != (b, b, b):
            v[ez:], v[:, ey:], v[:, :, ex:] = 0, 0, 0
            a[ez:], a[:, ey:], a[:, :, ex:] = 0, 0, 0
        src = np.asarray(values).reshape(values.shape[:3] + (-1,))[:ez, :ey, :ex]
        v[:ez, :ey, :ex] = pack(src) if self.packed else src
        a[:ez, :ey, :ex] = np.asarray(alpha)[:ez, :ey, :ex]
        if self.build_grids:
            origin = tuple(lo for lo, _ in self.grid.bounds(index))
            shape = self.geometry.shape
            block_max_into(self.fine, a, origin, shape, self.shift)  # type: ignore[arg-type]
            if self.coarse_shift > self.shift:
                block_max_into(self.coarse, a, origin, shape, self.coarse_shift)  # type: ignore[arg-type]
        self.table[flat] = slot
        self._owner[slot] = flat

    def drop(self, index: BrickIndex) -> None:
        """Stop holding brick ``index`` (its slot may be reused)."""
        self.table[self.grid.flat(index)] = -1

    @property
    def prepared(self) -> PreparedOpacity:
        """The :class:`PreparedOpacity` reading this pool (it shares the pool's arrays, so
        later :meth:`put` calls are seen)."""
        if self._prepared is None:
            coarse = self.coarse if self.coarse_shift > self.shift else self.fine
            self._prepared = PreparedOpacity.of_pool(
                self.alpha,
                self.table,
                self.grid.size,
                self.geometry,
                self.fine,
                coarse,
                self.shift,
                self.coarse_shift,
            )
        return self._prepared


def bricked(
    values: np.ndarray,
    alpha: np.ndarray,
    geometry: Geometry,
    *,
    size: int = BRICK,
    occupancy: np.ndarray | None = None,
    packed: bool = False,
) -> tuple[np.ndarray, PreparedOpacity]:
    """The brick pool of a dense volume: ``(pool values (rows, C), prepared)`` holding its
    present bricks (``occupancy``, default :meth:`BrickGrid.occupancy` of ``alpha``) in C
    order; opacity as uint8 when every value is an exact k/255, else float32; ``packed``:
    SR-MPVR values held packed (:class:`BrickPool`)."""
    vals = np.asarray(values)
    if vals.ndim == 3:
        vals = vals[..., None]
    grid = BrickGrid(geometry.shape, size)
    occ = grid.occupancy(alpha) if occupancy is None else grid.check_occupancy(occupancy)
    u8 = exact_u8(alpha)
    a = u8 if u8 is not None else np.asarray(alpha, dtype=np.float32)
    present = list(grid.present_indices(occ))
    pool = BrickPool(
        geometry,
        slots=len(present),
        channels=vals.shape[3],
        dtype=vals.dtype,
        alpha_dtype=a.dtype,
        size=size,
        packed=packed,
    )
    for slot, idx in enumerate(present):
        sl = grid.slices(idx)
        pool.put(slot, idx, vals[sl], a[sl])
    return pool.values, pool.prepared
