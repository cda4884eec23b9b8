"""Rendering: cameras, ray casting of plain and share volumes, image output.

Every renderer runs one ray traversal (the compiled engine, :mod:`sharecast.engine`;
called through ``_loop`` and ``bricked``): the same sample positions, trilinear weights,
empty-space skipping and termination, one template instance per sample arithmetic (float
compositing ``_float``, fixed-point mod q ``_fixed``, …), built at install, so the plain
render and every share render sample exactly the same points (DESIGN §1).
Public API:

Cameras and geometry:

* :class:`Camera`, :func:`look_at`, :func:`orbit` — perspective or parallel views;
* :class:`Geometry` — grid shape, spacing and origin;
* :func:`generate_rays` — the rays of a camera in voxel-index space (numpy);
* :func:`max_samples_per_ray` — an upper bound on the samples of any ray;
* :func:`resolve_step` — the sampling step (default: the smallest spacing), validated.

Rendering:

* :class:`PreparedOpacity` — the public, view-independent opacity data of a volume
  (contiguous alpha, block-maximum grids for skipping), built once per volume;
* :func:`render` → :class:`RenderedImage` — the plain renderer R(V) of an RGBA volume;
* :func:`composite` — float compositing of any channels (plain RGB or share values);
* :func:`render_float_shares` — the SR-MSSS / SR-RSS share renderer (float);
* :func:`render_mod_q` — the SR-MPVR share renderer (fixed point mod q);
* :data:`DEFAULT_TAU` — the early-termination threshold 0.5·10^−6.

View-time controls (public, identical in every renderer, no re-sharing):

* :class:`ViewOptions` — crop box, up to six :class:`ClipPlane` s, opacity scale / curve,
  per-pixel jitter (on by default), τ, preset name; ``to_dict`` / ``digest`` canonical;
* :data:`DEFAULT_OPTIONS`, :data:`INTERACTIVE_TAU` (VTK's 255/32768);
* :class:`PatientFrame`, :func:`patient_options` — crop boxes and clip planes given in
  patient space (LPS, or RAS), converted through the volume's direction into the grid-frame
  :class:`ViewOptions` (:mod:`.patient`).

Images: :func:`save_png`, :func:`over_background`, :func:`straight_rgba`.

Brick rendering (sort-last, :mod:`.bricked`): the public opacity pass, partial images of
bricks and their front-to-back compositing, bit-identical to the one loop, which itself
accumulates per brick segment (``_loop.segment_size``, default 64).

Brick pools (:mod:`.bricks`): the present bricks only, read through a brick table; a
datacenter holds SR-MPVR shares packed, three 42-bit values in two int64 words
(:mod:`.packing`, read by the ``_fixed_packed`` arithmetic: the same share image).

:mod:`.reference` holds a slow numpy renderer that tests check the kernels against.
"""

from .camera import Camera, look_at, orbit
from .image import over_background, save_png, straight_rgba
from .options import DEFAULT_OPTIONS, INTERACTIVE_TAU, ClipPlane, ViewOptions
from .patient import PatientFrame, patient_options
from .raycast import (
    DEFAULT_TAU,
    PreparedOpacity,
    RenderedImage,
    composite,
    render,
    resolve_step,
)
from .rays import Geometry, generate_rays, max_samples_per_ray
from .shares import render_float_shares, render_mod_q

__all__ = [
    "Camera",
    "ClipPlane",
    "DEFAULT_OPTIONS",
    "INTERACTIVE_TAU",
    "ViewOptions",
    "composite",
    "DEFAULT_TAU",
    "generate_rays",
    "Geometry",
    "look_at",
    "max_samples_per_ray",
    "orbit",
    "over_background",
    "PatientFrame",
    "patient_options",
    "PreparedOpacity",
    "render",
    "render_float_shares",
    "render_mod_q",
    "RenderedImage",
    "resolve_step",
    "save_png",
    "straight_rgba",
]
