"""The viewer's camera state: orbit, pan, zoom, roll, named views, fit to the opaque region.

The state is a target point ``t``, an orthonormal frame (forward ``f``, up ``u``; right
``r = f × u``), a distance ``d`` (perspective) and a half height ``h`` (parallel). The eye is
``t − d·f``; :meth:`ViewState.camera` gives the :class:`~sharecast.render.Camera` at any
image size, so the fast (reduced) and verify (full) frames of one state show the same view.

Orbit is a turntable about the volume's up axis (horizontal drag) and the camera's right axis
(vertical drag), as in 3D Slicer's default interaction; roll turns about ``f``. Rotations use
Rodrigues' formula ``R(k, θ)v = v cos θ + (k × v) sin θ + k (k·v)(1 − cos θ)``.

Named views follow the patient frame of the volume (``space``: ``"LPS"`` for DICOM, ``"RAS"``
for NIfTI; +z superior, or −z with ``up = "-z"``): *anterior* looks at the patient's face
(eye on the anterior side), *superior* from above, and so on; superior/inferior views keep
anterior at the top of the screen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..render import Camera, orbit

#: patient direction -> unit vector in the world frame, per patient space
_PATIENT = {
    "LPS": {"L": (1, 0, 0), "R": (-1, 0, 0), "P": (0, 1, 0), "A": (0, -1, 0), "S": (0, 0, 1),
            "I": (0, 0, -1)},
    "RAS": {"R": (1, 0, 0), "L": (-1, 0, 0), "A": (0, 1, 0), "P": (0, -1, 0), "S": (0, 0, 1),
            "I": (0, 0, -1)},
}  # fmt: skip
#: view name -> (side the eye is on, screen-up direction)
NAMED_VIEWS = {
    "anterior": ("A", "S"),
    "posterior": ("P", "S"),
    "left": ("L", "S"),
    "right": ("R", "S"),
    "superior": ("S", "A"),
    "inferior": ("I", "A"),
}
SPACES = tuple(_PATIENT)


def _t3(v: Any) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        raise ValueError("zero vector")
    out: np.ndarray = v / n
    return out


def rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation of ``v`` about the unit ``axis`` by ``angle`` radians."""
    c, s = math.cos(angle), math.sin(angle)
    out: np.ndarray = v * c + np.cross(axis, v) * s + axis * float(np.dot(axis, v)) * (1.0 - c)
    return out


@dataclass(frozen=True)
class ViewState:
    """A view independent of the image size (see the module docstring)."""

    target: tuple[float, float, float]
    forward: tuple[float, float, float]
    up: tuple[float, float, float]
    distance: float
    half_height: float
    projection: str = "perspective"
    fov_y: float = 30.0

    @classmethod
    def from_camera(cls, cam: Camera, *, half_height: float | None = None) -> ViewState:
        f, _, u = cam.basis()
        d = float(np.linalg.norm(np.subtract(cam.target, cam.eye)))
        h = cam.parallel_scale if cam.projection == "parallel" else half_height
        if h is None:
            h = d * math.tan(math.radians(cam.fov_y) / 2.0)
        return cls(
            _t3(cam.target),
            _t3(f),
            _t3(u),
            d,
            float(h),
            cam.projection,
            cam.fov_y,
        )

    def _vec(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        f = np.asarray(self.forward, dtype=np.float64)
        u = np.asarray(self.up, dtype=np.float64)
        return np.asarray(self.target, dtype=np.float64), f, u, np.cross(f, u)

    def camera(self, width: int, height: int) -> Camera:
        """The camera of this view at ``width`` × ``height`` pixels."""
        t, f, u, _ = self._vec()
        eye = t - self.distance * f
        return Camera(
            _t3(eye),
            self.target,
            self.up,
            width,
            height,
            "parallel" if self.projection == "parallel" else "perspective",
            self.fov_y,
            max(self.half_height, 1e-6),
        )

    def _frame(self, f: np.ndarray, u: np.ndarray, **kw: float | str) -> ViewState:
        f = _unit(f)
        u = _unit(u - f * float(np.dot(u, f)))
        return replace(self, forward=_t3(f), up=_t3(u), **kw)  # type: ignore[arg-type]

    def orbit(self, d_azimuth: float, d_elevation: float, world_up: np.ndarray) -> ViewState:
        """Turntable: ``d_azimuth`` degrees about ``world_up``, ``d_elevation`` about right."""
        t, f, u, r = self._vec()
        a = math.radians(d_azimuth)
        f, u, r = rotate(f, world_up, a), rotate(u, world_up, a), rotate(r, world_up, a)
        e = math.radians(d_elevation)
        f2, u2 = rotate(f, r, -e), rotate(u, r, -e)
        return self._frame(f2, u2)

    def roll(self, degrees: float) -> ViewState:
        """Turn the image ``degrees`` clockwise about the view direction."""
        _, f, u, _ = self._vec()
        return self._frame(f, rotate(u, f, math.radians(degrees)))

    def pan(self, dx: float, dy: float) -> ViewState:
        """Move the object on screen by (dx, dy) image half heights (x right, y up)."""
        t, _, u, r = self._vec()
        t = t - (dx * r + dy * u) * self.half_height
        return replace(self, target=_t3(t))

    def zoom(self, factor: float) -> ViewState:
        """Magnify by ``factor`` (> 1 closer): perspective distance and parallel height / factor."""
        if not (math.isfinite(factor) and factor > 0):
            raise ValueError(f"zoom factor must be positive, got {factor!r}")
        return replace(self, distance=self.distance / factor, half_height=self.half_height / factor)

    def fit(self, opacity: np.ndarray, *, margin: float = 0.9) -> ViewState:
        """Centre and fill the view with the opaque pixels of ``opacity`` (H, W), this view's
        own image (the opacity is public). Pixel (r, c) sits at image-plane coordinates
        ``u = (2 (c + .5) / W − 1)·W/H``, ``v = 1 − 2 (r + .5) / H`` (see render.camera)."""
        rows, cols = np.nonzero(np.asarray(opacity) > 0)
        if rows.size == 0:
            return self
        h, w = opacity.shape
        aspect = w / h
        u0, u1 = (
            (2 * (cols.min() + 0.0) / w - 1) * aspect,
            (2 * (cols.max() + 1.0) / w - 1) * aspect,
        )
        v0, v1 = 1 - 2 * (rows.max() + 1.0) / h, 1 - 2 * (rows.min() + 0.0) / h
        moved = self.pan(-(u0 + u1) / 2, -(v0 + v1) / 2)
        extent = max((u1 - u0) / 2 / aspect, (v1 - v0) / 2, 1e-3)
        return moved.zoom(margin / extent)


def initial_view(
    shape: tuple[int, int, int],
    spacing: tuple[float, float, float],
    origin: tuple[float, float, float],
    *,
    azimuth: float = 30.0,
    elevation: float = 15.0,
    up: str = "+z",
    projection: str = "perspective",
) -> ViewState:
    """The orbit view of :func:`sharecast.render.orbit` (whole volume in view)."""
    cam = orbit(
        shape,
        spacing,
        origin,
        azimuth=azimuth,
        elevation=elevation,
        up=up,
        projection="parallel" if projection == "parallel" else "perspective",
    )
    return ViewState.from_camera(cam)


def named_view(base: ViewState, name: str, space: str = "LPS", up: str = "+z") -> ViewState:
    """``base`` turned to the named view (``anterior`` … ``inferior``) about its target.

    ``up = "-z"`` (a stack whose slices run from the top of the head down, shown with
    ``--up=-z``) makes −z superior: the named views then agree with what is shown upwards.
    """
    if name not in NAMED_VIEWS:
        raise ValueError(f"view must be one of {', '.join(NAMED_VIEWS)}, got {name!r}")
    if space not in _PATIENT:
        raise ValueError(f"space must be one of {', '.join(_PATIENT)}, got {space!r}")
    side, top = NAMED_VIEWS[name]
    p = dict(_PATIENT[space])
    if up == "-z":
        p["S"], p["I"] = p["I"], p["S"]
    f = -np.asarray(p[side], dtype=np.float64)  # the eye is on ``side``, looking across
    u = np.asarray(p[top], dtype=np.float64)
    return base._frame(f, u)
