"""Float compositing kernel: the plain renderer and the SR-MSSS / SR-RSS share renderers.

Front to back over the samples s_1, s_2, … of a ray (DESIGN §1; the paper's eq. 5
indexes back to front, it is the same sum):

    O_i = A_{s_i} · T_i,   T_{i+1} = T_i · (1 − A_{s_i}),   T_1 = 1,
    C   = Σ_i O_i · C_{s_i},   C_s = Σ_v D_v C_v   (paper eqs. 1, 3, 5),
    A   = Σ_i O_i = 1 − T.

``colors`` may hold any number of channels of any numeric dtype: uint8 RGB for the
plain renderer, share values for SR-MSSS (3 channels) and SR-RSS (1 channel). Colour
is linear in the voxel values, which is what makes the schemes work.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._traverse import (
    RAYS_PER_ITEM,
    cell,
    interp_alpha,
    interp_channel,
    sample_range,
    skip_to,
    weights,
)


@njit(parallel=True, cache=True)
def composite_float(
    colors: np.ndarray,
    alpha: np.ndarray,
    bmax: np.ndarray,
    shift: int,
    ro: np.ndarray,
    rd: np.ndarray,
    step: float,
    tau: float,
    skip: bool,
    out_c: np.ndarray,
    out_a: np.ndarray,
) -> None:
    """Render every ray into ``out_c`` (N, C) float64 and ``out_a`` (N,) float64 = 1 − T."""
    nz, ny, nx = alpha.shape
    nch = colors.shape[3]
    nrays = ro.shape[0]
    nitems = (nrays + RAYS_PER_ITEM - 1) // RAYS_PER_ITEM
    for item in prange(nitems):
        acc = np.zeros(nch)
        for r in range(item * RAYS_PER_ITEM, min(nrays, (item + 1) * RAYS_PER_ITEM)):
            acc[:] = 0.0
            ox, oy, oz = ro[r, 0], ro[r, 1], ro[r, 2]
            dx, dy, dz = rd[r, 0], rd[r, 1], rd[r, 2]
            i0, i1 = sample_range(ox, oy, oz, dx, dy, dz, nx, ny, nz, step)
            trans = 1.0
            i = i0
            while i <= i1:
                t = i * step
                x0, fx = cell(ox, dx, t, nx)
                y0, fy = cell(oy, dy, t, ny)
                z0, fz = cell(oz, dz, t, nz)
                if skip and bmax[z0 >> shift, y0 >> shift, x0 >> shift] <= 0.0:
                    i = skip_to(ox, oy, oz, dx, dy, dz, x0, y0, z0, shift, i, step)
                    continue
                w = weights(fx, fy, fz)
                a_s = interp_alpha(alpha, x0, y0, z0, w)
                if a_s > 1.0:
                    a_s = 1.0
                if a_s > 0.0:
                    o_i = a_s * trans
                    for ch in range(nch):
                        acc[ch] += o_i * interp_channel(colors, ch, x0, y0, z0, w)
                    trans = trans * (1.0 - a_s)
                    if trans < tau:
                        break
                i += 1
            for ch in range(nch):
                out_c[r, ch] = acc[ch]
            out_a[r] = 1.0 - trans
