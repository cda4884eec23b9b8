"""Gradient estimation and normals (DESIGN §1 step 2; paper section 4.1, "gradient estimation").

Central differences **in world units**, spacing aware::

    ∂f/∂x [k, j, i] = (f[k, j, i+1] − f[k, j, i−1]) / (2·dx)      interior voxels
    ∂f/∂x [k, j, 0] = (f[k, j, 1] − f[k, j, 0]) / dx                first voxel (one-sided)
    ∂f/∂x [k, j, n−1] = (f[k, j, n−1] − f[k, j, n−2]) / dx          last voxel (one-sided)

and likewise along y (dy) and z (dz); an axis with a single voxel has derivative 0. This is
``numpy.gradient(f, dz, dy, dx, edge_order=1)``, computed in float32 without float64 temporaries.

Layout (used everywhere in this package): the arrays are indexed ``[z, y, x]`` like
``Volume.data``, and a vector field has its components **last, in x, y, z order**:
``g[k, j, i] = (∂f/∂x, ∂f/∂y, ∂f/∂z)`` — the world frame of ``Volume.spacing``.

The shading normal is the *negative* normalised gradient, ``N = −∇f / |∇f|`` (VTK's
convention): it points from high values to low values, i.e. out of bone into soft tissue or
air, so a surface lit from outside has ``N·L > 0``. Where ``|∇f| ≤ eps`` there is no surface
and the normal is the zero vector.
"""

from __future__ import annotations

import numpy as np

from ..volume import Volume
from ._errors import ClassifyError

__all__ = ["gradient", "gradient_magnitude", "normals", "gradient_block"]

#: Relative threshold below which a gradient counts as zero (times the field's scale).
REL_EPS = 1e-6


def _axis_slice(axis: int, start: int | None, stop: int | None) -> tuple[slice, ...]:
    return tuple(slice(start, stop) if a == axis else slice(None) for a in range(3))


def _diff_along(src: np.ndarray, axis: int, h: float, out: np.ndarray) -> None:
    """Write the central/one-sided difference of ``src`` along ``axis`` (step ``h``) into ``out``.

    ``out`` is a float32 array (possibly a strided view) of ``src``'s shape.
    """
    n = src.shape[axis]
    if n == 1:
        out[...] = 0.0
        return
    s = _axis_slice
    h32 = np.float32(h)
    if n > 2:
        mid = out[s(axis, 1, n - 1)]
        np.subtract(src[s(axis, 2, None)], src[s(axis, None, n - 2)], out=mid, dtype=np.float32)
        np.divide(mid, np.float32(2.0) * h32, out=mid)
    for dst, hi, lo in (
        (s(axis, 0, 1), s(axis, 1, 2), s(axis, 0, 1)),
        (s(axis, n - 1, n), s(axis, n - 1, n), s(axis, n - 2, n - 1)),
    ):
        edge = out[dst]
        np.subtract(src[hi], src[lo], out=edge, dtype=np.float32)
        np.divide(edge, h32, out=edge)


def _as_data_spacing(
    volume: Volume | np.ndarray, spacing: tuple[float, float, float] | None
) -> tuple[np.ndarray, tuple[float, float, float]]:
    if isinstance(volume, Volume):
        if spacing is not None:
            raise ClassifyError("give spacing only with a bare array; a Volume carries its own")
        return volume.data, volume.spacing
    data = np.asarray(volume)
    if data.ndim != 3:
        raise ClassifyError(f"expected a 3-D array indexed [z, y, x], got shape {data.shape}")
    sp = (1.0, 1.0, 1.0) if spacing is None else tuple(float(s) for s in spacing)
    if len(sp) != 3 or not all(np.isfinite(v) and v > 0 for v in sp):
        raise ClassifyError(
            f"spacing must be three positive finite numbers (dx, dy, dz): {spacing}"
        )
    return data, sp


def gradient_block(
    data: np.ndarray, spacing: tuple[float, float, float], z0: int, z1: int
) -> np.ndarray:
    """Gradient of the z-slab ``data[z0:z1]`` of the whole volume ``data``.

    The slab's z derivative uses the neighbouring planes ``z0 − 1`` and ``z1`` where they
    exist, so slabs computed one by one equal :func:`gradient` of the whole volume.

    Returns:
        float32 array ``(z1 − z0, ny, nx, 3)``, components ``(∂f/∂x, ∂f/∂y, ∂f/∂z)``.
    """
    nz, ny, nx = data.shape
    if not 0 <= z0 < z1 <= nz:
        raise ClassifyError(f"slab [{z0}, {z1}) outside 0..{nz}")
    dx, dy, dz = spacing
    out = np.empty((z1 - z0, ny, nx, 3), dtype=np.float32)
    slab = data[z0:z1]
    _diff_along(slab, 2, dx, out[..., 0])
    _diff_along(slab, 1, dy, out[..., 1])
    lo, hi = max(z0 - 1, 0), min(z1 + 1, nz)
    tmp = np.empty((hi - lo, ny, nx), dtype=np.float32)
    _diff_along(data[lo:hi], 0, dz, tmp)
    out[..., 2] = tmp[z0 - lo : z1 - lo]
    return out


def gradient(
    volume: Volume | np.ndarray, spacing: tuple[float, float, float] | None = None
) -> np.ndarray:
    """Gradient ∇f by central differences in world units (one-sided at the borders).

    Args:
        volume: a :class:`~sharecast.volume.Volume`, or a bare 3-D array ``[z, y, x]``
            together with ``spacing``.
        spacing: ``(dx, dy, dz)`` for a bare array (default 1, 1, 1).

    Returns:
        float32 array ``(nz, ny, nx, 3)``; ``g[k, j, i] = (∂f/∂x, ∂f/∂y, ∂f/∂z)`` in data
        units per world unit.
    """
    data, sp = _as_data_spacing(volume, spacing)
    return gradient_block(data, sp, 0, data.shape[0])


def gradient_magnitude(grad: np.ndarray) -> np.ndarray:
    """``|∇f| = sqrt(gx² + gy² + gz²)`` of a gradient field ``(..., 3)``, as float32."""
    g = np.asarray(grad)
    if g.shape[-1:] != (3,):
        raise ClassifyError(f"gradient must have its 3 components last, got shape {g.shape}")
    g = g.astype(np.float32, copy=False)
    mag: np.ndarray = np.sqrt(np.einsum("...i,...i->...", g, g))
    return mag


def normals(grad: np.ndarray, *, eps: float | None = None) -> np.ndarray:
    """Unit shading normals ``N = −∇f / |∇f|``; the zero vector where ``|∇f| ≤ eps``.

    Args:
        grad: gradient field ``(..., 3)`` (components x, y, z), e.g. from :func:`gradient`.
        eps: threshold on ``|∇f|``; default ``1e-6 · max |∇f|`` (0 for an all-zero field).

    Returns:
        float32 array of ``grad``'s shape.
    """
    g = np.asarray(grad).astype(np.float32, copy=False)
    mag = gradient_magnitude(g)
    if eps is None:
        eps = REL_EPS * float(mag.max()) if mag.size else 0.0
    if eps < 0:
        raise ClassifyError(f"eps must be >= 0, got {eps}")
    surface = mag > eps
    inv = np.zeros_like(mag)
    np.divide(np.float32(-1.0), mag, out=inv, where=surface)
    n: np.ndarray = g * inv[..., None]
    return n
