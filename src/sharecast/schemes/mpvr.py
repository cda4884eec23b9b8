"""SR-MPVR: Shamir over GF(q) with fixed-point ray-casting (paper §5, §6.2; perfect secrecy).

Owner:       C_{v,p} = (C_v + Σ_{i=1}^{k−1} a_{v,i} p^i) mod q, a_{v,i} uniform on [0, q)
             from the CSPRNG, x_p = p (§6.2.1).
Datacenter:  C'_p = Σ_i (Σ_v C_{v,p} D_v^(d) mod q) O_i^(f) mod q (eqs. 17, 18).
Client:      C' = Σ_p λ_p C'_p mod q over any k shares, colour = ⌊C' / 10^(d+f)⌋ (§6.2.4).
             A C' above (255 + ε_max)·10^(d+f) cannot be a real colour: tampering; a share
             image value outside [0, q) is no share of GF(q): a wrong share there (named,
             detected or corrected around, issue 22), never an error of the recovery.
             With m > k shares the Reed–Solomon structure detects m − k wrong shares per
             value, or corrects t and names them (beyond the paper); by default t is the
             coalition-safe max(0, m − 2k + 1) (:mod:`._guarantee`), more only with an
             explicit ``correct=t``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..classify import RGBAVolume
from ..field import (
    DEFAULT_D,
    DEFAULT_EPS_MAX,
    DEFAULT_F,
    choose_q,
    is_prime,
    max_samples_eq15,
    mpvr_max_scaled_colour,
    shoup_precompute,
)
from ..field._random import Randomness, system_randomness
from ..render import (
    DEFAULT_OPTIONS,
    Camera,
    Geometry,
    PreparedOpacity,
    ViewOptions,
    max_samples_per_ray,
    resolve_step,
)
from ..render.shares import render_mod_q
from ..sharing import lagrange_coefficients_at_zero, shamir_robust_decode
from ..sharing._shamir import shamir_split_with
from ..wire import Kind, ValueEncoding, ValueLayout
from ._common import (
    bound_share_image,
    check_images,
    correction_for,
    element_ids,
    finish_recovery,
    opacity_consensus,
    opacity_u8,
    outside_range,
    prepared_for,
    range_findings,
    split_blocks,
)
from ._fastrecover import flat_views, mpvr_kernel
from ._params import ParameterError, SchemeParams
from ._registry import register
from ._scheme import Scheme, _to_rgb
from ._types import Recovery, ShareImage, ShareVolume

#: the smallest prime above (255 + ε_max)·10^(d+f) for d = 4, f = 6 (DESIGN errata)
DEFAULT_Q = choose_q(DEFAULT_D, DEFAULT_F)


@dataclass(frozen=True)
class MPVRParams(SchemeParams):
    """SR-MPVR: k ≤ n, d, f (DESIGN defaults 4, 6), q prime > (255 + ε_max)·10^(d+f).

    The default q = 2560000000013 is the smallest suitable prime for d = 4, f = 6;
    :meth:`MPVR.params` chooses it for other (d, f) when q is not given (:func:`choose_q`).
    """

    scheme = "mpvr"
    wire_required = ("q", "d", "f")
    d: int = DEFAULT_D
    f: int = DEFAULT_F
    q: int = DEFAULT_Q

    def _validate(self) -> None:
        if not (1 <= self.d <= 9 and 1 <= self.f <= 12):
            raise ParameterError(f"need 1 <= d <= 9 and 1 <= f <= 12, got d={self.d}, f={self.f}")
        q, bound = self.q, mpvr_max_scaled_colour(self.d, self.f, DEFAULT_EPS_MAX)
        if q <= bound:
            raise ParameterError(
                f"q = {q} must exceed the largest reconstructed colour (255 + ε_max)·10^(d+f) "
                f"= {bound} (paper eq. 13)"
            )
        if q >= 2**62 or not is_prime(q):
            raise ParameterError(f"q = {q} must be a prime below 2^62")

    @property
    def channels(self) -> int:
        return 3

    @property
    def tau(self) -> float:
        """τ = 0.5·10^−f: every later O_i^(f) rounds to 0, so termination is exact."""
        return 0.5 * 10.0 ** (-self.f)

    @property
    def max_samples(self) -> int:
        """The most samples per ray with |ε| ≤ 1 by eq. 15 (Theorem 1)."""
        return int(max_samples_eq15(self.d, self.f))

    @property
    def volume_share_max(self) -> int:
        return self.q - 1

    @property
    def image_value_bits(self) -> int:
        """b = ⌈log2 q⌉ (42 for the default q)."""
        return (self.q - 1).bit_length()

    @property
    def image_value_max(self) -> int:
        return self.q - 1

    def describe(self) -> str:
        return f"SR-MPVR ({self.k}, {self.n}), d={self.d}, f={self.f}, q={self.q}"


def fixed_point(x: float, digits: int) -> int:
    """x^(digits) = round(x·10^digits) = ⌊x·10^digits + ½⌋ for x ≥ 0 (paper eqs. 7, 10)."""
    return int(np.floor(float(x) * 10**digits + 0.5))


def scaled_interpolation(corner_shares: Sequence[int], d_weights: Sequence[int], q: int) -> int:
    """C'_{s,p} = Σ_v C_{v,p} D_v^(d) mod q (paper eqs. 8, 17), in Python integers."""
    return sum(int(c) * int(w) for c, w in zip(corner_shares, d_weights, strict=True)) % q


def scaled_composite(sample_shares: Sequence[int], o_f: Sequence[int], q: int) -> int:
    """C'_p = Σ_i C'_{s_i,p} O_i^(f) mod q (paper eqs. 11, 18), in Python integers."""
    return sum(int(c) * int(o) for c, o in zip(sample_shares, o_f, strict=True)) % q


def decode_colour(c_prime: int, d: int, f: int) -> int:
    """Recovered colour ⌊C' / 10^(d+f)⌋ (paper §6.2.4)."""
    return int(c_prime) // int(10 ** (d + f))


def check_ray_length(params: MPVRParams, geom: Geometry, step: float | None) -> float:
    """The step, after refusing a view whose rays could exceed Theorem 1's sample count."""
    s = resolve_step(geom, step)
    cmax = params.max_samples
    c = max_samples_per_ray(geom, s)
    if c > cmax:
        raise ParameterError(
            f"rays through this volume can take up to {c} samples at step {s:g}, but "
            f"d={params.d}, f={params.f} bound the error by 1 only for c <= {cmax} "
            f"(paper eq. 15 / Theorem 1): use a larger step or a larger f"
        )
    return s


class MPVR(Scheme[MPVRParams]):
    """SR-MPVR: Shamir over GF(q), fixed-point ray-casting (perfect secrecy)."""

    name = "mpvr"
    display_name = "SR-MPVR"
    wire_code = 1
    params_type = MPVRParams
    reveals = (
        "nothing: one share value is uniform on [0, q) whatever the colour (perfect "
        "secrecy); the opacity, and so the shape, is public"
    )
    corrects = True

    def params(self, k: int | None = None, n: int | None = None, **kw: int) -> MPVRParams:
        """Defaults (3, 5), d = 4, f = 6; without q, the smallest prime for the (d, f)."""
        if "q" not in kw:
            try:
                kw["q"] = choose_q(kw.get("d", DEFAULT_D), kw.get("f", DEFAULT_F))
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"no q for d={kw.get('d')}, f={kw.get('f')}: {exc}") from None
        return super().params(k, n, **kw)

    def volume_dtype(self, params: MPVRParams) -> np.dtype[Any]:
        return np.dtype(np.int64)

    def share_volume(
        self,
        rgba: RGBAVolume,
        params: MPVRParams,
        *,
        volume_id: str = "volume",
        progress: Callable[[float], None] | None = None,
        randomness: Randomness | None = None,
    ) -> list[ShareVolume]:
        """The n SR-MPVR share volumes of ``rgba`` (opacity copied into each);
        ``randomness``: the coefficient source (default the CSPRNG; tests only: a seeded
        one)."""
        p = self.check(params)
        rand = system_randomness() if randomness is None else randomness
        return split_blocks(
            rgba,
            p,
            lambda rgb, ids: self.share_secrets(rgb, ids, p, rand),
            dtype=np.dtype(np.int64),
            channels=3,
            volume_id=volume_id,
            progress=progress,
        )

    def share_secrets(
        self, secrets: np.ndarray, ids: np.ndarray, params: MPVRParams, randomness: Randomness
    ) -> np.ndarray:
        """C_{v,p} = (C_v + Σ_i a_{v,i} p^i) mod q per channel, a_{v,i} uniform on [0, q)."""
        p = self.check(params)
        m, c = secrets.shape
        el = element_ids(ids, c)
        coeffs = randomness.uniform(p.q, el, p.k - 1)
        out = shamir_split_with(secrets.reshape(-1).astype(np.int64), coeffs, p.n, p.q)
        return out.reshape(p.n, m, c)

    def render_share(
        self,
        sv: ShareVolume,
        camera: Camera,
        *,
        step: float | None = None,
        prepared: PreparedOpacity | None = None,
        with_opacity: bool = True,
        view_id: str = "",
        options: ViewOptions = DEFAULT_OPTIONS,
    ) -> ShareImage:
        """Datacenter p's share image C'_p of one view (refuses rays beyond Theorem 1)."""
        p = self.check(sv.params)
        prep = prepared_for(sv, prepared)
        s = check_ray_length(p, Geometry(sv.shape, sv.spacing, sv.origin), step)
        c, a = render_mod_q(
            sv.values, prep, camera, q=p.q, d=p.d, f=p.f, step=s, tau=p.tau, options=options
        )
        op = opacity_u8(a) if with_opacity else None
        return bound_share_image(
            p, sv, c, op, camera=camera, step=step, options=options, view_id=view_id
        )

    def recover(
        self, images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
    ) -> Recovery:
        """Recover the image from ≥ k share images; with more than k, detect, and correct
        within the radius t (default coalition-safe, :mod:`._guarantee`) and name."""
        return recover(images, verify=verify, correct=correct)

    def add_colour_offset(self, im: ShareImage, delta: Sequence[np.ndarray]) -> np.ndarray:
        """C'_p + δ·10^(d+f) mod q per channel (a constant polynomial in each)."""
        p = self.check(im.params)
        vals = im.values.copy()
        scale = 10 ** (p.d + p.f)
        for c in range(3):
            vals[..., c] = (vals[..., c] + (delta[c].astype(np.int64) * scale) % p.q) % p.q
        return vals

    def preview(self, im: ShareImage) -> np.ndarray:
        """255·C'_p / q per channel: uniform noise wherever the ray hit anything."""
        p = self.check(im.params)
        return _to_rgb(im.values.astype(np.float64) / p.q * 255.0)

    def layout(self, kind: Kind, params: MPVRParams) -> ValueLayout:
        """Volumes and images: 3 × [0, q) at b = ⌈log2 q⌉ bits."""
        return ValueLayout(
            3,
            ValueEncoding.UINT,
            bit_width=params.image_value_bits,
            max_value=params.q - 1,
            what="q - 1",
            parsed=params,
        )


def fixed_point_values(
    rgb: np.ndarray,
    prepared: PreparedOpacity,
    camera: Camera,
    params: MPVRParams,
    *,
    step: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """C' = Σ_i O_i^(f) Σ_v D_v^(d) C_v mod q (eqs. 17, 18) of the unshared colours.

    The datacenters' arithmetic is linear mod q, so Σ_p λ_p C'_p over any k honest share
    images equals this C' of the colour volume ``rgb`` (nz, ny, nx, 3) itself.  Returns
    ``(C' int64 (H, W, 3), accumulated opacity float (H, W))``.
    """
    p = params
    return render_mod_q(
        np.ascontiguousarray(rgb, dtype=np.int64),
        prepared,
        camera,
        q=p.q,
        d=p.d,
        f=p.f,
        step=step,
        tau=p.tau,
    )


def decode_fixed_point(c_prime: np.ndarray, params: MPVRParams) -> tuple[np.ndarray, int]:
    """colour = ⌊C' / 10^(d+f)⌋ clamped to 0..255, and the number of values above
    (255 + ε_max)·10^(d+f) (paper eq. 13: no real colour lies there)."""
    p = params
    over = int((c_prime > mpvr_max_scaled_colour(p.d, p.f)).sum())
    out = np.clip(c_prime // int(10 ** (p.d + p.f)), 0, 255).astype(np.uint8)
    return out, over


def fixed_point_render(
    rgb: np.ndarray,
    prepared: PreparedOpacity,
    camera: Camera,
    params: MPVRParams,
    *,
    step: float | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """What any k honest SR-MPVR share images recover, computed from the colours themselves.

    :func:`fixed_point_values` decoded by :func:`decode_fixed_point`.  Returns ``(rgb uint8,
    opacity uint8, values above (255 + ε_max)·10^(d+f))`` (the quality sweeps use it to
    measure (d, f) without sharing).
    """
    c, a = fixed_point_values(rgb, prepared, camera, params, step=step)
    out, over = decode_fixed_point(c, params)
    return out, opacity_u8(a), over


def recover(
    images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
) -> Recovery:
    """Recover the image from ≥ k share images; with more than k, detect, correct within
    the radius t (``correct``; default the coalition-safe max(0, m − 2k + 1)) and name."""
    p0, imgs = check_images(images)
    p = SCHEME.check(p0)
    xs = tuple(im.x for im in imgs)
    t, assumed = correction_for(len(imgs), p.k, correct, verify)
    opacity, op_wrong, op_unres = opacity_consensus(imgs, t, p.k)
    corrected_values = 0
    limit = mpvr_max_scaled_colour(p.d, p.f)
    scale = 10 ** (p.d + p.f)
    shape = imgs[0].values.shape
    wrong: dict[int, int] = {}
    unresolved = 0
    range_notes: list[str] = []
    if verify and len(imgs) > p.k:
        y = np.stack([im.values for im in imgs])  # (m, H, W, 3)
        invalid = outside_range(y, [p.q - 1] * len(imgs))
        _, range_notes = range_findings(xs, invalid, f"[0, q − 1 = {p.q - 1}]")
        res = shamir_robust_decode(
            y, xs, p.k, p.q, correct=t, invalid=invalid if range_notes else None
        )
        value = res.values
        corrected_values = int(res.corrected.sum())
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
        if bad:  # values outside [0, q): that datacenter is inconsistent, not a crash
            y = np.stack([im.values for im in use])
            invalid = outside_range(y, [p.q - 1] * len(use))
            wrong, range_notes = range_findings(used, invalid, f"[0, q − 1 = {p.q - 1}]")
            unresolved = int(invalid.any(axis=0).sum())
            n_over, _ = mpvr_kernel(
                flat_views(list(np.where(invalid, 0, y)), np.int64),
                lam,
                pre,
                p.q,
                scale,
                limit,
                out,
            )
        rgb = out.reshape(shape)
        checked = False
    notes = [f"{n_over} value(s) above (255 + ε_max)·10^(d+f): not a real colour"] if n_over else []
    remarks = range_notes + ([f"{n_over} not a real colour"] if n_over else [])
    if op_unres:
        remarks.append(f"{op_unres} opacity pixel(s) disagree")
    return finish_recovery(
        rgb,
        opacity,
        used,
        wrong,
        op_wrong,
        unresolved + op_unres + n_over,
        checked=checked,
        verify=verify,
        k=p.k,
        t=t,
        assumed=assumed,
        corrected_values=corrected_values,
        notes=notes,
        remarks=remarks,
    )


SCHEME = register(MPVR())
