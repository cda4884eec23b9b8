"""Slow pure-numpy reference renderer, used only by tests to check the kernels.

Written independently of the numba traversal (no shared helpers) from the same
specification: samples at ``t_i = i·step`` inside the ray's clipped interval,
trilinear weights, front-to-back compositing (paper eqs. 1–5), termination once
T < τ. Vectorised over rays, one loop iteration per sample index.
"""

from __future__ import annotations

import numpy as np

from .camera import Camera
from .rays import Geometry, generate_rays


def _interval(
    o: np.ndarray, d: np.ndarray, shape_zyx: tuple[int, int, int]
) -> tuple[np.ndarray, np.ndarray]:
    hi = np.array([shape_zyx[2] - 1, shape_zyx[1] - 1, shape_zyx[0] - 1], dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (0.0 - o) / d
        t2 = (hi - o) / d
    lo_t = np.where(d == 0, np.where((o < 0) | (o > hi), np.inf, -np.inf), np.minimum(t1, t2))
    hi_t = np.where(d == 0, np.where((o < 0) | (o > hi), -np.inf, np.inf), np.maximum(t1, t2))
    tn = np.maximum(lo_t.max(axis=1), 0.0)
    tf = hi_t.min(axis=1)
    return tn, tf


def reference_composite(
    colors: np.ndarray,
    alpha: np.ndarray,
    geometry: Geometry,
    camera: Camera,
    *,
    step: float | None = None,
    tau: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(C, A)`` float64 (H, W, C) and (H, W), as the kernels define them."""
    s = geometry.default_step() if step is None else float(step)
    o, d = generate_rays(camera, geometry)
    nz, ny, nx = geometry.shape
    tn, tf = _interval(o, d, geometry.shape)
    hit = tf >= tn
    i0 = np.where(hit, np.ceil(tn / s), 1).astype(np.int64)
    i1 = np.where(hit, np.floor(tf / s), 0).astype(np.int64)
    nrays = o.shape[0]
    nch = colors.shape[3]
    col = colors.astype(np.float64)
    alp = alpha.astype(np.float64)
    acc = np.zeros((nrays, nch))
    trans = np.ones(nrays)
    alive = np.ones(nrays, dtype=bool)
    nmax = int((i1 - i0).max(initial=-1)) + 1
    lim = np.array([nx - 1, ny - 1, nz - 1], dtype=np.float64)
    for k in range(max(nmax, 0)):
        i = i0 + k
        act = alive & (i <= i1)
        if not act.any():
            break
        idx = np.nonzero(act)[0]
        t = i[idx].astype(np.float64) * s
        p = o[idx] + t[:, None] * d[idx]
        p = np.clip(p, 0.0, lim)
        c0 = np.minimum(np.floor(p).astype(np.int64), (lim - 1).astype(np.int64))
        f = p - c0
        a_s = np.zeros(idx.size)
        c_s = np.zeros((idx.size, nch))
        for dz in (0, 1):
            for dy in (0, 1):
                for dx in (0, 1):
                    wx = f[:, 0] if dx else 1.0 - f[:, 0]
                    wy = f[:, 1] if dy else 1.0 - f[:, 1]
                    wz = f[:, 2] if dz else 1.0 - f[:, 2]
                    wgt = wx * wy * wz
                    zz, yy, xx = c0[:, 2] + dz, c0[:, 1] + dy, c0[:, 0] + dx
                    a_s += wgt * alp[zz, yy, xx]
                    c_s += wgt[:, None] * col[zz, yy, xx]
        a_s = np.minimum(a_s, 1.0)
        o_i = a_s * trans[idx]
        acc[idx] += o_i[:, None] * c_s
        trans[idx] = trans[idx] * (1.0 - a_s)
        alive[idx] = ~(trans[idx] < tau)
    h, w = camera.height, camera.width
    return acc.reshape(h, w, nch), (1.0 - trans).reshape(h, w)


def reference_mod_q(
    shares: np.ndarray,
    alpha: np.ndarray,
    geometry: Geometry,
    camera: Camera,
    *,
    q: int,
    d: int,
    f: int,
    step: float | None = None,
    tau: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """SR-MPVR share rendering in Python integers, one ray and one sample at a time.

    Per sample: D_v^(d) = ⌊D_v·10^d + ½⌋, O_i^(f) = ⌊O_i·10^f + ½⌋,
    C'_s = Σ_v C_v D_v^(d) mod q, C' = Σ_i C'_{s_i} O_i^(f) mod q (paper eqs. 8, 11,
    17, 18), no int64 anywhere. Returns ``(C' (H, W, C) int64, A (H, W) float64)``.
    """
    s = geometry.default_step() if step is None else float(step)
    o, dr = generate_rays(camera, geometry)
    nz, ny, nx = geometry.shape
    tn, tf = _interval(o, dr, geometry.shape)
    lim = np.array([nx - 1, ny - 1, nz - 1], dtype=np.float64)
    nch = shares.shape[3]
    out = np.zeros((o.shape[0], nch), dtype=np.int64)
    out_a = np.zeros(o.shape[0])
    sd, sf = 10**d, 10**f
    for r in range(o.shape[0]):
        if not tf[r] >= tn[r]:
            continue
        trans = 1.0
        acc = [0] * nch
        for i in range(int(np.ceil(tn[r] / s)), int(np.floor(tf[r] / s)) + 1):
            p = np.clip(o[r] + (i * s) * dr[r], 0.0, lim)
            c0 = np.minimum(np.floor(p).astype(np.int64), (lim - 1).astype(np.int64))
            fr = p - c0
            corners = []
            a_s = 0.0
            for dz in (0, 1):
                for dy in (0, 1):
                    for dx in (0, 1):
                        w = (
                            (fr[0] if dx else 1.0 - fr[0])
                            * (fr[1] if dy else 1.0 - fr[1])
                            * (fr[2] if dz else 1.0 - fr[2])
                        )
                        zz, yy, xx = c0[2] + dz, c0[1] + dy, c0[0] + dx
                        a_s += w * float(alpha[zz, yy, xx])
                        corners.append((w, zz, yy, xx))
            a_s = min(a_s, 1.0)
            if a_s <= 0.0:
                continue
            o_f = int(np.floor(a_s * trans * sf + 0.5))
            for ch in range(nch):
                cs = (
                    sum(
                        int(shares[zz, yy, xx, ch]) * int(np.floor(w * sd + 0.5))
                        for w, zz, yy, xx in corners
                    )
                    % q
                )
                acc[ch] = (acc[ch] + cs * o_f) % q
            trans *= 1.0 - a_s
            if trans < tau:
                break
        out[r] = acc
        out_a[r] = 1.0 - trans
    h, w = camera.height, camera.width
    return out.reshape(h, w, nch), out_a.reshape(h, w)
