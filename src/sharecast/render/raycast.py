"""The plain renderer R(V) (paper §4.1) and the float share renderer, as Python calls.

Python objects become plain arrays here before the compiled kernel is called.
:class:`PreparedOpacity` holds what only depends on the (public) opacity volume —
the contiguous alpha array and the block-maximum grid for empty-space skipping —
so a datacenter computes it once per volume, not once per frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from . import _float
from ._loop import cast_rays
from ._skip import block_grid_shape, block_max_opacity, empty_distance
from ._traverse import ALPHA_LUT, NO_DIST, NO_DIST_SHIFT, OpacityGrids
from .camera import Camera
from .options import DEFAULT_OPTIONS, ViewOptions
from .rays import Geometry

if TYPE_CHECKING:
    from ..classify import RGBAVolume

#: Default early-termination threshold τ: 0.5·10^−f for the default f = 6, so the
#: plain renderer terminates exactly where SR-MPVR does (DESIGN §1).
DEFAULT_TAU = 0.5e-6
#: Block edges 2^shift cells of the two empty-space-skipping grids (fine, coarse):
#: chosen by measurement (bonsai 512²: 21 % faster than one 16-cell grid, the CT head
#: unchanged).
DEFAULT_BLOCK_SHIFT = 3
DEFAULT_COARSE_SHIFT = 5
#: Blocks of the empty-space distance grid (2^shift cells), which the loop uses instead of
#: the two grids above: chosen by measurement (4-cell blocks; bonsai and CT head 512²,
#: −15..20 % CPU time against the two grids, bit-identical). A bricked volume builds it
#: over the fine grid's blocks (:meth:`PreparedOpacity.of_pool`).
DEFAULT_DIST_SHIFT = 2


#: brick shift of the dense layout: one brick holds the whole grid (x >> 62 = 0)
DENSE_SHIFT = 62


@dataclass(frozen=True)
class PreparedOpacity:
    """Public, view-independent rendering data of one volume: the opacity in the voxel
    storage the loop reads (:mod:`._traverse`: a brick pool and its table; the dense
    volume is one brick) and the block-maximum grids for empty-space skipping.

    ``alpha``: opacity pool (rows,), float32 or uint8 (read as float32(u)/255);
    ``table``: int64 slot per brick (C order, −1 = absent); ``brick_shift``: log2 of the
    brick edge, :data:`DENSE_SHIFT` for the dense layout (rows = voxels, table [0])."""

    alpha: np.ndarray
    bmax: np.ndarray
    shift: int
    geometry: Geometry
    cmax: np.ndarray
    cshift: int
    # the brick table (dense layout: one brick, slot 0)
    table: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    brick_shift: int = DENSE_SHIFT
    dist: np.ndarray = field(default_factory=lambda: NO_DIST)
    dist_shift: int = NO_DIST_SHIFT

    @classmethod
    def build(
        cls,
        alpha: np.ndarray,
        geometry: Geometry,
        shift: int = DEFAULT_BLOCK_SHIFT,
        coarse_shift: int = DEFAULT_COARSE_SHIFT,
        dist_shift: int | None = DEFAULT_DIST_SHIFT,
    ) -> PreparedOpacity:
        """The dense layout of ``alpha`` (nz, ny, nx) — float32, or uint8 u read as
        float32(u)/255 — its block-maximum grids (fine 2^shift, coarse 2^coarse_shift
        cells; a coarse shift ≤ the fine one means one level) and the empty-space distance
        grid over blocks of 2^dist_shift cells (``None``: none, the loop then skips with
        the two grids)."""
        a = np.asarray(alpha)
        a = np.ascontiguousarray(a, dtype=np.uint8 if a.dtype == np.uint8 else np.float32)
        if a.shape != geometry.shape:
            raise ValueError(f"alpha shape {a.shape} does not match geometry {geometry.shape}")
        _check_shifts(shift, coarse_shift)
        dist, ds = NO_DIST, NO_DIST_SHIFT
        if dist_shift is not None:
            _check_shifts(dist_shift, dist_shift)
            dist, ds = empty_distance(block_max_opacity(a, dist_shift)), int(dist_shift)
        fine = block_max_opacity(a, shift)
        coarse = fine if coarse_shift <= shift else block_max_opacity(a, coarse_shift)
        cs = shift if coarse_shift <= shift else coarse_shift
        return cls(a.reshape(-1), fine, shift, geometry, coarse, cs, dist=dist, dist_shift=ds)

    @classmethod
    def of_pool(
        cls,
        alpha: np.ndarray,
        table: np.ndarray,
        brick_size: int,
        geometry: Geometry,
        fine: np.ndarray,
        coarse: np.ndarray,
        shift: int = DEFAULT_BLOCK_SHIFT,
        coarse_shift: int = DEFAULT_COARSE_SHIFT,
    ) -> PreparedOpacity:
        """The bricked layout: opacity pool ``alpha`` (slots·B³,) of bricks of edge
        ``brick_size`` = B, ``table`` (one int64 per brick of the grid, C order: slot or
        −1) and the block-maximum grids of the whole volume (:func:`block_max_into`)."""
        b = int(brick_size)
        if b < 2 or b & (b - 1):
            raise ValueError(f"brick size must be a power of two >= 2, got {brick_size}")
        _check_shifts(shift, coarse_shift)
        t = np.ascontiguousarray(table, dtype=np.int64).reshape(-1)
        counts = tuple(-(-n // b) for n in geometry.shape)
        if t.size != int(np.prod(counts)):
            raise ValueError(f"brick table of {t.size} entries for a grid of {counts} bricks")
        if alpha.ndim != 1 or alpha.size % (b**3) or alpha.dtype not in (np.uint8, np.float32):
            raise ValueError("the opacity pool must be float32 or uint8 (slots·B³,)")
        if t.size and int(t.max()) >= alpha.size // b**3:
            raise ValueError("brick table names a slot beyond the pool")
        cs = shift if coarse_shift <= shift else coarse_shift
        for g, sh in ((fine, shift), (coarse, cs)):
            if g.shape != block_grid_shape(geometry.shape, sh) or g.dtype != np.float32:
                raise ValueError(f"block-maximum grid {g.dtype}{g.shape} does not fit the volume")
        # the distance grid over the fine grid's blocks (exact for any block size)
        return cls(
            alpha,
            fine,
            shift,
            geometry,
            coarse,
            cs,
            t,
            b.bit_length() - 1,
            dist=empty_distance(fine),
            dist_shift=int(shift),
        )

    @property
    def dense(self) -> bool:
        """True for the dense layout (one brick: the whole grid)."""
        return self.brick_shift == DENSE_SHIFT

    @property
    def grids(self) -> OpacityGrids:
        """The arrays the ray loop reads."""
        nz, ny, nx = self.geometry.shape
        u = np.uint64
        if self.dense:
            sy, sz, bvol, tby, tbz = nx, nx * ny, nx * ny * nz, 1, 1
        else:
            b = 1 << self.brick_shift
            nby, nbx = -(-ny // b), -(-nx // b)
            sy, sz, bvol, tby, tbz = b, b * b, b**3, nbx, nbx * nby
        return OpacityGrids(
            self.alpha,
            ALPHA_LUT,
            self.table,
            u(self.brick_shift),
            u(tby),
            u(tbz),
            u(sy),
            u(sz),
            u(bvol),
            int(nz),
            int(ny),
            int(nx),
            self.cmax,
            self.cshift,
            self.bmax,
            self.shift,
            self.dist,
            self.dist_shift,
        )


def _check_shifts(shift: int, coarse_shift: int) -> None:
    for name, v in (("block shift", shift), ("coarse block shift", coarse_shift)):
        if not (0 <= v <= 8):
            raise ValueError(f"{name} must be in 0..8, got {v}")


@dataclass(frozen=True)
class RenderedImage:
    """A rendered image: ``rgb`` uint8 (H, W, 3) = ⌊C + ε⌋ clamped to 0..255, ``alpha``
    float64 (H, W) = Σ O_i = 1 − T, and ``color`` float64 (H, W, 3) = C unfloored."""

    rgb: np.ndarray
    alpha: np.ndarray
    color: np.ndarray


def resolve_step(geometry: Geometry, step: float | None) -> float:
    """The sampling step: the smallest spacing unless given; validated."""
    s = geometry.default_step() if step is None else float(step)
    if not (np.isfinite(s) and s > 0):
        raise ValueError(f"step must be a positive number of world units, got {step!r}")
    if geometry.diagonal / s > 1e6:
        raise ValueError(f"step {s} is too small: over a million samples per ray")
    return s


def composite(
    colors: np.ndarray,
    prepared: PreparedOpacity,
    camera: Camera,
    *,
    step: float | None = None,
    tau: float = DEFAULT_TAU,
    skip: bool = True,
    options: ViewOptions = DEFAULT_OPTIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Composite ``colors`` (nz, ny, nx, C) along the camera's rays.

    Returns ``(C, A)``: float64 (H, W, C) composite colours Σ O_i C_{s_i} and float64
    (H, W) pixel opacity. Works on uint8 RGB (plain) and on share channels. ``options``:
    the view-time controls (crop, clip, opacity, jitter — on by default —, τ overriding
    ``tau`` when set).
    """
    tau = options.resolve_tau(tau)
    if not (np.isfinite(tau) and 0.0 <= tau < 1.0):
        raise ValueError(f"tau must be in [0, 1), got {tau!r}")
    geom = prepared.geometry
    s = resolve_step(geom, step)
    return cast_rays(
        _float,
        _float.PARAMS,
        colors,
        prepared.grids,
        geom,
        camera,
        step=s,
        tau=tau,
        skip=skip,
        options=options,
    )


#: The colour floor's tolerance ε: rendered colour = ⌊C + ε⌋. A colour that is an integer
#: in exact arithmetic (a fully opaque region of one colour: C = Σ_v D_v C_v with Σ D_v = 1)
#: comes out of float64 a few ulps either side of it, and float renderers that sum in a
#: different order (the plain one, SR-MSSS's Lagrange recombination, whose error is
#: ≈ 5·10^−10 measured) would floor it to different levels. ε moves the decision to
#: n − 2^−10, where no natural cluster lies (and above the termination cluster
#: C = n·(1 − T), T < τ: 255·τ ≈ 1.3·10^−4 for the default τ). A 1/1024 of a level, invisible.
FLOOR_EPSILON = 2.0**-10


def to_rgb8(color: np.ndarray) -> np.ndarray:
    """Rendered colour = ⌊C + ε⌋ clamped to 0..255 (DESIGN §1, :data:`FLOOR_EPSILON`), uint8."""
    rgb: np.ndarray = np.clip(np.floor(color + FLOOR_EPSILON), 0, 255).astype(np.uint8)
    return rgb


def render(
    rgba: RGBAVolume,
    camera: Camera,
    *,
    step: float | None = None,
    tau: float = DEFAULT_TAU,
    skip: bool = True,
    prepared: PreparedOpacity | None = None,
    options: ViewOptions = DEFAULT_OPTIONS,
) -> RenderedImage:
    """Conventional pre-classification ray-casting R(V) of an :class:`RGBAVolume`, with
    the view-time controls ``options`` (:class:`~sharecast.render.options.ViewOptions`)."""
    prep = prepared or PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
    c, a = composite(rgba.rgb, prep, camera, step=step, tau=tau, skip=skip, options=options)
    return RenderedImage(to_rgb8(c), a, c)
