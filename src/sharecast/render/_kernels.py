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
    empty_skip,
    interp_alpha,
    interp_channel,
    inverse,
    locate,
    ray,
    sample_range,
    weights,
)


@njit(parallel=True, cache=True)
def composite_float(
    colors: np.ndarray,
    alpha: np.ndarray,
    cmax: np.ndarray,
    cshift: int,
    bmax: np.ndarray,
    shift: int,
    cam: np.ndarray,
    nrays: int,
    step: float,
    tau: float,
    skip: bool,
    out_c: np.ndarray,
    out_a: np.ndarray,
) -> None:
    """Render every ray into ``out_c`` (N, C) float64 and ``out_a`` (N,) float64 = 1 − T."""
    nz, ny, nx = alpha.shape
    nch = colors.shape[3]
    af = alpha.reshape(-1)
    cf = colors.reshape(-1, nch)
    sy, sz = np.uint64(nx), np.uint64(nx * ny)
    inv_step = 1.0 / step
    nitems = (nrays + RAYS_PER_ITEM - 1) // RAYS_PER_ITEM
    for item in prange(nitems):
        acc = np.zeros(nch)
        for r in range(item * RAYS_PER_ITEM, min(nrays, (item + 1) * RAYS_PER_ITEM)):
            acc[:] = 0.0
            ox, oy, oz, dx, dy, dz = ray(cam, r)
            ix, iy, iz = inverse(dx), inverse(dy), inverse(dz)
            i0, i1 = sample_range(ox, oy, oz, dx, dy, dz, nx, ny, nz, step)
            trans = 1.0
            i = i0
            while i <= i1:
                x0, y0, z0, fx, fy, fz = locate(ox, oy, oz, dx, dy, dz, i * step, nx, ny, nz)
                if skip:
                    nxt = empty_skip(
                        cmax, cshift, bmax, shift, ox, oy, oz, ix, iy, iz, x0, y0, z0, i, inv_step
                    )
                    if nxt >= 0:
                        i = nxt
                        continue
                w = weights(fx, fy, fz)
                b = z0 * sz + y0 * sy + x0
                a_s = interp_alpha(af, b, sy, sz, w)
                if a_s > 1.0:
                    a_s = 1.0
                if a_s > 0.0:
                    o_i = a_s * trans
                    for ch in range(nch):
                        acc[ch] += o_i * interp_channel(cf, ch, b, sy, sz, w)
                    trans = trans * (1.0 - a_s)
                    if trans < tau:
                        break
                i += 1
            for ch in range(nch):
                out_c[r, ch] = acc[ch]
            out_a[r] = 1.0 - trans
