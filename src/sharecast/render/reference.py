"""Slow pure-numpy reference renderer, used only by tests to check the kernels.

Written independently of the compiled traversal (``engine/csrc``) (no shared helpers) from the same
specification: samples at ``t_i = (i + j)·step`` inside the ray's interval clipped to
the volume box, the crop box and the clip half-spaces (j the pixel's jitter offset),
trilinear weights, the opacity adjustment A' = min(1, s·g(A_s)), front-to-back
compositing (paper eqs. 1–5), termination once T < τ
(:class:`sharecast.render.options.ViewOptions`). Vectorised over rays, one loop
iteration per sample index.
"""

from __future__ import annotations

import numpy as np

from .camera import Camera
from .options import DEFAULT_OPTIONS, ViewOptions
from .rays import Geometry, generate_rays


def jitter_offsets(width: int, height: int) -> np.ndarray:
    """j per ray (row-major), float64: MurmurHash3's fmix32 of c·0x9E3779B1 + r·0x85EBCA77
    mod 2^32, over 2^32 (:class:`~sharecast.render.options.ViewOptions`)."""
    m = np.uint64(0xFFFFFFFF)
    idx = np.arange(width * height, dtype=np.uint64)
    r = idx // np.uint64(width)
    c = idx - r * np.uint64(width)
    h = (c * np.uint64(0x9E3779B1) + r * np.uint64(0x85EBCA77)) & m
    h ^= h >> np.uint64(16)
    h = (h * np.uint64(0x85EBCA6B)) & m
    h ^= h >> np.uint64(13)
    h = (h * np.uint64(0xC2B2AE35)) & m
    h ^= h >> np.uint64(16)
    out: np.ndarray = h.astype(np.float64) / 4294967296.0
    return out


def _interval(
    o: np.ndarray, d: np.ndarray, geometry: Geometry, options: ViewOptions
) -> tuple[np.ndarray, np.ndarray]:
    box = options.index_box(geometry.shape, geometry.spacing, geometry.origin)
    lo, hi = box[0], box[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - o) / d
        t2 = (hi - o) / d
    out = (o < lo) | (o > hi)
    lo_t = np.where(d == 0, np.where(out, np.inf, -np.inf), np.minimum(t1, t2))
    hi_t = np.where(d == 0, np.where(out, -np.inf, np.inf), np.maximum(t1, t2))
    tn = np.maximum(lo_t.max(axis=1), 0.0)
    tf = hi_t.min(axis=1)
    if (lo > hi).any():
        tf = np.full_like(tf, -np.inf)
    for a0, a1, a2, b in options.index_planes(geometry.spacing, geometry.origin):
        g0 = o[:, 0] * a0 + o[:, 1] * a1 + o[:, 2] * a2 + b
        g1 = d[:, 0] * a0 + d[:, 1] * a1 + d[:, 2] * a2
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -g0 / g1
        tn = np.where(g1 > 0, np.maximum(tn, t), tn)
        tf = np.where(g1 < 0, np.minimum(tf, t), tf)
        tf = np.where((g1 == 0) & (g0 < 0), -np.inf, tf)
    return tn, tf


def _sample_indices(
    tn: np.ndarray, tf: np.ndarray, s: float, jit: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    hit = tf >= tn
    with np.errstate(invalid="ignore"):
        i0 = np.where(hit, np.ceil(tn / s - jit), 1).astype(np.int64)
        i1 = np.where(hit, np.floor(tf / s - jit), 0).astype(np.int64)
    return i0, i1


def adjusted_opacity(a: np.ndarray, options: ViewOptions) -> np.ndarray:
    """A' = min(1, s·g(A)) (A > 0 only; g piecewise linear, identity without a curve)."""
    if not options.adjusts_opacity:
        return a
    ca, cg, cs = options.curve_arrays()
    out = a.copy()
    pos = a > 0
    v = a[pos]
    if ca.size:
        k = np.searchsorted(ca[1:-1], v, side="left")
        v = np.maximum(cg[k] + (v - ca[k]) * cs[k], 0.0)
    out[pos] = np.minimum(v * options.opacity_scale, 1.0)
    return out


def reference_composite(
    colors: np.ndarray,
    alpha: np.ndarray,
    geometry: Geometry,
    camera: Camera,
    *,
    step: float | None = None,
    tau: float = 0.0,
    options: ViewOptions = DEFAULT_OPTIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(C, A)`` float64 (H, W, C) and (H, W), as the kernels define them."""
    s = geometry.default_step() if step is None else float(step)
    tau = options.resolve_tau(tau)
    o, d = generate_rays(camera, geometry)
    nz, ny, nx = geometry.shape
    tn, tf = _interval(o, d, geometry, options)
    jit = jitter_offsets(camera.width, camera.height) if options.jitter else np.zeros(o.shape[0])
    i0, i1 = _sample_indices(tn, tf, s, jit)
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
        t = (i[idx].astype(np.float64) + jit[idx]) * s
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
        a_s = adjusted_opacity(np.minimum(a_s, 1.0), options)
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
    options: ViewOptions = DEFAULT_OPTIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """SR-MPVR share rendering in Python integers, one ray and one sample at a time.

    Per sample: D_v^(d) = ⌊D_v·10^d + ½⌋, O_i^(f) = ⌊O_i·10^f + ½⌋,
    C'_s = Σ_v C_v D_v^(d) mod q, C' = Σ_i C'_{s_i} O_i^(f) mod q (paper eqs. 8, 11,
    17, 18), no int64 anywhere. Returns ``(C' (H, W, C) int64, A (H, W) float64)``.
    """
    s = geometry.default_step() if step is None else float(step)
    tau = options.resolve_tau(tau)
    o, dr = generate_rays(camera, geometry)
    nz, ny, nx = geometry.shape
    tn, tf = _interval(o, dr, geometry, options)
    jit = jitter_offsets(camera.width, camera.height) if options.jitter else np.zeros(o.shape[0])
    i0s, i1s = _sample_indices(tn, tf, s, jit)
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
        for i in range(int(i0s[r]), int(i1s[r]) + 1):
            p = np.clip(o[r] + ((i + jit[r]) * s) * dr[r], 0.0, lim)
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
            a_s = float(adjusted_opacity(np.array([min(a_s, 1.0)]), options)[0])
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
