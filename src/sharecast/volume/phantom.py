"""A procedural 3-D Shepp–Logan head phantom in Hounsfield-like units, with a lesion.

Geometry: the ten ellipsoids of the 3-D Shepp–Logan phantom of Kak & Slaney,
*Principles of Computerized Tomographic Imaging* (1988), Table 3.2 / p. 102, with the
published erratum (ellipsoid *i*: first axis 0.056, not 0.56), on the normalised cube
[-1, 1]^3; plus an outer "scalp" ellipsoid 0.04 beyond the skull, and a lesion.

A point ``u`` lies in ellipsoid ``(centre c, semi-axes (A, B, C), angle beta about z)``
when, with ``d = u - c``::

    x' =  d_x cos(beta) + d_y sin(beta)
    y' = -d_x sin(beta) + d_y cos(beta)
    (x'/A)^2 + (y'/B)^2 + (d_z/C)^2 <= 1

Values: Kak & Slaney *add* densities; here every ellipsoid *paints* its tissue value in
the order listed (later wins). With ``antialias=False`` each voxel holds exactly one
tissue value (piecewise constant). With ``antialias=True`` (the default) each ellipsoid
is blended in by its partial-volume coverage ``f = clip(½ − s/h, 0, 1)`` of the voxel,
with ``s ≈ (√q − 1)·2√q / |∇q|`` the signed distance to its surface and ``h`` the voxel
size, and the tissues are then blurred by a Gaussian of σ = ``PSF_SIGMA`` voxels (a
scanner's point-spread function) before the lesion is painted in (coverage-blended, not
blurred, so it keeps its values at any size). Pre-classified rendering of a phantom
with one-voxel edges shows terraces on every surface; with this partial-volume model
surfaces render smoothly. Blended values that fall into ``LESION_RANGE`` widened by
``LESION_GUARD`` HU outside the lesion are moved just outside that band, so the range
(and a transfer function's ramps into it) stays the lesion's alone:

========================  =======  ================================================
tissue                    HU       ellipsoid (Kak & Slaney letter)
========================  =======  ================================================
air                       -1000    background
scalp / skin               +40     skull axes + 0.04
skull (bone)             +1100     a
brain (white matter)       +30     b
lateral ventricles (CSF)    +8     c, d
grey matter                +42     e
nodules                +45 / +38 / +44   f / g, h / i
cyst (CSF)                 +12     j
lesion rim / core     +145 / +155  added: an enhancing lesion, inside the brain
========================  =======  ================================================

No tissue other than the lesion has a value in ``LESION_RANGE = (140, 160)`` HU, so a
transfer function can paint exactly that range.

World frame: every axis spans ``field_of_view`` mm (default 210 mm, so the head is about
200 mm long, 153 mm wide and 197 mm high); voxels tile the cube, voxel ``i`` of ``n``
has its centre at ``u_i = -1 + (2 i + 1) / n``, spacing ``field_of_view / n`` and the
phantom is centred on the world origin. The lesion centre is snapped to a voxel centre
and its semi-axes are at least 2 voxels, so it is visible at any size >= 16.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._common import xyz
from ._types import Volume
from .errors import VolumeError

AIR_HU = -1000.0
LESION_RANGE = (140.0, 160.0)
LESION_GUARD = 10.0  # HU kept free around the range outside the lesion
LESION_RIM_HU = 145.0
LESION_CORE_HU = 155.0
LESION_CENTER = (0.35, -0.35, 0.25)  # normalised (x, y, z): inside the brain, clear of the rest
LESION_AXES = (0.09, 0.08, 0.075)  # normalised semi-axes, before the 2-voxel minimum
LESION_CORE_FRACTION = 0.55  # core: normalised ellipsoid radius <= 0.55
SCALP_MARGIN = 0.04
PSF_SIGMA = 1.0  # voxels, Gaussian point-spread of the antialiased phantom

# (tissue, HU, centre (x, y, z), semi-axes (A, B, C), beta in degrees about z)
KAK_SLANEY_HU: tuple[
    tuple[str, float, tuple[float, float, float], tuple[float, float, float], float], ...
] = (
    ("skull", 1100.0, (0.0, 0.0, 0.0), (0.69, 0.92, 0.90), 0.0),
    ("brain", 30.0, (0.0, 0.0, 0.0), (0.6624, 0.874, 0.88), 0.0),
    ("ventricle_c", 8.0, (-0.22, 0.0, -0.25), (0.41, 0.16, 0.21), 108.0),
    ("ventricle_d", 8.0, (0.22, 0.0, -0.25), (0.31, 0.11, 0.22), 72.0),
    ("grey_matter_e", 42.0, (0.0, 0.35, -0.25), (0.21, 0.25, 0.5), 0.0),
    ("nodule_f", 45.0, (0.0, 0.1, -0.25), (0.046, 0.046, 0.046), 0.0),
    ("nodule_g", 38.0, (-0.08, -0.65, -0.25), (0.046, 0.023, 0.02), 0.0),
    ("nodule_h", 38.0, (0.06, -0.65, -0.25), (0.046, 0.023, 0.02), 90.0),
    ("nodule_i", 44.0, (0.06, -0.105, 0.625), (0.056, 0.04, 0.1), 90.0),
    ("cyst_j", 12.0, (0.0, 0.1, 0.625), (0.056, 0.056, 0.1), 0.0),
)
SCALP_HU = 40.0


#: The ``(z, y, x)`` slices of a box of the grid.
Box = tuple[slice, slice, slice]


def _ellipsoid_q(
    u: tuple[np.ndarray, ...],
    centre: tuple[float, ...],
    axes: tuple[float, ...],
    beta_deg: float,
    margin: float = 0.0,
    with_grad: bool = False,
) -> tuple[Box, np.ndarray, np.ndarray | None]:
    """Quadratic form ``q`` (<= 1 inside) on the bounding box of one ellipsoid.

    Returns the ``(z, y, x)`` slices of the box (grown by ``margin``), ``q`` on it, and
    ``|∇q|`` with ``with_grad`` (else None).
    """
    ux, uy, uz = u
    a, b, c = axes
    cb, sb = math.cos(math.radians(beta_deg)), math.sin(math.radians(beta_deg))
    half = (math.hypot(a * cb, b * sb) + margin, math.hypot(a * sb, b * cb) + margin, c + margin)
    sl = []
    for coords, c0, h in zip((uz, uy, ux), centre[::-1], half[::-1], strict=True):
        lo = int(np.searchsorted(coords, c0 - h, side="left"))
        hi = int(np.searchsorted(coords, c0 + h, side="right"))
        sl.append(slice(lo, hi))
    dx = ux[sl[2]] - centre[0]
    dy = uy[sl[1]] - centre[1]
    dz = uz[sl[0]] - centre[2]
    xr = dx[None, :] * cb + dy[:, None] * sb
    yr = -dx[None, :] * sb + dy[:, None] * cb
    q_xy = (xr / a) ** 2 + (yr / b) ** 2
    q = q_xy[None, :, :] + ((dz / c) ** 2)[:, None, None]
    if not with_grad:
        return (sl[0], sl[1], sl[2]), q, None
    g_xy = (xr / a**2) ** 2 + (yr / b**2) ** 2
    grad = 2.0 * np.sqrt(g_xy[None, :, :] + ((dz / c**2) ** 2)[:, None, None])
    return (sl[0], sl[1], sl[2]), q, grad


def _gaussian_blur(a: np.ndarray, sigma: float) -> np.ndarray:
    """Separable Gaussian blur (σ in voxels, ±3σ taps, edge-replicated borders), float32."""
    r = max(1, int(math.ceil(3.0 * sigma)))
    x = np.arange(-r, r + 1, dtype=np.float64)
    k = np.exp(-(x**2) / (2.0 * sigma**2))
    k = (k / k.sum()).astype(np.float32)
    out = a.astype(np.float32, copy=True)
    for ax in range(3):
        pad = [(0, 0)] * 3
        pad[ax] = (r, r)
        p = np.pad(out, pad, mode="edge")
        acc = np.zeros_like(out)
        for i, w in enumerate(k):
            sl = [slice(None)] * 3
            sl[ax] = slice(i, i + out.shape[ax])
            acc += w * p[tuple(sl)]
        out = acc
    return out


def _coverage(
    u: tuple[np.ndarray, ...],
    centre: tuple[float, ...],
    axes: tuple[float, ...],
    beta: float,
    h: float,
) -> tuple[Box, np.ndarray, np.ndarray]:
    """Box, partial-volume coverage f in [0, 1] and q of one ellipsoid (module docstring)."""
    box, q, grad = _ellipsoid_q(u, centre, axes, beta, margin=2.0 * h, with_grad=True)
    assert grad is not None
    rq = np.sqrt(q)
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.where(grad > 0, (rq - 1.0) * 2.0 * rq / grad, -np.inf)
    return box, np.clip(0.5 - dist / h, 0.0, 1.0).astype(np.float32), q


def _paint(
    out: np.ndarray,
    u: tuple[np.ndarray, ...],
    centre: tuple[float, ...],
    axes: tuple[float, ...],
    beta: float,
    value: float,
    h: float = 0.0,
) -> tuple[Box, np.ndarray]:
    """Paint ``value`` into one ellipsoid: hard (h = 0) or blended by coverage (voxel
    size h); returns its box and inside-mask (q <= 1)."""
    if h <= 0.0:
        box, q, _ = _ellipsoid_q(u, centre, axes, beta)
        inside = q <= 1.0
        out[box][inside] = value
        return box, inside
    box, f, q = _coverage(u, centre, axes, beta, h)
    sub = out[box]
    sub += f * (np.float32(value) - sub)
    return box, q <= 1.0


def shepp_logan_phantom(
    size: int | tuple[int, int, int] = 128,
    *,
    lesion: bool = True,
    field_of_view: float = 210.0,
    antialias: bool = True,
) -> Volume:
    """The 3-D Shepp–Logan head phantom in HU (see the module docstring).

    Args:
        size: ``n`` for ``n^3`` voxels, or ``(nx, ny, nz)``; each at least 16.
        lesion: add the enhancing lesion (values in ``LESION_RANGE`` only there).
        field_of_view: world size in mm of every axis (spacing = fov / n).
        antialias: blend ellipsoids by partial-volume coverage (smooth surfaces); False
            gives the piecewise-constant phantom (one tissue value per voxel).

    Returns:
        float32 :class:`Volume`, ``data[z, y, x]``, ``meta`` with ``modality="CT"``,
        ``units="HU"``, ``lesion_range``, ``lesion_center_xyz`` (mm), ``lesion_center_ijk``,
        ``lesion_semi_axes_mm``, ``lesion_voxels`` and ``tissues`` (name -> HU).
    """
    if isinstance(size, int | np.integer):
        dims: tuple[Any, ...] = (size, size, size)
    else:
        try:
            dims = tuple(size)
        except TypeError:
            dims = ()
    if len(dims) != 3 or not all(isinstance(n, int | np.integer) and n >= 16 for n in dims):
        raise VolumeError(
            f"size must be an int >= 16 or three such ints (nx, ny, nz), got {size!r}"
        )
    if not (math.isfinite(field_of_view) and field_of_view > 0):
        raise VolumeError(f"field_of_view must be a positive number of mm, got {field_of_view!r}")
    nx, ny, nz = (int(n) for n in dims)
    u = tuple(-1.0 + (2.0 * np.arange(n) + 1.0) / n for n in (nx, ny, nz))
    out = np.full((nz, ny, nx), AIR_HU, dtype=np.float32)

    h = 2.0 / (sum((nx, ny, nz)) / 3.0) if antialias else 0.0
    skull_axes = KAK_SLANEY_HU[0][3]
    _paint(out, u, (0.0, 0.0, 0.0), tuple(a + SCALP_MARGIN for a in skull_axes), 0.0, SCALP_HU, h)
    brain_mask = np.zeros(out.shape, dtype=bool)
    for name, hu, centre, axes, beta in KAK_SLANEY_HU:
        box, inside = _paint(out, u, centre, axes, beta, hu, h)
        if name == "brain":
            brain_mask[box] = inside

    half_mm = field_of_view / 2.0
    spacing = xyz(field_of_view / n for n in (nx, ny, nz))
    origin = xyz(-half_mm + s / 2.0 for s in spacing)
    tissues = {"air": AIR_HU, "scalp": SCALP_HU}
    tissues.update({name: hu for name, hu, *_ in KAK_SLANEY_HU})
    meta: dict[str, Any] = {
        "modality": "CT",
        "units": "HU",
        "phantom": "3-D Shepp-Logan (Kak & Slaney 1988), HU",
        "tissues": tissues,
        "lesion_range": LESION_RANGE,
        "lesion": lesion,
        "field_of_view_mm": float(field_of_view),
    }
    if antialias:
        out = _gaussian_blur(out, PSF_SIGMA)
    zone = np.zeros(out.shape, dtype=bool)
    if lesion:
        idx = [
            int(min(n - 1, max(0, math.floor((c + 1.0) * n / 2.0))))
            for c, n in zip(LESION_CENTER, (nx, ny, nz), strict=True)
        ]
        centre = xyz(float(ui[i]) for ui, i in zip(u, idx, strict=True))
        axes = xyz(max(a, 2.0 * 2.0 / n) for a, n in zip(LESION_AXES, (nx, ny, nz), strict=True))
        if antialias:
            core = tuple(a * LESION_CORE_FRACTION for a in axes)
            box, f_rim, q = _coverage(u, centre, axes, 0.0, h)
            sub = out[box]
            sub += f_rim * (np.float32(LESION_RIM_HU) - sub)
            cbox, f_core, _ = _coverage(u, centre, core, 0.0, h)
            csub = out[cbox]
            csub += f_core * (np.float32(LESION_CORE_HU) - csub)
            zone[box] = f_rim > 0
        else:
            box, q, _ = _ellipsoid_q(u, centre, axes, 0.0)
            in_brain = brain_mask[box]
            sub = out[box]
            sub[(q <= 1.0) & in_brain] = LESION_RIM_HU
            sub[(q <= LESION_CORE_FRACTION**2) & in_brain] = LESION_CORE_HU
            zone[box] = (q <= 1.0) & in_brain
        meta.update(
            {
                "lesion_center_xyz": tuple(float(c * half_mm) for c in centre),
                "lesion_center_ijk": tuple(idx),
                "lesion_semi_axes_mm": tuple(float(a * half_mm) for a in axes),
                "lesion_values": (LESION_RIM_HU, LESION_CORE_HU),
                "lesion_voxels": 0,
            }
        )
        tissues.update({"lesion_rim": LESION_RIM_HU, "lesion_core": LESION_CORE_HU})
    else:
        meta.update(
            {
                "lesion_center_xyz": None,
                "lesion_center_ijk": None,
                "lesion_semi_axes_mm": None,
                "lesion_voxels": 0,
            }
        )
    if antialias:  # keep LESION_RANGE the lesion's alone: move blended values outside it
        lo, hi = LESION_RANGE[0] - LESION_GUARD, LESION_RANGE[1] + LESION_GUARD
        stray = (out >= lo) & (out <= hi) & ~zone
        out[stray] = np.where(out[stray] < (lo + hi) / 2.0, lo - 1.0, hi + 1.0)
    if lesion:
        lo, hi = LESION_RANGE
        meta["lesion_voxels"] = int(np.count_nonzero((out >= lo) & (out <= hi)))
    meta["antialias"] = bool(antialias)
    return Volume(
        data=out,
        spacing=spacing,
        origin=origin,
        source=f"procedural Shepp-Logan head phantom {nx}x{ny}x{nz}"
        f"{' with lesion' if lesion else ''}",
        meta=meta,
    )
