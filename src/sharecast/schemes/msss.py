"""SR-MSSS: Shamir without the modulus, float ray-casting (paper §6.3; lossless, weaker).

Owner:       C_{v,p} = C_v + Σ_{i=1}^{k−1} a_{v,i} p^i over the integers, a_{v,i} uniform on
             [coef_min, coef_max] from the CSPRNG (paper 7.1.1: a_i > 256).
Datacenter:  ordinary float compositing of the three share channels:
             C_p = Σ_i O_i Σ_v D_v C_{v,p} = C + K α_p; sent as float32 or float64.
Client:      C = Σ_p λ_p C_p with real Lagrange coefficients at 0, colour ⌊C⌋.
             Extra shares are checked by their residuals; with m ≥ k + 2 a single wrong
             share is named and left out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..classify import RGBAVolume
from ..render import Camera, PreparedOpacity
from ..render.shares import render_float_shares
from ..sharing import exact_lagrange_coefficients, integer_split, real_consistency_check
from ._common import (
    check_images,
    finish_recovery,
    opacity_consensus,
    opacity_u8,
    prepared_for,
    split_blocks,
)
from ._fastrecover import finite_count, flat_views, rational_kernel, rational_rows
from ._params import SchemeParams
from ._types import Recovery, ShareImage, ShareVolume


def share_volume(
    rgba: RGBAVolume,
    params: SchemeParams,
    *,
    volume_id: str = "volume",
    progress: Callable[[float], None] | None = None,
) -> list[ShareVolume]:
    """The n SR-MSSS share volumes of ``rgba`` (int32 values when they fit)."""
    rng = (params.coef_min, params.coef_max)
    dtype = np.int32 if params.volume_share_max < 2**31 else np.int64
    return split_blocks(
        rgba,
        params,
        lambda rgb: integer_split(rgb, params.k, params.n, rng),
        dtype=dtype,
        channels=3,
        volume_id=volume_id,
        progress=progress,
    )


def render_share(
    sv: ShareVolume,
    camera: Camera,
    *,
    step: float | None = None,
    prepared: PreparedOpacity | None = None,
    with_opacity: bool = True,
    view_id: str = "",
) -> ShareImage:
    """Datacenter p's float share image, at the scheme's precision (float32/float64)."""
    p = sv.params
    c, a = render_float_shares(sv.values, prepared_for(sv, prepared), camera, step=step, tau=p.tau)
    vals = c.astype(np.float32) if p.precision == 32 else c
    return ShareImage(p, sv.x, vals, opacity_u8(a) if with_opacity else None, sv.volume_id, view_id)


def share_precision(values: np.ndarray, precision: int) -> np.ndarray:
    """Bound δ on a share image value's absolute error.

    float64 compositing of up to ~10^4 samples errs by far less than 10^−9 relative;
    float32 storage adds half an ulp, 2^−24 relative. Both are doubled for margin.
    """
    rel = 2.0**-23 if precision == 32 else 1e-9
    return np.abs(values.astype(np.float64)) * rel + 1e-9


def recover(images: Sequence[ShareImage], *, verify: bool = True) -> Recovery:
    """Recover from ≥ k share images; extra shares are checked (and a single wrong one
    named and excluded when m ≥ k + 2)."""
    p, imgs = check_images(images)
    xs = tuple(im.x for im in imgs)
    opacity, op_wrong, op_unres = opacity_consensus(imgs)
    shape = imgs[0].values.shape
    wrong: dict[int, int] = {}
    unresolved = 0
    if verify and len(imgs) > p.k:
        y = np.stack([im.values.astype(np.float64) for im in imgs])  # (m, H, W, 3)
        if finite_count(tuple(y.reshape(len(imgs), -1))):
            raise _not_finite(imgs)
        res = real_consistency_check(y, xs, p.k, precision=share_precision(y, p.precision))
        rgb = np.clip(np.floor(res.coefficients[0]), 0, 255).astype(np.uint8)
        counts = res.suspect_counts
        wrong = {x: int(c) for x, c in zip(xs, counts, strict=True) if c}
        unresolved = int(res.ambiguous.sum())
        used, checked = xs, True
    else:
        use = imgs[: p.k]
        used = tuple(im.x for im in use)
        ys = flat_views([im.values for im in use])
        if finite_count(ys):
            raise _not_finite(use)
        nums, dens = rational_rows([exact_lagrange_coefficients(used, 0)])
        out = np.empty((1, ys[0].size), dtype=np.uint8)
        rational_kernel(ys, nums, dens, 1.0, out)
        rgb = out.reshape(shape)
        checked = False
    return finish_recovery(
        rgb, opacity, used, wrong, op_wrong, unresolved + op_unres, checked=checked, verify=verify
    )


def _not_finite(imgs: Sequence[ShareImage]) -> ValueError:
    bad = [im.x for im in imgs if not np.isfinite(im.values).all()]
    return ValueError(f"share image(s) {bad} contain NaN or infinity")
