"""Share-time withholding: voxels the owner does not share at all (``--crop``, ``--mask``).

Every scheme copies the opacity A_v into every share (DESIGN §4: the anatomy, the body
surface and the face are public to each datacenter). What must not be seen is therefore
withheld *before* sharing, on the pre-classified :class:`RGBAVolume`:

* :func:`apply_mask` — where the label is 0, ``A_v = 0`` and ``C_v = (0, 0, 0)``: the
  share of a withheld voxel is a zero-opacity voxel whose colour is a sharing of 0, so it
  contributes nothing to any image (the compositing weight ``O_i = A_v·T`` is 0) and
  nothing of its colour or opacity is shared;
* :func:`apply_crop` — only the voxels of an index box are kept: the grid is cut to the
  box (smaller shares, nothing outside is sent, not even as zeros) and the origin moves to
  the box's first voxel, ``origin' = origin + D·diag(spacing)·(x0, y0, z0)``, so every kept
  voxel keeps its patient position;
* :func:`withhold` — both, mask first (on the full grid), then the crop;
* :class:`WithheldSlabs` — the same, slab by slab, on a :class:`SlabClassifier` (streamed
  sharing, bounded memory): the label volume is sliced per slab (a memory-mapped label
  file is never read whole), only the crop's z range is classified, and every slab is
  bit-identical to the same rows of :func:`withhold` applied to :func:`classify`'s result.

The plain render of the withheld volume is what the client recovers from its shares: the
schemes see only this volume.

The opacity and colour of a *kept* voxel are those classification gave it: its gradient
(shading, gradient opacity) was computed by central differences that read its neighbours,
so the one layer of kept voxels along the boundary depends on the withheld values next to
it (the colour is secret-shared; the opacity of that layer is public).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._classify import ClassifiedSlab, SlabClassifier
from ._errors import ClassifyError
from ._types import RGBAVolume

__all__ = [
    "CropBox",
    "WithheldSlabs",
    "WithholdError",
    "apply_crop",
    "apply_mask",
    "crop_origin",
    "withhold",
]


class WithholdError(ClassifyError):
    """A crop box or a mask that does not fit the volume."""


@dataclass(frozen=True)
class CropBox:
    """A box of voxel indices, half-open per axis, in x, y, z order: voxel ``data[k, j, i]``
    is kept when ``lo[0] <= i < hi[0]``, ``lo[1] <= j < hi[1]`` and ``lo[2] <= k < hi[2]``.

    ``None`` in ``lo``/``hi`` means the grid's edge (:meth:`resolve` fills it in).
    """

    lo: tuple[int | None, int | None, int | None]
    hi: tuple[int | None, int | None, int | None]

    @classmethod
    def parse(cls, text: str) -> CropBox:
        """``"X0:X1,Y0:Y1,Z0:Z1"`` (voxel indices, X1 excluded; an empty bound is the edge,
        e.g. ``":,:,40:"`` keeps the slices from z = 40 up)."""
        parts = text.split(",")
        if len(parts) != 3:
            raise WithholdError(f"crop {text!r}: give X0:X1,Y0:Y1,Z0:Z1 (three ranges)")
        lo: list[int | None] = []
        hi: list[int | None] = []
        for axis, part in zip("XYZ", parts, strict=True):
            bounds = part.split(":")
            if len(bounds) != 2:
                raise WithholdError(f"crop {text!r}: {axis} range {part!r} is not LO:HI")
            vals: list[int | None] = []
            for b in bounds:
                b = b.strip()
                if not b:
                    vals.append(None)
                    continue
                try:
                    v = int(b)
                except ValueError:
                    raise WithholdError(
                        f"crop {text!r}: {axis} bound {b!r} is not a voxel index"
                    ) from None
                if v < 0:
                    raise WithholdError(f"crop {text!r}: {axis} bound {v} is negative")
                vals.append(v)
            lo.append(vals[0])
            hi.append(vals[1])
        return cls((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]))

    def resolve(self, dims: Sequence[int]) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
        """``(lo, hi)`` for a grid of ``dims`` (x, y, z): edges filled in, checked to hold at
        least one voxel inside the grid."""
        lo, hi = [], []
        for axis, n, a, b in zip("XYZ", dims, self.lo, self.hi, strict=True):
            a2 = 0 if a is None else a
            b2 = int(n) if b is None else b
            if not 0 <= a2 < b2 <= n:
                raise WithholdError(
                    f"crop {axis} range {a2}:{b2} is not inside 0:{n} (half-open, at least "
                    "one voxel)"
                )
            lo.append(a2)
            hi.append(b2)
        return (lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2])

    def flipped_x(self, nx: int) -> CropBox:
        """The same voxels after the index axis x is reversed (``data[:, :, ::-1]``):
        ``i → nx − 1 − i``, so ``[a, b)`` becomes ``[nx − b, nx − a)``."""
        a, b = self.lo[0], self.hi[0]
        a2 = None if b is None else nx - b
        b2 = None if a is None else nx - a
        return CropBox((a2, self.lo[1], self.lo[2]), (b2, self.hi[1], self.hi[2]))

    def __str__(self) -> str:
        def r(a: int | None, b: int | None) -> str:
            return f"{'' if a is None else a}:{'' if b is None else b}"

        return ",".join(r(a, b) for a, b in zip(self.lo, self.hi, strict=True))


def apply_mask(rgba: RGBAVolume, keep: ArrayLike) -> RGBAVolume:
    """``rgba`` with every voxel where ``keep`` is false (or 0) withheld: ``A_v = 0`` and
    ``C_v = 0``. ``keep``: shape ``(nz, ny, nx)`` as ``rgba.alpha`` (a label volume: any
    non-zero label is kept)."""
    k = np.asarray(keep)
    if k.shape != rgba.alpha.shape:
        raise WithholdError(
            f"mask of shape (z, y, x) {k.shape} does not fit the volume's {rgba.alpha.shape}"
        )
    drop = k == 0
    alpha = rgba.alpha.copy()
    rgb = rgba.rgb.copy()
    alpha[drop] = 0.0
    rgb[drop] = 0
    n = int(drop.sum())
    return replace(rgba, rgb=rgb, alpha=alpha, source=f"{rgba.source} | masked {n} voxels")


def crop_origin(
    origin: Sequence[float],
    spacing: Sequence[float],
    lo: Sequence[int],
    direction: Sequence[Sequence[float]] | None = None,
) -> tuple[float, float, float]:
    """The world position of voxel ``lo`` (x, y, z): ``origin + D·diag(spacing)·lo``."""
    d = np.eye(3) if direction is None else np.asarray(direction, dtype=np.float64)
    shift = d @ (np.asarray(spacing, dtype=np.float64) * np.asarray(lo, dtype=np.float64))
    o = np.asarray(origin, dtype=np.float64) + shift
    return (float(o[0]), float(o[1]), float(o[2]))


def apply_crop(
    rgba: RGBAVolume,
    box: CropBox,
    *,
    direction: Sequence[Sequence[float]] | None = None,
) -> RGBAVolume:
    """``rgba`` cut to the voxels of ``box``; the origin moves to the box's first voxel,
    ``origin + D·diag(spacing)·lo`` (``D = direction``, the identity when unknown)."""
    (x0, y0, z0), (x1, y1, z1) = box.resolve(rgba.dims)
    origin = crop_origin(rgba.origin, rgba.spacing, (x0, y0, z0), direction)
    return replace(
        rgba,
        rgb=np.ascontiguousarray(rgba.rgb[z0:z1, y0:y1, x0:x1]),
        alpha=np.ascontiguousarray(rgba.alpha[z0:z1, y0:y1, x0:x1]),
        origin=origin,
        source=f"{rgba.source} | cropped to {x0}:{x1},{y0}:{y1},{z0}:{z1}",
    )


def withhold(
    rgba: RGBAVolume,
    *,
    keep: ArrayLike | None = None,
    crop: CropBox | None = None,
    direction: Sequence[Sequence[float]] | None = None,
) -> RGBAVolume:
    """The volume to share: :func:`apply_mask` with ``keep`` (full grid), then
    :func:`apply_crop` with ``crop``; ``rgba`` itself when both are None."""
    out = rgba
    if keep is not None:
        out = apply_mask(out, keep)
    if crop is not None:
        out = apply_crop(out, crop, direction=direction)
    return out


class WithheldSlabs:
    """:func:`withhold` slab by slab: a :class:`SlabClassifier`'s slabs with the voxels
    where ``keep`` is 0 given ``A_v = 0``, ``C_v = 0`` and then cut to ``crop``.

    ``keep``: None or any array-like of shape ``(nz, ny, nx)`` (the classifier's grid)
    that can be sliced ``keep[z0:z1]`` — a memory-mapped label volume is read per slab.
    :attr:`shape`, :attr:`origin` are those of the withheld (cropped) grid and
    ``classify_slab(z0, z1)`` takes its rows; the result is bit-identical to rows
    ``z0:z1`` of ``withhold(classify(volume, …), keep=keep, crop=crop)``.  Only the
    crop's z range is classified (the gradient still reads the planes next to it).
    ``masked`` counts the voxels with opacity > 0 that the mask withheld inside the box.
    """

    def __init__(
        self,
        classifier: SlabClassifier,
        *,
        keep: Any = None,
        crop: CropBox | None = None,
        direction: Sequence[Sequence[float]] | None = None,
    ) -> None:
        self.classifier = classifier
        nz, ny, nx = classifier.shape
        if keep is not None and tuple(keep.shape) != (nz, ny, nx):
            raise WithholdError(
                f"mask of shape (z, y, x) {tuple(keep.shape)} does not fit the volume's "
                f"{(nz, ny, nx)}"
            )
        self.keep = keep
        box = CropBox((None, None, None), (None, None, None)) if crop is None else crop
        self.lo, self.hi = box.resolve((nx, ny, nz))
        self.cropped = crop is not None
        vol = classifier.volume
        self.origin = crop_origin(vol.origin, vol.spacing, self.lo, direction)
        self.spacing = vol.spacing
        self.slab = classifier.slab
        self.masked = 0

    @property
    def shape(self) -> tuple[int, int, int]:
        (x0, y0, z0), (x1, y1, z1) = self.lo, self.hi
        return (z1 - z0, y1 - y0, x1 - x0)

    @property
    def cut_voxels(self) -> int:
        """Voxels the crop cut away."""
        nz, ny, nx = self.classifier.shape
        a, b, c = self.shape
        return nz * ny * nx - a * b * c

    def classify_slab(self, z0: int, z1: int) -> ClassifiedSlab:
        """Rows ``z0:z1`` of the withheld grid."""
        (x0, y0, zc), (x1, y1, _) = self.lo, self.hi
        part = self.classifier.classify_slab(zc + z0, zc + z1)
        rgb, alpha = part.rgb, part.alpha  # fresh arrays of this call: ours to change
        if self.cropped:
            rgb = np.ascontiguousarray(rgb[:, y0:y1, x0:x1])
            alpha = np.ascontiguousarray(alpha[:, y0:y1, x0:x1])
        if self.keep is not None:
            drop = np.asarray(self.keep[zc + z0 : zc + z1]) == 0
            if self.cropped:
                drop = drop[:, y0:y1, x0:x1]
            self.masked += int(np.count_nonzero(alpha[drop] > 0))
            alpha[drop] = 0.0
            rgb[drop] = 0
        return ClassifiedSlab(z0, z1, rgb, alpha)

    def bounds(self) -> list[tuple[int, int]]:
        nz = self.shape[0]
        return [(z0, min(nz, z0 + self.slab)) for z0 in range(0, nz, self.slab)]

    def __iter__(self) -> Iterator[ClassifiedSlab]:
        for z0, z1 in self.bounds():
            yield self.classify_slab(z0, z1)

    def describe(self) -> tuple[str, dict[str, Any]]:
        return self.classifier.describe()
