"""SR-MPVR: Shamir over GF(q) with fixed-point ray-casting (paper §5, §6.2; perfect secrecy).

Owner:       C_{v,p} = (C_v + Σ_{i=1}^{k−1} a_{v,i} p^i) mod q, a_{v,i} uniform on [0, q)
             from the CSPRNG, x_p = p (§6.2.1).
Datacenter:  C'_p = Σ_i (Σ_v C_{v,p} D_v^(d) mod q) O_i^(f) mod q (eqs. 17, 18).
Client:      C' = Σ_p λ_p C'_p mod q over any k shares, colour = ⌊C' / 10^(d+f)⌋ (§6.2.4).
             A C' above (255 + ε_max)·10^(d+f) cannot be a real colour: tampering.
             With m > k shares the Reed–Solomon structure corrects ⌊(m−k)/2⌋ wrong shares
             per value and names them (beyond the paper).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..classify import RGBAVolume
from ..field import mpvr_max_scaled_colour, shoup_precompute
from ..render import Camera, Geometry, PreparedOpacity
from ..render.shares import render_mod_q
from ..sharing import lagrange_coefficients_at_zero, shamir_robust_decode, shamir_split
from ._common import (
    check_images,
    check_ray_length,
    finish_recovery,
    opacity_consensus,
    opacity_u8,
    prepared_for,
    split_blocks,
)
from ._fastrecover import flat_views, mpvr_kernel
from ._params import SchemeParams
from ._types import Recovery, ShareImage, ShareVolume


def fixed_point(x: float, digits: int) -> int:
    """x^(digits) = round(x·10^digits) = ⌊x·10^digits + ½⌋ for x ≥ 0 (paper eqs. 7, 10)."""
    return int(np.floor(float(x) * 10**digits + 0.5))


def scaled_interpolation(corner_shares, d_weights, q: int) -> int:
    """C'_{s,p} = Σ_v C_{v,p} D_v^(d) mod q (paper eqs. 8, 17), in Python integers."""
    return sum(int(c) * int(w) for c, w in zip(corner_shares, d_weights, strict=True)) % q


def scaled_composite(sample_shares, o_f, q: int) -> int:
    """C'_p = Σ_i C'_{s_i,p} O_i^(f) mod q (paper eqs. 11, 18), in Python integers."""
    return sum(int(c) * int(o) for c, o in zip(sample_shares, o_f, strict=True)) % q


def decode_colour(c_prime: int, d: int, f: int) -> int:
    """Recovered colour ⌊C' / 10^(d+f)⌋ (paper §6.2.4)."""
    return int(c_prime) // 10 ** (d + f)


def share_volume(
    rgba: RGBAVolume,
    params: SchemeParams,
    *,
    volume_id: str = "volume",
    progress: Callable[[float], None] | None = None,
) -> list[ShareVolume]:
    """The n SR-MPVR share volumes of ``rgba`` (opacity copied into each)."""
    return split_blocks(
        rgba,
        params,
        lambda rgb: shamir_split(rgb.astype(np.int64), params.k, params.n, params.q),
        dtype=np.int64,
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
    """Datacenter p's share image C'_p of one view (refuses rays beyond Theorem 1)."""
    p = sv.params
    prep = prepared_for(sv, prepared)
    s = check_ray_length(p, Geometry(sv.shape, sv.spacing, sv.origin), step)
    c, a = render_mod_q(sv.values, prep, camera, q=p.q, d=p.d, f=p.f, step=s, tau=p.tau)
    return ShareImage(p, sv.x, c, opacity_u8(a) if with_opacity else None, sv.volume_id, view_id)


def _value_range_error(imgs: Sequence[ShareImage], q: int) -> ValueError:
    bad = [im.x for im in imgs if int(im.values.min()) < 0 or int(im.values.max()) >= q]
    return ValueError(f"share image(s) {bad} hold values outside [0, q): not SR-MPVR shares")


def recover(images: Sequence[ShareImage], *, verify: bool = True) -> Recovery:
    """Recover the image from ≥ k share images; with more than k, detect, correct and name."""
    p, imgs = check_images(images)
    xs = tuple(im.x for im in imgs)
    opacity, op_wrong, op_unres = opacity_consensus(imgs)
    limit = mpvr_max_scaled_colour(p.d, p.f)
    scale = 10 ** (p.d + p.f)
    shape = imgs[0].values.shape
    wrong: dict[int, int] = {}
    unresolved = 0
    if verify and len(imgs) > p.k:
        y = np.stack([im.values for im in imgs])  # (m, H, W, 3)
        if int(y.min()) < 0 or int(y.max()) >= p.q:
            raise _value_range_error(imgs, p.q)
        res = shamir_robust_decode(y, xs, p.k, p.q)
        value = res.values
        wrong = dict(zip(xs, (int(c) for c in res.wrong_counts), strict=True))
        unresolved = int(res.uncorrectable.sum())
        used = xs
        checked = True
        n_over = int((value > limit).sum())
        rgb = np.clip(value // scale, 0, 255).astype(np.uint8)
    else:
        use = imgs[: p.k]
        used = tuple(im.x for im in use)
        lam = np.array(lagrange_coefficients_at_zero(used, p.q), dtype=np.int64)
        pre = np.array([shoup_precompute(int(c), p.q) for c in lam], dtype=np.uint64)
        out = np.empty(int(np.prod(shape)), dtype=np.uint8)
        n_over, bad = mpvr_kernel(
            flat_views([im.values for im in use], np.int64), lam, pre, p.q, scale, limit, out
        )
        if bad:
            raise _value_range_error(use, p.q)
        rgb = out.reshape(shape)
        checked = False
    notes = [f"{n_over} value(s) above (255 + ε_max)·10^(d+f): not a real colour"] if n_over else []
    return finish_recovery(
        rgb,
        opacity,
        used,
        wrong,
        op_wrong,
        unresolved + op_unres + n_over,
        checked=checked,
        verify=verify,
        notes=notes,
    )
