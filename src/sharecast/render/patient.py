"""Crop boxes and clip planes in patient space (LPS, or RAS when asked), converted to the
renderer's grid frame through the volume's voxel-to-patient transform.

Frames (:mod:`sharecast.volume._types`, :mod:`sharecast.render.views`). Voxel index
``idx = (i, j, k)`` sits at

* the patient point ``P = origin + D · (spacing ⊙ idx)`` (LPS mm; ``D`` = ``Volume.direction``,
  column ``a`` the unit LPS direction of index axis ``a``; ``D = I`` when unknown), and at
* the grid-frame point ``g = origin + spacing ⊙ idx`` the renderers work in
  (:class:`~sharecast.render.ViewOptions` is in this frame).

Hence ``P = origin + D·(g − origin)`` and ``g = origin + D⁻¹·(P − origin)`` (``D⁻¹ = Dᵀ``
for an orthonormal ``D``; the inverse is used, so a non-orthogonal gantry-tilt ``D`` is
exact too). RAS is LPS with x and y negated: ``P_LPS = diag(−1, −1, 1)·P_RAS``, for points
and normals alike.

Clip plane. The kept half-space ``(P − p)·n ≥ 0`` (patient point ``p``, normal ``n``)
is, with ``P − p = D·(g − origin) + (origin − p)``,

    (g − origin)·(Dᵀn) + (origin − p)·n ≥ 0,

i.e. the grid-frame plane with normal ``n_g = Dᵀn`` through ``p_g = origin + D⁻¹(p − origin)``
(``(p_g − origin)·Dᵀn = (p − origin)·n``). In voxel-index space (``g − origin =
spacing ⊙ idx``) it is ``a·idx + b ≥ 0`` with ``a = Dᵀn ⊙ spacing`` and
``b = n·(origin − p)`` — exactly what :meth:`ViewOptions.index_planes` computes from
``(p_g, n_g)``, so the renderers need no direction matrix.

Crop box. An axis-aligned patient box ``[lo, hi]`` is the intersection of six half-spaces
``(P − lo)·e_a ≥ 0`` and ``(hi − P)·e_a ≥ 0``. When ``D`` is a signed permutation (every
index axis along a patient axis: identity, flipped, coronal, sagittal, RAS storage) its
grid-frame image is again an axis-aligned box: the grid-frame ``crop`` (min/max of its 8
converted corners), exact, no plane used. For an oblique ``D`` it is a rotated box; it
becomes the grid-frame bounding box of its 8 corners (``crop``, a superset: it only speeds
up the ray–box clipping) **plus** the box's faces as clip planes — only the faces that
cut the volume: a face whose kept side holds all 8 corners of the volume's box of voxel
centres changes nothing and is dropped. The renderers apply at most
:data:`~sharecast.render.options.MAX_CLIP_PLANES` (6) planes in all, so an oblique crop
that cuts the volume on ``m`` faces leaves ``6 − m`` planes for ``--clip``; more is refused
with a message that says so (3D Slicer's six clipping planes have the same limit).

Everything here is public geometry (DESIGN §4: crop boxes and clip planes are decided from
public data); the conversion runs where the direction is known (the owner's or client's
machine), and a datacenter receives the grid-frame :class:`ViewOptions` it always did.

:func:`kept_region` decides exactly whether anything of the volume is left: the region
kept is the convex polytope (volume box ∩ crop ∩ planes); it is non-empty iff some
triple of its bounding planes meets in a point that satisfies all of them (a bounded,
non-empty polyhedron has a vertex).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .options import MAX_CLIP_PLANES, ClipPlane, ViewOptions

__all__ = [
    "PatientFrame",
    "Space",
    "SPACES",
    "kept_region",
    "patient_bounds",
    "patient_options",
    "index_crop_options",
]

Space = Literal["LPS", "RAS"]
SPACES: tuple[str, ...] = ("LPS", "RAS")
_RAS = np.array([-1.0, -1.0, 1.0])  # LPS <-> RAS (its own inverse)
_PERM_TOL = 1e-9


def _to_lps(v: Sequence[float] | np.ndarray, space: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a * _RAS if _space(space) == "RAS" else a


def _space(space: str) -> str:
    s = str(space).strip().upper()
    if s not in SPACES:
        raise ValueError(f"space must be LPS or RAS, got {space!r}")
    return s


@dataclass(frozen=True)
class PatientFrame:
    """The public geometry that places a grid in patient space: ``shape`` (nz, ny, nx),
    ``spacing`` and ``origin`` (x, y, z) and ``direction`` ``D`` (rows of the matrix, as
    ``Volume.direction``; ``None``: orientation unknown, ``D = I``)."""

    shape: tuple[int, int, int]
    spacing: tuple[float, float, float]
    origin: tuple[float, float, float]
    direction: Any = None

    @classmethod
    def of(cls, vol: Any, direction: Any = None) -> PatientFrame:
        """Of anything with ``shape``/``alpha``, ``spacing``, ``origin`` and (optionally)
        ``direction``: a :class:`~sharecast.volume.Volume` (after
        :func:`~sharecast.volume.orientation.right_handed` when it is the one rendered), a
        share volume with the ``direction`` given separately, a manifest's geometry."""
        shape = vol.alpha.shape if hasattr(vol, "alpha") else vol.shape
        d = direction if direction is not None else getattr(vol, "direction", None)
        return cls(
            tuple(int(s) for s in shape[:3]),  # type: ignore[arg-type]
            tuple(float(s) for s in vol.spacing),  # type: ignore[arg-type]
            tuple(float(o) for o in vol.origin),  # type: ignore[arg-type]
            d,
        )

    @property
    def d(self) -> np.ndarray:
        """``D`` as float64 3x3, columns normalised (the identity when unknown)."""
        if self.direction is None:
            return np.eye(3)
        m = np.asarray(self.direction, dtype=np.float64).reshape(3, 3)
        out: np.ndarray = m / np.linalg.norm(m, axis=0)
        return out

    def index_corners(self) -> np.ndarray:
        """The 8 corners of the box of voxel centres, voxel index (8, 3)."""
        nz, ny, nx = self.shape
        hi = np.array([nx - 1.0, ny - 1.0, nz - 1.0])
        return np.array([[hi[a] if (c >> a) & 1 else 0.0 for a in range(3)] for c in range(8)])

    def index_to_patient(self, idx: np.ndarray) -> np.ndarray:
        """``P = origin + D·(spacing ⊙ idx)`` (LPS), rows of ``idx`` (n, 3)."""
        q = np.asarray(idx, dtype=np.float64) * np.asarray(self.spacing)
        out: np.ndarray = np.asarray(self.origin) + q @ self.d.T
        return out

    def patient_to_grid(self, p: np.ndarray) -> np.ndarray:
        """``g = origin + D⁻¹·(P − origin)``, rows of ``p`` (n, 3) in LPS."""
        pts = np.asarray(p, dtype=np.float64)
        if self.identity:  # exactly the patient coordinates (no rounding through origin)
            return pts.copy()
        org = np.asarray(self.origin)
        out: np.ndarray = org + (pts - org) @ np.linalg.inv(self.d).T
        return out

    @property
    def identity(self) -> bool:
        """Whether the grid frame is the patient frame (``D = I``, or unknown)."""
        return self.direction is None or bool(np.array_equal(self.d, np.eye(3)))

    def grid_plane(self, point: Any, normal: Any) -> ClipPlane:
        """The grid-frame plane of the LPS plane ``(P − point)·normal ≥ 0`` (module
        docstring): normal ``Dᵀn``, point ``origin + D⁻¹(point − origin)``."""
        n = np.asarray(normal, dtype=np.float64)
        pg = self.patient_to_grid(np.asarray(point, dtype=np.float64)[None, :])[0]
        ng = self.d.T @ n
        return ClipPlane(tuple(float(v) for v in pg), tuple(float(v) for v in ng))  # type: ignore[arg-type]

    @property
    def axis_aligned(self) -> bool:
        """Whether ``D`` is a signed permutation (each index axis along a patient axis)."""
        a = np.abs(self.d)
        return bool(np.all((a < _PERM_TOL) | (np.abs(a - 1.0) < _PERM_TOL)))


def patient_bounds(frame: PatientFrame, space: str = "LPS") -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``: the axis-aligned patient-space (``space``) bounds of the volume's box of
    voxel centres (its 8 corners through ``P = origin + D·(spacing ⊙ idx)``), mm."""
    p = frame.index_to_patient(frame.index_corners())
    if _space(space) == "RAS":
        p = p * _RAS
    return p.min(axis=0), p.max(axis=0)


def _crop_tuple(lo: np.ndarray, hi: np.ndarray) -> tuple[float, float, float, float, float, float]:
    return (
        float(lo[0]),
        float(hi[0]),
        float(lo[1]),
        float(hi[1]),
        float(lo[2]),
        float(hi[2]),
    )


def patient_options(
    frame: PatientFrame,
    *,
    crop: Sequence[float] | None = None,
    clip: Sequence[Any] = (),
    space: str = "LPS",
    base: ViewOptions | None = None,
) -> ViewOptions:
    """``base`` (default :class:`ViewOptions`\\ ``()``) with ``crop`` (``x0, x1, y0, y1, z0, z1``)
    and ``clip`` planes (:class:`ClipPlane`, ``{point, normal}``, six numbers or a
    ``(point, normal)`` pair) given in patient space (``space`` LPS or RAS, mm) converted to the
    grid frame the renderers apply (module docstring). ``base``'s own crop and clip (grid
    frame) are replaced. Raises ``ValueError`` for a malformed box, more than six planes in
    all, or a crop or clip that keeps nothing of the volume."""
    opts = base if base is not None else ViewOptions()
    sp = _space(space)
    planes: list[ClipPlane] = []
    for c in clip:
        if (
            isinstance(c, Sequence)
            and not isinstance(c, str | bytes)
            and len(c) == 2
            and all(isinstance(v, Sequence) for v in c)
        ):
            pl = ClipPlane(tuple(c[0]), tuple(c[1]))  # (point, normal)
        else:
            pl = ClipPlane.from_dict(c)
        planes.append(frame.grid_plane(_to_lps(pl.point, sp), _to_lps(pl.normal, sp)))
    grid_crop = None
    crop_planes: list[ClipPlane] = []
    if crop is not None:
        box = ViewOptions(crop=tuple(crop)).crop  # type: ignore[arg-type]  # validates
        assert box is not None
        c = np.asarray(box, dtype=np.float64)
        lo, hi = c[0::2], c[1::2]
        if sp == "RAS":  # x, y negated: the bounds swap
            lo, hi = np.minimum(lo * _RAS, hi * _RAS), np.maximum(lo * _RAS, hi * _RAS)
        pts = np.array([[hi[a] if (k >> a) & 1 else lo[a] for a in range(3)] for k in range(8)])
        g = frame.patient_to_grid(pts)
        grid_crop = _crop_tuple(g.min(axis=0), g.max(axis=0))
        if not frame.axis_aligned:
            vol_p = frame.index_to_patient(frame.index_corners())
            for a in range(3):
                e = np.zeros(3)
                e[a] = 1.0
                if np.any(vol_p[:, a] < lo[a]):  # the low face cuts the volume
                    crop_planes.append(frame.grid_plane(tuple(lo), tuple(e)))
                if np.any(vol_p[:, a] > hi[a]):
                    crop_planes.append(frame.grid_plane(tuple(hi), tuple(-e)))
    total = len(crop_planes) + len(planes)
    if total > MAX_CLIP_PLANES:
        raise ValueError(
            f"the oblique crop box becomes {len(crop_planes)} clip planes in the volume's "
            f"frame; with {len(planes)} more that is {total}, over the {MAX_CLIP_PLANES} "
            "the renderers apply: give fewer clip planes or a crop box that cuts fewer faces"
        )
    out = opts.with_(crop=grid_crop, clip=tuple(crop_planes + planes))
    if kept_region(frame, out) is None:
        raise ValueError(
            "the crop box / clip planes keep nothing of the volume (patient bounds "
            + _bounds_text(frame, sp)
            + ")"
        )
    return out


def index_crop_options(
    frame: PatientFrame,
    box: Sequence[float],
    *,
    base: ViewOptions | None = None,
    x_reversed: bool = False,
) -> ViewOptions:
    """``base`` with a crop box in voxel indices ``(i0, i1, j0, j1, k0, k1)`` of the file's
    own index frame (``x_reversed``: the rendered volume is the file's with index x reversed,
    :func:`~sharecast.volume.orientation.right_handed`, so ``i → nx − 1 − i``), as the grid
    frame crop ``origin + spacing ⊙ idx``. Raises ``ValueError`` when it keeps nothing."""
    b = ViewOptions(crop=tuple(box)).crop  # type: ignore[arg-type]  # validates
    assert b is not None
    c = np.asarray(b, dtype=np.float64)
    lo, hi = c[0::2].copy(), c[1::2].copy()
    if x_reversed:
        nx = frame.shape[2]
        lo[0], hi[0] = nx - 1 - hi[0], nx - 1 - lo[0]
    org, spc = np.asarray(frame.origin), np.asarray(frame.spacing)
    out = (base or ViewOptions()).with_(crop=_crop_tuple(org + spc * lo, org + spc * hi))
    if kept_region(frame, out) is None:
        nz, ny, nx = frame.shape
        raise ValueError(
            f"the voxel-index crop keeps nothing of the volume (indices 0..{nx - 1}, "
            f"0..{ny - 1}, 0..{nz - 1})"
        )
    return out


def _bounds_text(frame: PatientFrame, space: str) -> str:
    lo, hi = patient_bounds(frame, space)
    return (
        f"{space} "
        + ", ".join(f"{a}: {lo[i]:.4g}..{hi[i]:.4g}" for i, a in enumerate("xyz"))
        + " mm"
    )


def kept_region(frame: PatientFrame, options: ViewOptions) -> np.ndarray | None:
    """The voxel-index bounding box ``[[lo], [hi]]`` (x, y, z) of what ``options``' crop and
    clip planes keep of the box of voxel centres, or ``None`` when nothing is kept (exact
    up to 1e-9 voxel: the vertex enumeration of the module docstring)."""
    nz, ny, nx = frame.shape
    box = options.index_box(frame.shape, frame.spacing, frame.origin)
    rows = [np.array([1.0, 0, 0, -box[0, 0]]), np.array([-1.0, 0, 0, box[1, 0]])]
    rows += [np.array([0, 1.0, 0, -box[0, 1]]), np.array([0, -1.0, 0, box[1, 1]])]
    rows += [np.array([0, 0, 1.0, -box[0, 2]]), np.array([0, 0, -1.0, box[1, 2]])]
    if np.any(box[1] < box[0]):
        return None
    rows += list(options.index_planes(frame.spacing, frame.origin))
    h = np.array(rows)
    a, b = h[:, :3], h[:, 3]
    scale = np.linalg.norm(a, axis=1)
    verts = []
    for tri in itertools.combinations(range(len(h)), 3):
        m = a[list(tri)]
        if abs(np.linalg.det(m)) < 1e-12 * float(np.prod(scale[list(tri)])):
            continue
        x = np.linalg.solve(m, -b[list(tri)])
        if np.all(a @ x + b >= -1e-9 * np.maximum(scale, 1.0) * max(nx, ny, nz)):
            verts.append(x)
    if not verts:
        return None
    v = np.array(verts)
    return np.stack([v.min(axis=0), v.max(axis=0)])
