"""SR-RSS: (3, k, n) ramp sharing, one share for R, G and B (paper §6.4; smallest, weakest).

Owner:       F'(x) = Σ_{j<t} a_j x^j + R_v x^t + G_v x^(t+1) + B_v x^(t+2) (eq. 19 is t = 1:
             a_0 + R x + G x² + B x³), shares F'(p) at p = 1..n; for (3, 4, 5) a_0 uniform on
             [0, 26010] so every share fits 16 bits (errata: 26011 can reach 65536).
Datacenter:  float compositing of the one share channel, C_p = K + R p + G p² + B p³
             (§6.4.2), sent as C_p^(g) = round(C_p·10^g) (g = 2 by default, see the errata).
Client:      solve the Vandermonde system from any k = t + 3 shares for the coefficients,
             drop the t random ones, R, G, B = ⌊coefficient / 10^g⌋ (§6.4.3). Extra shares
             are checked by their residuals.  The shares are values of one polynomial with
             k = t + 3 coefficients, so the counting of :mod:`._guarantee` holds with this
             k: m − k wrong shares detected, t corrected within max(0, m − 2k + 1) by
             default.  (3, 4, 5): m − k = 1 — one wrong share is detected, never named,
             and two colluders (any coalition of r − k + 1 = 2 < k − 1 = 3) can forge a
             consistent image: the result says so.
             Share image values must lie in [0, round(F_x·10^g)] per share number x
             (:func:`share_image_bound`): outside, a wrong share.  Within it, shares agree
             to 0.5 (the rounding to g decimals): one datacenter can move its share by a few
             10^−g unseen, which moves R, G, B by up to B per value (measured on the
             test volume of ``tests/test_forgery_regression.py``, 18², (3, 4, 5): a move of
             3·10^−g at x = 1 stays "verified" and flips 25 of 972 colour values); the
             guarantee counts the values within B of a level boundary
             (:func:`._common.tolerance_caveat`) — on honest (3, 4, 5) images about 11 % of
             the values, B ≤ 0.45 level, so a verified SR-RSS colour is exact only outside
             them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..classify import RGBAVolume
from ..field._random import Randomness, system_randomness
from ..render import DEFAULT_OPTIONS, Camera, PreparedOpacity, ViewOptions
from ..render.shares import render_float_shares
from ..sharing import (
    exact_vandermonde_inverse,
    ramp_default_coeff_range,
    ramp_share_bound,
    real_consistency_check,
)
from ..sharing._ramp import ramp_split_with
from ..wire import BadParameter, Kind, ValueEncoding, ValueLayout
from ._common import (
    bound_share_image,
    check_images,
    correction_for,
    finish_recovery,
    opacity_consensus,
    opacity_u8,
    outside_range,
    prepared_for,
    range_findings,
    split_blocks,
    tolerance_caveat,
)
from ._fastrecover import flat_views, rational_kernel, rational_rows
from ._params import ParameterError, SchemeParams
from ._registry import register
from ._scheme import Scheme
from ._types import Recovery, ShareImage, ShareVolume

#: SR-RSS share-image decimals (errata: g = 1 can exceed an error of 1).
DEFAULT_RSS_G = 2
#: a_0 range of (3, 4, 5): every share fits 16 bits (26010 + 255·(5 + 25 + 125) = 65535).
DEFAULT_RSS_COEF_MAX = 26010


@dataclass(frozen=True)
class RSSParams(SchemeParams):
    """SR-RSS: k = t + 3 shares needed (t random coefficients, (3, 4, 5): t = 1), n ≥ k,
    a_j in [coef_min, coef_max] (default [0, 26010] for (3, 4, 5): 16-bit shares; other
    (k, n) from :meth:`RSS.params` get the largest range that fits 16 bits), share images
    rounded to g decimals (default g = 2, see errata)."""

    scheme = "rss"
    coef_min: int = 0
    coef_max: int = DEFAULT_RSS_COEF_MAX
    g: int = DEFAULT_RSS_G

    def _validate(self) -> None:
        if self.k < 4:
            raise ParameterError(
                f"SR-RSS shares R, G, B in one polynomial with t >= 1 random coefficients: "
                f"k = t + 3 >= 4, got k={self.k}"
            )
        lo, hi = self.coef_min, self.coef_max
        if not (0 <= lo <= hi):
            raise ParameterError(f"coefficient range must be 0 <= min <= max, got {lo}..{hi}")
        if not (0 <= self.g <= 6):
            raise ParameterError(f"SR-RSS g must be in 0..6, got {self.g}")
        if self.volume_share_max * 10**self.g >= 2**53:
            raise ParameterError("shares times 10^g must stay below 2^53 (exact float64)")

    @property
    def t(self) -> int:
        """Number of random coefficients (k − 3)."""
        return self.k - 3

    @property
    def channels(self) -> int:
        return 1

    @property
    def volume_share_max(self) -> int:
        """max_x F(x) over x ≤ n (65535 for the (3, 4, 5) default)."""
        return int(ramp_share_bound(self.t, 3, self.n, self.coef_max))

    @property
    def image_value_bits(self) -> int:
        """bitlen(share max · 10^g) (23 at g = 2)."""
        return self.image_value_max.bit_length()

    @property
    def image_value_max(self) -> int:
        return self.volume_share_max * int(10**self.g)

    def to_wire(self) -> dict[str, int]:
        """coef_min, coef_max, g and the derived share_max (which readers check)."""
        return {**self.own_fields(), "share_max": self.volume_share_max}

    @classmethod
    def from_wire(cls, k: int, n: int, block: Mapping[str, object]) -> RSSParams:
        p = super().from_wire(k, n, block)
        smax = block.get("share_max", p.volume_share_max)
        if smax != p.volume_share_max:
            raise BadParameter(
                f"rss parameters: share_max {smax!r} is not the bound {p.volume_share_max} "
                f"of coefficients up to {p.coef_max} at n = {n}"
            )
        return p

    def describe(self) -> str:
        return (
            f"SR-RSS (3, {self.k}, {self.n}), a_j in [{self.coef_min}, {self.coef_max}], g={self.g}"
        )


class RSS(Scheme[RSSParams]):
    """SR-RSS: (3, k, n) ramp sharing of R, G, B in one share (smallest, weakest)."""

    name = "rss"
    display_name = "SR-RSS"
    wire_code = 3
    params_type = RSSParams
    reveals = (
        "part of the colour: one share is K + R·x + G·x² + B·x³ with K uniform on a bounded "
        "range, so about a bit of it per share, and two shares much more; the opacity is public"
    )
    default_k = 4

    def params(self, k: int | None = None, n: int | None = None, **kw: int) -> RSSParams:
        """Defaults (3, 4, 5); without coef_max, the largest a_max keeping 16-bit shares."""
        k = self.default_k if k is None else k
        n = self.default_n if n is None else n
        if "coef_max" not in kw and isinstance(k, int) and isinstance(n, int) and 4 <= k <= n:
            try:
                kw["coef_max"] = ramp_default_coeff_range(k - 3, 3, n)[1]
            except ValueError as exc:
                raise ParameterError(str(exc)) from None
        return RSSParams(k, n, **kw)

    def layout(self, kind: Kind, params: RSSParams) -> ValueLayout:
        """Volumes 1 × [0, share_max] (16 bits for (3, 4, 5)); images 1 × round(C_p·10^g)
        in [0, share_max·10^g] at its bit length (23 bits at g = 2)."""
        vol = kind is Kind.VOLUME
        return ValueLayout(
            1,
            ValueEncoding.UINT,
            bit_width=None if vol else params.image_value_bits,
            max_value=params.volume_share_max if vol else params.image_value_max,
            what="share_max" if vol else "share_max * 10^g",
            parsed=params,
        )

    def volume_dtype(self, params: RSSParams) -> np.dtype[Any]:
        """uint16 when every share fits, else int64."""
        return np.dtype(np.uint16 if params.volume_share_max <= 65535 else np.int64)

    def share_volume(
        self,
        rgba: RGBAVolume,
        params: RSSParams,
        *,
        volume_id: str = "volume",
        progress: Callable[[float], None] | None = None,
        randomness: Randomness | None = None,
    ) -> list[ShareVolume]:
        """The n SR-RSS share volumes of ``rgba`` (one channel; uint16 when it fits);
        ``randomness`` as SR-MPVR's."""
        p = self.check(params)
        rand = system_randomness() if randomness is None else randomness
        return split_blocks(
            rgba,
            p,
            lambda rgb, ids: self.share_secrets(rgb, ids, p, rand),
            dtype=self.volume_dtype(p),
            channels=1,
            volume_id=volume_id,
            progress=progress,
        )

    def share_secrets(
        self, secrets: np.ndarray, ids: np.ndarray, params: RSSParams, randomness: Randomness
    ) -> np.ndarray:
        """F'(p) = Σ_i r_i p^i + R p^t + G p^(t+1) + B p^(t+2), r_i uniform on
        [coef_min, coef_max] (one polynomial per voxel)."""
        p = self.check(params)
        m = secrets.shape[0]
        span = p.coef_max - p.coef_min + 1
        coeffs = randomness.uniform(span, np.asarray(ids, dtype=np.int64), p.t)
        coeffs += np.int64(p.coef_min)
        out = ramp_split_with(np.ascontiguousarray(secrets.T), coeffs, p.n)
        return out.reshape(p.n, m, 1).astype(self.volume_dtype(p), copy=False)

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
        """Datacenter p's share image C_p^(g) = round(C_p·10^g), int64 (H, W, 1)."""
        p = self.check(sv.params)
        prep = prepared_for(sv, prepared)
        c, a = render_float_shares(sv.values, prep, camera, step=step, tau=p.tau, options=options)
        vals = np.floor(c * 10.0**p.g + 0.5).astype(np.int64)
        op = opacity_u8(a) if with_opacity else None
        return bound_share_image(
            p, sv, vals, op, camera=camera, step=step, options=options, view_id=view_id
        )

    def recover(
        self, images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
    ) -> Recovery:
        """Recover R, G, B from ≥ k share images; extra shares are checked by residuals
        (correction radius as SR-MPVR's, with k = t + 3)."""
        return recover(images, verify=verify, correct=correct)

    def add_colour_offset(self, im: ShareImage, delta: Sequence[np.ndarray]) -> np.ndarray:
        """C_p^(g) + 10^g·(δ_R x^t + δ_G x^(t+1) + δ_B x^(t+2)), kept in the share range."""
        p = self.check(im.params)
        x, t = im.x, p.t
        d = [np.asarray(v, dtype=np.int64) for v in delta]
        add = 10**p.g * (d[0] * x**t + d[1] * x ** (t + 1) + d[2] * x ** (t + 2))
        vals = im.values.copy()
        vals[..., 0] = np.clip(vals[..., 0] + add, 0, p.image_value_max)
        return vals


def share_image_bound(params: RSSParams, x: int) -> int:
    """The largest value an honest SR-RSS share image at share number x can hold:
    ⌊F_x·10^g·(1 + 10^−9) + ½⌋ with F_x = a_max·Σ_{j<t} x^j + 255·(x^t + x^(t+1) + x^(t+2)).

    C_x = Σ_i O_i Σ_v D_v F'_v(x) with F'_v(x) in [0, F_x] (a_j ≥ 0, colours in [0, 255]),
    D_v ≥ 0 summing to 1 and Σ_i O_i ≤ 1, so 0 ≤ C_x ≤ F_x up to the float compositing
    error (10^−9 relative, as in the residual precision); the datacenter sends
    round(C_x·10^g).  The wire bounds every image by the largest x = n only."""
    p = params
    f = ramp_share_bound(p.t, 3, int(x), p.coef_max) * 10**p.g
    return int(np.floor(f * (1 + 1e-9) + 0.5))


def recover(
    images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
) -> Recovery:
    """Recover R, G, B from ≥ k share images; extra shares are checked by residuals and
    corrected within the radius t (``correct``; default the coalition-safe
    max(0, m − 2k + 1), k = t + 3)."""
    p0, imgs = check_images(images)
    p = SCHEME.check(p0)
    xs = tuple(im.x for im in imgs)
    t, assumed = correction_for(len(imgs), p.k, correct, verify)
    opacity, op_wrong, op_unres = opacity_consensus(imgs, t, p.k)
    corrected_values = 0
    scale = 10.0**p.g
    wrong: dict[int, int] = {}
    unresolved = 0
    range_notes: list[str] = []
    caveat = ""
    if verify and len(imgs) > p.k:
        y = np.stack([im.values[..., 0].astype(np.float64) for im in imgs])
        invalid = outside_range(y, [share_image_bound(p, x) for x in xs])
        found, range_notes = range_findings(xs, invalid, RANGE_WORDS)
        if found:
            y = np.where(invalid, 0.0, y)
        # each value carries the rounding to g decimals (≤ 0.5) plus float compositing error
        prec = 0.5 + np.abs(y) * 1e-9
        res = real_consistency_check(
            y, xs, p.k, precision=prec, correct=t, invalid=invalid if found else None
        )
        corrected_values = int(res.corrected.sum())
        rgb = np.clip(np.floor(np.moveaxis(res.coefficients[p.t :], 0, -1) / scale), 0, 255).astype(
            np.uint8
        )
        mask = invalid if res.wrong_mask is None else res.wrong_mask | invalid
        counts = mask.reshape(len(xs), -1).sum(axis=1)
        wrong = {x: int(c) for x, c in zip(xs, counts, strict=True) if c}
        unresolved = int(res.ambiguous.sum())
        caveat = tolerance_caveat(res, (p.t, p.t + 1, p.t + 2), scale)
        used, checked = xs, True
    else:
        use = imgs[: p.k]
        used = tuple(im.x for im in use)
        y = np.stack([im.values[..., 0] for im in use])
        invalid = outside_range(y, [share_image_bound(p, x) for x in used])
        wrong, range_notes = range_findings(used, invalid, RANGE_WORDS)
        if wrong:  # that datacenter is inconsistent, not a crash
            unresolved = int(invalid.any(axis=0).sum())
            use = [
                dataclasses.replace(im, values=np.where(iv, 0, im.values[..., 0])[..., None])
                for im, iv in zip(use, invalid, strict=True)
            ]
        ys = flat_views([im.values for im in use])  # int64: exact below 2^53
        nums, dens = rational_rows(exact_vandermonde_inverse(used)[p.t :])
        out = np.empty((3, ys[0].size), dtype=np.uint8)
        rational_kernel(ys, nums, dens, scale, out)
        rgb = np.ascontiguousarray(np.moveaxis(out.reshape((3,) + imgs[0].values.shape[:2]), 0, -1))
        checked = False
    unresolved += op_unres
    notes: list[str] = []
    if checked and len(imgs) == p.k + 1:
        notes.append(
            "one extra share: tampering is detected but cannot be attributed"
            if wrong or op_wrong or unresolved
            else "one extra share: tampering would be detected, not attributed"
        )
    return finish_recovery(
        rgb,
        opacity,
        used,
        wrong,
        op_wrong,
        unresolved,
        checked=checked,
        verify=verify,
        k=p.k,
        t=t,
        assumed=assumed,
        corrected_values=corrected_values,
        notes=notes,
        remarks=range_notes + ([f"{op_unres} opacity pixel(s) disagree"] if op_unres else []),
        caveat=caveat,
    )


#: the range of an SR-RSS share image value, in words (:func:`share_image_bound`)
RANGE_WORDS = "[0, the largest honest share-image value round(F_x·10^g)]"


SCHEME = register(RSS())
