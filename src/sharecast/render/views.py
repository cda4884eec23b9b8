"""Named views in patient space, fit-to-bounds framing and orientation letters.

Built on the public :class:`~sharecast.render.camera.Camera` only: every function returns
an ordinary camera in the renderer's frame, so the plain renderer and every share renderer
see the very same rays.

Frames. The renderer works in the *grid frame* ``g = origin + diag(spacing)·(i, j, k)``
(axis-aligned, :class:`~sharecast.render.rays.Geometry`). A volume that knows its patient
orientation (``sharecast.volume.Volume.direction``, ``D``, LPS) places voxel ``(i, j, k)``
at ``P = origin + D·diag(spacing)·(i, j, k)``; hence ``P = origin + D·(g − origin)`` and a
patient-space camera becomes a grid-frame camera by ``g = origin + Dᵀ·(P − origin)`` for
points and ``Dᵀ·v`` for directions (``D`` orthonormal). A rotation keeps the image
right-handed; a reflection (``det D < 0``) cannot be a camera — such volumes are first made
right-handed (:func:`sharecast.volume.orientation.right_handed`, the same patient geometry
with index axis x reversed). An oblique, non-orthogonal ``D`` (gantry tilt) is replaced by
its nearest rotation (polar decomposition) for the camera.

Named views (3D Slicer's view-controller buttons; the patient frame is LPS: +x Left,
+y Posterior, +z Superior). ``toward`` points from the centre to the eye::

    view        eye on the patient's   toward       image up      image right
    anterior    front                  (0, −1, 0)   S (0, 0, 1)   L   (facing the patient)
    posterior   back                   (0, +1, 0)   S             R
    left        left side              (+1, 0, 0)   S             P
    right       right side             (−1, 0, 0)   S             A
    superior    top of the head        (0, 0, +1)   A (0, −1, 0)  R
    inferior    feet                   (0, 0, −1)   P (0, +1, 0)  R

So in the anterior view the patient's left is on the image's right, as in Slicer's 3D view
after "A" (Slicer's ``ctkVTKRenderView::lookFromAxis``: camera at the centre + A, view-up
S; superior: view-up A; inferior: view-up P).

Azimuth φ and elevation θ (degrees) turn the eye about the view's centre relative to the
named view: with ``b = −toward``, ``u = up``, ``a = b × u``, the eye direction is
``cos θ (sin φ·a − cos φ·b) + sin θ·u`` (φ = θ = 0 is the named view; θ = 90 looks down
from ``u``) and the camera up ``cos θ·u − sin θ (sin φ·a − cos φ·b)`` (continuous over the
pole). From ``anterior``, φ = +90 puts the eye on the patient's left.

Fit to bounds. :func:`opaque_bounds` is the index box of the voxels with public opacity
``α > 0``; :func:`fit_camera` places the target at the box centre and moves the eye back
(perspective) or sets ``parallel_scale`` (parallel) so that the eight box corners fill a
fraction ``fill`` (default 0.9) of the tighter image side at ``zoom = 1``: for a corner with
camera coordinates ``(x, y, z)`` (right, up, depth from the target), perspective needs
``d ≥ |y|/(zoom·fill·t) − z`` and ``d ≥ |x|/(zoom·fill·t·aspect) − z`` with
``t = tan(fov_y / 2)``; parallel needs ``s ≥ max(|y|, |x|/aspect)/(fill·zoom)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .camera import Camera, Projection

__all__ = [
    "NAMED_VIEWS",
    "VIEW_AXES",
    "corners",
    "fit_camera",
    "grid_rotation",
    "named_view",
    "opaque_bounds",
    "orientation_labels",
    "draw_orientation_labels",
    "view_direction",
]

Vec = NDArray[np.float64]
ViewName = Literal["anterior", "posterior", "left", "right", "superior", "inferior"]

#: ``name: (toward the eye, image up)`` in LPS.
VIEW_AXES: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "anterior": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "posterior": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "left": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "right": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "superior": ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0)),
    "inferior": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
}
NAMED_VIEWS = tuple(VIEW_AXES)
_LETTERS = (("L", "R"), ("P", "A"), ("S", "I"))
_FILL = 0.9


def grid_rotation(direction: Sequence[Sequence[float]] | NDArray[np.float64] | None) -> Vec:
    """The rotation ``R`` used for ``D`` (identity for ``None``): ``D`` itself when it is
    orthonormal, else its polar factor ``U·Vᵀ`` (``D = U Σ Vᵀ``). Raises ``ValueError`` for a
    reflection (``det D < 0``)."""
    if direction is None:
        return np.eye(3)
    d = np.asarray(direction, dtype=np.float64)
    if d.shape != (3, 3) or not np.all(np.isfinite(d)):
        raise ValueError(f"direction must be a finite 3x3 matrix, got {d.tolist()}")
    u, _, vt = np.linalg.svd(d)
    r: Vec = u @ vt
    if np.linalg.det(r) < 0:
        raise ValueError(
            "the direction matrix is a reflection (left-handed index frame): make the volume "
            "right-handed first (sharecast.volume.orientation.right_handed)"
        )
    return r


def view_direction(view: str, azimuth: float = 0.0, elevation: float = 0.0) -> tuple[Vec, Vec]:
    """``(toward_eye, up)`` in LPS of ``view`` turned by ``azimuth``/``elevation`` (degrees)."""
    key = view.strip().lower()
    if key not in VIEW_AXES:
        raise ValueError(f"unknown view {view!r}: choose one of {', '.join(NAMED_VIEWS)}")
    for name, v in (("azimuth", azimuth), ("elevation", elevation)):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v!r}")
    toward, up = (np.asarray(v, dtype=np.float64) for v in VIEW_AXES[key])
    b = -toward
    a = np.cross(b, up)
    az, el = math.radians(azimuth), math.radians(elevation)
    horiz = math.sin(az) * a - math.cos(az) * b
    d: Vec = math.cos(el) * horiz + math.sin(el) * up
    u: Vec = math.cos(el) * up - math.sin(el) * horiz
    return d, u


def opaque_bounds(
    alpha: NDArray[np.floating], threshold: float = 0.0
) -> tuple[tuple[int, int, int], tuple[int, int, int]] | None:
    """Index box ``((i0, j0, k0), (i1, j1, k1))`` (x, y, z order, inclusive) of the voxels
    with ``alpha > threshold``; ``None`` when there are none."""
    m = np.asarray(alpha) > threshold
    if m.ndim != 3:
        raise ValueError(f"alpha must be 3-D (z, y, x), got shape {m.shape}")
    if not m.any():
        return None
    out = []
    for axis in (2, 1, 0):  # x, y, z of a [z, y, x] array
        other = tuple(a for a in range(3) if a != axis)
        idx = np.flatnonzero(m.any(axis=other))
        out.append((int(idx[0]), int(idx[-1])))
    return (out[0][0], out[1][0], out[2][0]), (out[0][1], out[1][1], out[2][1])


def corners(
    lo: Sequence[float], hi: Sequence[float], spacing: Sequence[float], origin: Sequence[float]
) -> Vec:
    """The 8 grid-frame corners ``origin + spacing·index`` of the index box ``[lo, hi]``."""
    lo_a, hi_a = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    idx = np.array([[(hi_a if (c >> a) & 1 else lo_a)[a] for a in range(3)] for c in range(8)])
    out: Vec = np.asarray(origin, dtype=np.float64) + idx * np.asarray(spacing, dtype=np.float64)
    return out


def fit_camera(
    points: Vec,
    toward: Sequence[float] | Vec,
    up: Sequence[float] | Vec,
    *,
    zoom: float = 1.0,
    width: int = 512,
    height: int = 512,
    projection: Projection = "perspective",
    fov_y: float = 30.0,
    fill: float = _FILL,
) -> Camera:
    """A camera looking along ``−toward`` at the centre of ``points`` (grid frame, (n, 3))
    that frames them: see the module docstring for the conditions."""
    if not (math.isfinite(zoom) and zoom > 0):
        raise ValueError(f"zoom must be positive, got {zoom!r}")
    if not 0 < fill <= 1:
        raise ValueError(f"fill must be in (0, 1], got {fill!r}")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    target = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    tw = np.asarray(toward, dtype=np.float64)
    tw = tw / np.linalg.norm(tw)
    f = -tw
    r = np.cross(f, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(r) < 1e-9:
        raise ValueError("up is parallel to the view direction")
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    q = pts - target
    x, y, z = q @ r, q @ u, q @ f
    aspect = width / height
    radius = max(float(np.linalg.norm(q, axis=1).max()), 1e-6)
    extent = max(float(np.abs(y).max()), float(np.abs(x).max()) / aspect, 1e-6 * radius)
    if projection == "perspective":
        t = math.tan(math.radians(fov_y) / 2.0)
        need = np.maximum(np.abs(y) / t, np.abs(x) / (t * aspect)) / (zoom * fill) - z
        dist = max(float(need.max()), float((-z).max()) + 1e-6 * radius, 1e-6)
        scale = 1.0
    else:
        dist = 2.0 * radius + 1.0
        scale = extent / (fill * zoom)
    eye = target + dist * tw
    return Camera(
        (float(eye[0]), float(eye[1]), float(eye[2])),
        (float(target[0]), float(target[1]), float(target[2])),
        (float(u[0]), float(u[1]), float(u[2])),
        width,
        height,
        projection,
        fov_y,
        scale,
    )


def named_view(
    shape_zyx: Sequence[int],
    spacing: Sequence[float],
    origin: Sequence[float],
    direction: Sequence[Sequence[float]] | NDArray[np.float64] | None = None,
    *,
    view: str = "anterior",
    azimuth: float = 0.0,
    elevation: float = 0.0,
    zoom: float = 1.0,
    width: int = 512,
    height: int = 512,
    projection: Projection = "perspective",
    fov_y: float = 30.0,
    bounds: tuple[Sequence[int], Sequence[int]] | None = None,
    fill: float = _FILL,
) -> Camera:
    """The grid-frame camera of a named patient view (module docstring), framing the index
    box ``bounds`` (default the whole grid; :func:`opaque_bounds` for the opaque region).

    ``direction`` is ``D`` (``Volume.direction``); ``None`` takes the index axes as LPS.
    """
    nz, ny, nx = (int(s) for s in shape_zyx)
    lo, hi = bounds if bounds is not None else ((0, 0, 0), (nx - 1, ny - 1, nz - 1))
    rot = grid_rotation(direction)
    toward, up = view_direction(view, azimuth, elevation)
    return fit_camera(
        corners(lo, hi, spacing, origin),
        rot.T @ toward,
        rot.T @ up,
        zoom=zoom,
        width=width,
        height=height,
        projection=projection,
        fov_y=fov_y,
        fill=fill,
    )


_AXIS_NAMES = (("+x", "-x"), ("+y", "-y"), ("+z", "-z"))


def _letter(v: Vec, names: tuple[tuple[str, str], ...] = _LETTERS) -> str:
    """Letters of the patient direction ``v``: the dominant axis, and a second one when it
    is off by more than 22.5 degrees (e.g. ``"LA"``); with ``names`` = axis names, the
    dominant one only (``"+x"``)."""
    order = np.argsort(-np.abs(v))
    out = ""
    for k in order[: 2 if names is _LETTERS else 1]:
        if out and abs(v[k]) < math.sin(math.radians(22.5)):
            break
        out += names[k][0 if v[k] > 0 else 1]
    return out


def orientation_labels(
    camera: Camera, direction: Sequence[Sequence[float]] | NDArray[np.float64] | None
) -> dict[str, str]:
    """Patient letters at the image edges, ``{"left", "right", "top", "bottom"}``: the
    patient direction of the camera's right and up vectors (``D·r``, ``D·u``). Without an
    orientation (``direction`` None) the volume's axis names instead (``"+x"``, ``"-z"``):
    no patient side is claimed."""
    names = _LETTERS if direction is not None else _AXIS_NAMES
    rot = grid_rotation(direction)
    _, r, u = camera.basis()
    pr, pu = rot @ r, rot @ u
    return {
        "right": _letter(pr, names),
        "left": _letter(-pr, names),
        "top": _letter(pu, names),
        "bottom": _letter(-pu, names),
    }


def draw_orientation_labels(rgb: NDArray[np.uint8], labels: dict[str, str]) -> NDArray[np.uint8]:
    """``rgb`` (H, W, 3 or 4) with the letters drawn in the middle of each edge (yellow on a
    dark outline, Pillow's default font scaled to the image)."""
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(np.ascontiguousarray(rgb))
    draw = ImageDraw.Draw(img)
    h, w = rgb.shape[:2]
    size = max(10, min(w, h) // 24)
    try:
        font: ImageFont.ImageFont | ImageFont.FreeTypeFont = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: one fixed size
        font = ImageFont.load_default()
    pad = max(2, size // 3)
    spots = {
        "top": (w / 2, pad, "mt"),
        "bottom": (w / 2, h - pad, "mb"),
        "left": (pad, h / 2, "lm"),
        "right": (w - pad, h / 2, "rm"),
    }
    fill = (255, 255, 0, 255) if img.mode == "RGBA" else (255, 255, 0)
    stroke = (0, 0, 0, 255) if img.mode == "RGBA" else (0, 0, 0)
    for edge, (x, y, anchor) in spots.items():
        text = labels.get(edge, "")
        if text:
            draw.text(
                (x, y),
                text,
                fill=fill,
                font=font,
                anchor=anchor,
                stroke_width=1,
                stroke_fill=stroke,
            )
    return np.asarray(img)
