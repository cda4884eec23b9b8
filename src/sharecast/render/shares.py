"""Datacenter-side share renderers (the post ray-projection step on a share volume).

Both run the plain renderer's ray loop (:mod:`sharecast.render._loop`) with their own
sample arithmetic, so sample positions, trilinear weights and opacities are bit-identical
to R(V):

* :func:`render_float_shares` — float compositing of share channels (SR-MSSS: 3,
  SR-RSS: 1); the colour of a share pixel is C_p = Σ_i O_i Σ_v D_v C_{v,p}.
* :func:`render_mod_q` — SR-MPVR fixed point mod q (paper eqs. 8, 11, 17, 18).
* :func:`render_raysum_mod_q` / :func:`ray_sum` — the ``xray`` scheme's ray sum of shares
  mod q (:mod:`._xray`) and its plain float reference (:mod:`._raysum`): no opacity, every
  sample of the ray's interval in the box.
"""

from __future__ import annotations

import numpy as np

from ..field import FLOAT_REDUCE_LIMIT, mpvr_fast_path_ok
from . import _fixed, _fixed_packed, _raysum, _xray
from ._loop import cast_rays
from ._skip import block_grid_shape
from ._traverse import OpacityGrids
from .camera import Camera
from .options import DEFAULT_OPTIONS, ViewOptions
from .packing import PackedShares, packable
from .raycast import DEFAULT_TAU, PreparedOpacity, composite, resolve_step
from .rays import Geometry, max_samples_per_ray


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

    ``shares`` may be a packed pool (:class:`~.packing.PackedShares`, q ≤ 2^42): it is
    read through :mod:`._fixed_packed` and gives the same share image.
    """
    packed = isinstance(shares, PackedShares)
    if packed and not packable(q, 3):
        raise ValueError(f"a packed pool holds values below 2^42, q = {q} is larger")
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
        _fixed_packed if packed else _fixed,
        params,
        np.asarray(shares) if packed else shares,
        prepared.grids,
        prepared.geometry,
        camera,
        step=s,
        tau=t,
        skip=True,
        options=options,
    )


def _no_opacity(shape: tuple[int, int, int]) -> OpacityGrids:
    """Grids for a loop that reads no opacity (``COMPOSITES = False``): the dense layout
    of an opacity that is never read (``np.zeros`` pages that are never read are never
    touched), block-maximum grids of the right shape that say "may hold opacity"
    everywhere (so nothing is skipped) and no distance grid. The engine checks every
    grid against the volume, so even unread grids are well formed."""
    alpha = np.zeros(shape, dtype=np.uint8)
    g = PreparedOpacity.build(alpha[:2, :2, :2], Geometry((2, 2, 2)), dist_shift=None).grids
    nz, ny, nx = shape
    u = np.uint64
    fine = np.ones(block_grid_shape(shape, 3), dtype=np.float32)
    coarse = np.ones(block_grid_shape(shape, 5), dtype=np.float32)
    return g._replace(
        alpha=alpha.reshape(-1), sy=u(nx), sz=u(nx * ny), bvol=u(nx * ny * nz),
        nz=int(nz), ny=int(ny), nx=int(nx), coarse=coarse, coarse_shift=5, fine=fine, fine_shift=3,
    )  # fmt: skip


def raysum_overflow_free(q: int, f: int, step: float, samples: int) -> bool:
    """Whether :func:`render_raysum_mod_q`'s int64 arithmetic is proven exact: 2^11 < q <
    2^52, (q − 1)(Δ·10^f + 4) < 2^63 and c·(q − 1) < 2^63 (see :mod:`._xray`)."""
    wsum = int(np.floor(step * 10**f)) + 5
    return 2**11 < q < FLOAT_REDUCE_LIMIT and (q - 1) * wsum < 2**63 and samples * q < 2**63


def render_raysum_mod_q(
    shares: np.ndarray,
    geometry: Geometry,
    camera: Camera,
    *,
    q: int,
    f: int,
    step: float | None = None,
) -> np.ndarray:
    """X-ray share image S'_p = Σ_i Σ_v round(D_v·Δ·10^f)·s_{v,p} mod q, int64 (H, W, C).

    Refuses (ValueError) a (q, f, step) whose int64 arithmetic is not proven exact.
    """
    if shares.dtype != np.int64:
        raise ValueError(f"ray-sum shares must be int64 values in [0, q), got {shares.dtype}")
    s = resolve_step(geometry, step)
    if not raysum_overflow_free(q, f, s, max_samples_per_ray(geometry, s)):
        raise ValueError(f"q = {q}, f = {f}, step {s:g}: the int64 ray sum could overflow")
    params = _xray.XRayParams(int(q), 1.0 / q, float(s * 10**f))
    acc, _ = cast_rays(
        _xray, params, shares, _no_opacity(geometry.shape), geometry, camera,
        step=s, tau=0.0, skip=False,
    )  # fmt: skip
    out: np.ndarray = acc % np.int64(q)
    return out


def ray_sum(
    values: np.ndarray, geometry: Geometry, camera: Camera, *, step: float | None = None
) -> np.ndarray:
    """Plain float ray sum S = Σ_i Δ·Σ_v D_v μ_v, float64 (H, W, C) (``values`` (nz, ny,
    nx, C) of any numeric dtype; Δ and S in world units × μ's unit)."""
    s = resolve_step(geometry, step)
    acc, _ = cast_rays(
        _raysum, _raysum.RaySumParams(float(s)), values, _no_opacity(geometry.shape),
        geometry, camera, step=s, tau=0.0, skip=False,
    )  # fmt: skip
    return acc
