"""Cameras: perspective and parallel projection, look-at, and an orbit helper.

World frame: the volume frame of :class:`sharecast.volume.Volume` (x, y, z in world
units). The image has ``width`` columns and ``height`` rows, **row 0 at the top**.

For pixel (row r, column c) the normalised image-plane coordinates are

    u = (2 (c + 0.5) / W − 1) · aspect,   v = 1 − 2 (r + 0.5) / H,   aspect = W / H,

so rays pass through pixel centres. A perspective ray starts at the eye with
direction ``normalize(forward + tan(fov_y/2)·(u·right + v·up))``; a parallel ray
starts at ``eye + parallel_scale·(u·right + v·up)`` with direction ``forward``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

Projection = Literal["perspective", "parallel"]


def _vec3(v: ArrayLike, name: str) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be three finite numbers, got {v!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class Camera:
    """A pinhole (perspective) or orthographic (parallel) camera.

    Attributes:
        eye: camera position in world units.
        target: the point looked at.
        up: approximate up direction (re-orthogonalised against the view direction).
        width, height: image size in pixels.
        projection: ``"perspective"`` or ``"parallel"``.
        fov_y: vertical field of view in degrees (perspective).
        parallel_scale: half the image height in world units (parallel).
    """

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    width: int = 512
    height: int = 512
    projection: Projection = "perspective"
    fov_y: float = 30.0
    parallel_scale: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "eye", _vec3(self.eye, "eye"))
        object.__setattr__(self, "target", _vec3(self.target, "target"))
        object.__setattr__(self, "up", _vec3(self.up, "up"))
        if self.projection not in ("perspective", "parallel"):
            raise ValueError(
                f"projection must be 'perspective' or 'parallel', got {self.projection!r}"
            )
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        if not (math.isfinite(self.fov_y) and 0.1 <= self.fov_y <= 170.0):
            raise ValueError(f"fov_y must be in [0.1, 170] degrees, got {self.fov_y!r}")
        if not (math.isfinite(self.parallel_scale) and self.parallel_scale > 0):
            raise ValueError(f"parallel_scale must be positive, got {self.parallel_scale!r}")
        f = np.subtract(self.target, self.eye)
        if np.linalg.norm(f) < 1e-12:
            raise ValueError("eye and target coincide: the view direction is undefined")
        if np.linalg.norm(np.cross(f, self.up)) < 1e-9 * np.linalg.norm(f) * np.linalg.norm(
            self.up
        ):
            raise ValueError("up is parallel to the view direction (or zero): choose another up")

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Orthonormal ``(forward, right, up)`` of the camera, float64."""
        f = np.subtract(self.target, self.eye).astype(np.float64)
        f /= np.linalg.norm(f)
        r = np.cross(f, np.asarray(self.up, dtype=np.float64))
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        return f, r, u

    def with_size(self, width: int, height: int) -> Camera:
        """The same view at another image size."""
        return Camera(
            self.eye,
            self.target,
            self.up,
            width,
            height,
            self.projection,
            self.fov_y,
            self.parallel_scale,
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (used on the wire and in manifests)."""
        return {
            "eye": list(self.eye),
            "target": list(self.target),
            "up": list(self.up),
            "width": self.width,
            "height": self.height,
            "projection": self.projection,
            "fov_y": self.fov_y,
            "parallel_scale": self.parallel_scale,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Camera:
        """Inverse of :meth:`to_dict`; validates every field."""
        return cls(
            eye=d["eye"],
            target=d["target"],
            up=d.get("up", (0.0, 0.0, 1.0)),
            width=d.get("width", 512),
            height=d.get("height", 512),
            projection=d.get("projection", "perspective"),
            fov_y=float(d.get("fov_y", 30.0)),
            parallel_scale=float(d.get("parallel_scale", 1.0)),
        )


def look_at(
    eye: ArrayLike,
    target: ArrayLike,
    up: ArrayLike = (0.0, 0.0, 1.0),
    *,
    width: int = 512,
    height: int = 512,
    projection: Projection = "perspective",
    fov_y: float = 30.0,
    parallel_scale: float = 1.0,
) -> Camera:
    """A camera at ``eye`` looking at ``target``."""
    return Camera(
        _vec3(eye, "eye"),
        _vec3(target, "target"),
        _vec3(up, "up"),
        width,
        height,
        projection,
        fov_y,
        parallel_scale,
    )


_AXES = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


def orbit_frame(up: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right-handed frame ``(a, b, u)`` of an orbit: ``u`` the up axis, ``b`` the axis
    azimuth 0 looks along (+y, or +z when up is ±y), ``a = b × u``."""
    if up not in _AXES:
        raise ValueError(f"up must be one of {', '.join(_AXES)}, got {up!r}")
    u = np.array(_AXES[up])
    b = np.array((0.0, 0.0, 1.0)) if up in ("+y", "-y") else np.array((0.0, 1.0, 0.0))
    return np.cross(b, u), b, u


def orbit(
    shape_zyx: tuple[int, int, int],
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    *,
    azimuth: float = 0.0,
    elevation: float = 0.0,
    zoom: float = 1.0,
    width: int = 512,
    height: int = 512,
    projection: Projection = "perspective",
    fov_y: float = 30.0,
    up: str = "+z",
) -> Camera:
    """A camera orbiting the volume centre; the whole volume fits the view at ``zoom = 1``.

    With the frame ``(a, b, u)`` of :func:`orbit_frame` (for the default ``up = "+z"``:
    a = +x, b = +y, u = +z), the direction from the centre to the eye for azimuth φ
    and elevation θ (degrees) is ``cos θ (sin φ·a − cos φ·b) + sin θ·u``: azimuth 0
    looks along +b, elevation 90 looks down −u. ``up`` is the volume axis shown
    upwards (``"-z"`` for stacks whose slices run from the top of the head down),
    falling back to ``b`` when looking along it. The bounding sphere of the volume box
    (radius ρ) fits the vertical view: distance ρ / sin(fov/2) / zoom; for parallel
    projection the half height is ρ / zoom.
    """
    if not (math.isfinite(zoom) and zoom > 0):
        raise ValueError(f"zoom must be positive, got {zoom!r}")
    for name, v in (("azimuth", azimuth), ("elevation", elevation)):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v!r}")
    fa, fb, fu = orbit_frame(up)
    nz, ny, nx = shape_zyx
    ext = np.array([(nx - 1) * spacing[0], (ny - 1) * spacing[1], (nz - 1) * spacing[2]])
    centre = np.asarray(origin, dtype=np.float64) + ext / 2.0
    radius = max(float(np.linalg.norm(ext)) / 2.0, 1e-6)
    az, el = math.radians(azimuth), math.radians(elevation)
    dvec = math.cos(el) * (math.sin(az) * fa - math.cos(az) * fb) + math.sin(el) * fu
    upv = fu if abs(math.cos(el)) > 1e-6 else fb
    if projection == "perspective":
        dist = radius / math.sin(math.radians(fov_y) / 2.0) / zoom
        scale = 1.0
    else:
        dist = 2.0 * radius + 1.0
        scale = radius / zoom
    eye = centre + dist * dvec
    return Camera(tuple(eye), tuple(centre), tuple(upv), width, height, projection, fov_y, scale)
