"""Datacenter-side share renderers (the post ray-projection step on a share volume).

Both run the plain renderer's ray loop (:mod:`sharecast.render._loop`) with their own
sample arithmetic, so sample positions, trilinear weights and opacities are bit-identical
to R(V):

* :func:`render_float_shares` — float compositing of share channels (SR-MSSS: 3,
  SR-RSS: 1); the colour of a share pixel is C_p = Σ_i O_i Σ_v D_v C_{v,p}.
* :func:`render_mod_q` — SR-MPVR fixed point mod q (paper eqs. 8, 11, 17, 18).
"""

from __future__ import annotations

import numpy as np

from ..field import FLOAT_REDUCE_LIMIT, mpvr_fast_path_ok
from . import _fixed
from ._loop import cast_rays
from .camera import Camera
from .options import DEFAULT_OPTIONS, ViewOptions
from .raycast import DEFAULT_TAU, PreparedOpacity, composite, resolve_step


def render_float_shares(
    shares: np.ndarray,
    prepared: PreparedOpacity,
    camera: Camera,
    *,
    step: float | None = None,
    tau: float = DEFAULT_TAU,
    options: ViewOptions = DEFAULT_OPTIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Float share image ``(C_p (H, W, C) float64, A (H, W) float64)``."""
    return composite(shares, prepared, camera, step=step, tau=tau, skip=True, options=options)


def render_mod_q(
    shares: np.ndarray,
    prepared: PreparedOpacity,
    camera: Camera,
    *,
    q: int,
    d: int,
    f: int,
    step: float | None = None,
    tau: float | None = None,
    options: ViewOptions = DEFAULT_OPTIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """SR-MPVR share image ``(C'_p (H, W, C) int64 in [0, q), A (H, W) float64)``.

    ``tau`` defaults to 0.5·10^−f, where termination is exact (every later O_i^(f)
    rounds to 0); ``options.tau`` overrides it. A larger τ (e.g. VTK's 255/32768 for
    interactive frames) is decided from the same float transmittance as the plain
    renderer, so both stop at the same sample and the recovered image equals the plain
    render at the same τ within Theorem 1's error. The int64 fast path is used only when
    :func:`sharecast.field.mpvr_fast_path_ok` proves it cannot overflow; otherwise
    every product is reduced by the checked ``mulmod``.
    """
    if shares.dtype != np.int64:
        raise ValueError(f"SR-MPVR shares must be int64 values in [0, q), got {shares.dtype}")
    if not (1 <= d <= 9 and 1 <= f <= 12):
        raise ValueError(f"need 1 <= d <= 9 and 1 <= f <= 12, got d={d}, f={f}")
    t = options.resolve_tau(0.5 * 10.0 ** (-f) if tau is None else float(tau))
    if not (np.isfinite(t) and 0.0 <= t < 1.0):
        raise ValueError(f"tau must be in [0, 1), got {t!r}")
    s = resolve_step(prepared.geometry, step)
    # the fast path: int64 products proven not to overflow, and a q in the range of the
    # division-free reduction (``sharecast.field.reduce_float``: 2^11 < q < 2^52)
    wide = not mpvr_fast_path_ok(q, d, f) or not (2**11 < q < FLOAT_REDUCE_LIMIT)
    params = _fixed.FixedParams.of(q, d, f, wide=wide)
    return cast_rays(
        _fixed,
        params,
        shares,
        prepared.grids,
        prepared.geometry,
        camera,
        step=s,
        tau=t,
        skip=True,
        options=options,
    )
