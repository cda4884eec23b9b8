"""Rendering: cameras, the shared ray traversal, numba kernels, image output.

* :func:`render` — the plain renderer R(V) of an :class:`~sharecast.classify.RGBAVolume`.
* :func:`composite` — float compositing of any channels (plain RGB or share values).
* :mod:`.reference` — a slow numpy renderer used by tests only.
"""

from .camera import Camera, look_at, orbit
from .image import over_background, save_png, straight_rgba
from .raycast import (
    DEFAULT_TAU,
    PreparedOpacity,
    RenderedImage,
    composite,
    render,
    resolve_step,
    to_rgb8,
)
from .rays import Geometry, generate_rays, max_samples_per_ray

__all__ = [
    "Camera",
    "look_at",
    "orbit",
    "Geometry",
    "generate_rays",
    "max_samples_per_ray",
    "DEFAULT_TAU",
    "PreparedOpacity",
    "RenderedImage",
    "composite",
    "render",
    "resolve_step",
    "to_rgb8",
    "save_png",
    "over_background",
    "straight_rgba",
]
