"""SR-RSS: (3, k, n) ramp sharing, one share for R, G and B (paper §6.4; smallest, weakest).

Owner:       F'(x) = Σ_{j<t} a_j x^j + R_v x^t + G_v x^(t+1) + B_v x^(t+2) (eq. 19 is t = 1:
             a_0 + R x + G x² + B x³), shares F'(p) at p = 1..n; for (3, 4, 5) a_0 uniform on
             [0, 26010] so every share fits 16 bits (errata: 26011 can reach 65536).
Datacenter:  float compositing of the one share channel, C_p = K + R p + G p² + B p³
             (§6.4.2), sent as C_p^(g) = round(C_p·10^g) (g = 2 by default, see the errata).
Client:      solve the Vandermonde system from any k = t + 3 shares for the coefficients,
             drop the t random ones, R, G, B = ⌊coefficient / 10^g⌋ (§6.4.3). An extra share
             is checked by its residual: tampering is detected (not attributed for m = k + 1).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..classify import RGBAVolume
from ..render import Camera, PreparedOpacity
from ..render.shares import render_float_shares
from ..sharing import exact_vandermonde_inverse, ramp_split, real_consistency_check
from ._common import (
    check_images,
    finish_recovery,
    opacity_consensus,
    opacity_u8,
    prepared_for,
    split_blocks,
)
from ._fastrecover import flat_views, rational_kernel, rational_rows
from ._params import SchemeParams
from ._types import Recovery, ShareImage, ShareVolume


def share_volume(
    rgba: RGBAVolume,
    params: SchemeParams,
    *,
    volume_id: str = "volume",
    progress: Callable[[float], None] | None = None,
) -> list[ShareVolume]:
    """The n SR-RSS share volumes of ``rgba`` (one channel; uint16 when it fits)."""
    dtype = np.uint16 if params.volume_share_max <= 65535 else np.int64
    rng = (params.coef_min, params.coef_max)
    return split_blocks(
        rgba,
        params,
        lambda rgb: ramp_split(np.ascontiguousarray(rgb.T), params.t, params.n, coeff_range=rng),
        dtype=dtype,
        channels=1,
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
    """Datacenter p's share image C_p^(g) = round(C_p·10^g), int64 (H, W, 1)."""
    p = sv.params
    c, a = render_float_shares(sv.values, prepared_for(sv, prepared), camera, step=step, tau=p.tau)
    vals = np.floor(c * 10.0**p.g + 0.5).astype(np.int64)
    return ShareImage(p, sv.x, vals, opacity_u8(a) if with_opacity else None, sv.volume_id, view_id)


def recover(images: Sequence[ShareImage], *, verify: bool = True) -> Recovery:
    """Recover R, G, B from ≥ k share images; extra shares are checked by residuals."""
    p, imgs = check_images(images)
    xs = tuple(im.x for im in imgs)
    opacity, op_wrong, op_unres = opacity_consensus(imgs)
    scale = 10.0**p.g
    wrong: dict[int, int] = {}
    unresolved = 0
    if verify and len(imgs) > p.k:
        y = np.stack([im.values[..., 0].astype(np.float64) for im in imgs])
        # each value carries the rounding to g decimals (≤ 0.5) plus float compositing error
        prec = 0.5 + np.abs(y) * 1e-9
        res = real_consistency_check(y, xs, p.k, precision=prec)
        rgb = np.clip(np.floor(np.moveaxis(res.coefficients[p.t :], 0, -1) / scale), 0, 255).astype(
            np.uint8
        )
        counts = res.suspect_counts
        wrong = {x: int(c) for x, c in zip(xs, counts, strict=True) if c}
        unresolved = int(res.ambiguous.sum())
        used, checked = xs, True
    else:
        use = imgs[: p.k]
        used = tuple(im.x for im in use)
        ys = flat_views([im.values for im in use])  # int64: exact below 2^53
        nums, dens = rational_rows(exact_vandermonde_inverse(used)[p.t :])
        out = np.empty((3, ys[0].size), dtype=np.uint8)
        rational_kernel(ys, nums, dens, scale, out)
        rgb = np.ascontiguousarray(np.moveaxis(out.reshape((3,) + imgs[0].values.shape[:2]), 0, -1))
        checked = False
    unresolved += op_unres
    notes = []
    if checked and len(imgs) == p.k + 1:
        notes.append(
            "one extra share: tampering is detected but cannot be attributed"
            if wrong or op_wrong or unresolved
            else "one extra share: tampering would be detected, not attributed"
        )
    return finish_recovery(
        rgb, opacity, used, wrong, op_wrong, unresolved, checked=checked, verify=verify, notes=notes
    )
