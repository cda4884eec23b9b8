"""Ray generation in voxel-index space, shared by every renderer.

The sample positions are a deterministic function of (camera, volume geometry,
step), so the plain renderer and every datacenter sample exactly the same points
(DESIGN §1). Rays are built here once, in float64 numpy, and handed to the kernels
as plain arrays.

A ray is ``p(t) = o + t·d`` in voxel-index coordinates ``(i_x, i_y, i_z)`` with
``o = (eye − origin) / spacing`` and ``d = dir_world / spacing`` (``dir_world`` a
unit vector), so the parameter ``t`` is a distance in world units and the
samples ``t_i = i·step`` (integer i, inside the clipped interval) are a fixed
world step apart whatever the spacing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .camera import Camera


@dataclass(frozen=True)
class Geometry:
    """Grid geometry: ``shape`` (nz, ny, nx), ``spacing`` and ``origin`` in x, y, z order."""

    shape: tuple[int, int, int]
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        shape = tuple(int(s) for s in self.shape)
        if len(shape) != 3 or min(shape) < 2:
            raise ValueError(f"every grid axis needs at least 2 voxels, got shape {self.shape}")
        object.__setattr__(self, "shape", shape)
        sp = tuple(float(s) for s in self.spacing)
        if len(sp) != 3 or not all(np.isfinite(s) and s > 0 for s in sp):
            raise ValueError(f"spacing must be three positive numbers, got {self.spacing}")
        object.__setattr__(self, "spacing", sp)
        object.__setattr__(self, "origin", tuple(float(o) for o in self.origin))

    @classmethod
    def of(cls, vol: Any) -> Geometry:
        """Geometry of anything with ``shape``/``alpha``, ``spacing`` and ``origin`` (a
        :class:`~sharecast.volume.Volume`, an RGBA or a share volume)."""
        shape = vol.alpha.shape if hasattr(vol, "alpha") else vol.shape
        return cls(tuple(shape[:3]), tuple(vol.spacing), tuple(vol.origin))

    @property
    def diagonal(self) -> float:
        """World length of the box diagonal between first and last voxel centres."""
        nz, ny, nx = self.shape
        ext = np.array([(nx - 1), (ny - 1), (nz - 1)]) * np.asarray(self.spacing)
        return float(np.linalg.norm(ext))

    def default_step(self) -> float:
        """The default sampling step: the smallest spacing (one sample per voxel)."""
        return float(min(self.spacing))


def generate_rays(camera: Camera, geom: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Ray origins and directions in voxel-index space, each float64 ``(H·W, 3)``.

    Row-major pixel order: ray ``r·W + c`` goes through pixel (row r, column c),
    row 0 at the top (see :mod:`sharecast.render.camera` for the formulas).
    """
    w, h = camera.width, camera.height
    f, r, u = camera.basis()
    aspect = w / h
    cu = ((2.0 * (np.arange(w, dtype=np.float64) + 0.5) / w) - 1.0) * aspect
    cv = 1.0 - 2.0 * (np.arange(h, dtype=np.float64) + 0.5) / h
    uu, vv = np.meshgrid(cu, cv)  # (h, w)
    uu = uu.reshape(-1, 1)
    vv = vv.reshape(-1, 1)
    eye = np.asarray(camera.eye, dtype=np.float64)
    if camera.projection == "perspective":
        tanh = np.tan(np.radians(camera.fov_y) / 2.0)
        d = f[None, :] + tanh * (uu * r[None, :] + vv * u[None, :])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        o = np.broadcast_to(eye, d.shape).copy()
    else:
        s = camera.parallel_scale
        o = eye[None, :] + s * (uu * r[None, :] + vv * u[None, :])
        d = np.broadcast_to(f, o.shape).copy()
    sp = np.asarray(geom.spacing, dtype=np.float64)
    org = np.asarray(geom.origin, dtype=np.float64)
    return np.ascontiguousarray((o - org) / sp), np.ascontiguousarray(d / sp)


class RayCamera(NamedTuple):
    """The camera and grid geometry as the kernels read them (world units; vectors are
    float64 arrays of 3, x, y, z): rays are built per pixel inside the parallel kernels
    (:func:`sharecast.render._traverse.ray_at`) with the formulas of :func:`generate_rays`."""

    eye: np.ndarray
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    origin: np.ndarray
    spacing: np.ndarray
    tan_half_fov: float
    aspect: float
    parallel_scale: float
    parallel: bool
    width: int
    height: int

    @classmethod
    def of(cls, camera: Camera, geom: Geometry) -> RayCamera:
        """The kernel form of ``camera`` looking at a grid of geometry ``geom``."""
        f, r, u = camera.basis()

        def vec(v: object) -> np.ndarray:
            return np.ascontiguousarray(v, dtype=np.float64)

        return cls(
            eye=vec(camera.eye),
            forward=vec(f),
            right=vec(r),
            up=vec(u),
            origin=vec(geom.origin),
            spacing=vec(geom.spacing),
            tan_half_fov=float(np.tan(np.radians(camera.fov_y) / 2.0)),
            aspect=camera.width / camera.height,
            parallel_scale=float(camera.parallel_scale),
            parallel=camera.projection == "parallel",
            width=int(camera.width),
            height=int(camera.height),
        )


def max_samples_per_ray(geom: Geometry, step: float) -> int:
    """An upper bound on the samples any ray takes: ⌊diagonal / step⌋ + 1.

    A ray's clipped segment is no longer than the box diagonal, and samples sit at
    integer multiples of ``step`` inside it.
    """
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step must be a positive number, got {step!r}")
    return int(np.floor(geom.diagonal / step)) + 1
