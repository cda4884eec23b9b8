"""SR-MSSS: Shamir without the modulus, float ray-casting (paper §6.3; lossless, weaker).

Owner:       C_{v,p} = C_v + Σ_{i=1}^{k−1} a_{v,i} p^i over the integers, a_{v,i} uniform on
             [coef_min, coef_max] from the CSPRNG (paper 7.1.1: a_i > 256).
Datacenter:  ordinary float compositing of the three share channels:
             C_p = Σ_i O_i Σ_v D_v C_{v,p} = C + K α_p; sent as float32 or float64.
Client:      C = Σ_p λ_p C_p with real Lagrange coefficients at 0, colour ⌊C + ε⌋.
             Extra shares are checked by their residuals (m − k wrong ones detected);
             wrong shares are corrected around and named within the radius t, by default
             the coalition-safe max(0, m − 2k + 1) (:mod:`._guarantee`).

Exactness (what "lossless" means). The recovered C differs from the plain renderer's by
float rounding only (measured ≤ 5·10^−10 on the shared data, float64 share images). Both
floor ⌊C + ε⌋ with ε = 2^−10 (:data:`sharecast.render.raycast.FLOOR_EPSILON`): colours that
are integers in exact arithmetic — a fully opaque region of one colour, C = Σ_v D_v C_v
with Σ D_v = 1, the chest-CT case of 1 level at 2 pixels — are then floored alike, which a
plain ⌊C⌋ did not (8 % of such values flipped). The guarantee: the recovered colour equals
the plain render's wherever the plain C is not within the recovery error (≈ 10^−9) of
n − 2^−10 for an integer n — no natural cluster of colours lies there; measured: 0
mismatches in every k-subset and the all-n recovery of every data set in
``../shared/data`` (``benchmarks/msss_exactness.py``). Not a proof for every volume: float
compositing in a different summation order cannot give one (only exact integer arithmetic
in both renderers could).

What a "verified" SR-MSSS image guarantees (issue 22).  Every share image value must lie
in [0, S_x + δ] (:func:`share_image_bound`); anything else — negative, too large, NaN,
±inf, the finite 1.7·10^308 whose prediction overflowed the old check — is a wrong share
there, never compared.  Inside the range, agreement is within the share precision δ
(:func:`share_precision`), not equality: a coalition can move its shares by less than their
tolerance unseen, amplified by the Lagrange coefficients.  At (3, 5) datacenters 1 and 2
lower C by up to 15T_4 + 6T_5 (T_o the residual tolerance of share o), measured ≤ 1.9·10^−3
on the CT head (ct-bone and ct-skin, three views, 128²), which moved 0.025 % of the colour
values by one level while "verified" (``benchmarks/msss_tolerance.py``; the review's 4.7 %
was on exact-integer colours).  So the guarantee says how far it may be off: the residual
check bounds |C − C_honest| ≤ B per value from what it received
(:meth:`~sharecast.sharing.ResidualCheckResult.coefficient_bound`, proved in
:mod:`sharecast.sharing._residual`), and a verified or corrected image's text counts the
colour values whose floor B leaves open and by how many levels they may be off
(:func:`._common.tolerance_caveat`: "N colour value(s) lie within the share tolerance …");
every other value is exactly the honest shares' colour.  Measured on the CT head: every
moved value counted; honest recoveries carry the note on 0.015 % of their values.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..classify import RGBAVolume
from ..field._random import Randomness, system_randomness
from ..render import DEFAULT_OPTIONS, Camera, PreparedOpacity, ViewOptions
from ..render.raycast import FLOOR_EPSILON
from ..render.shares import render_float_shares
from ..sharing import (
    DEFAULT_COEFF_RANGE,
    exact_lagrange_coefficients,
    integer_share_bound,
    real_consistency_check,
)
from ..sharing._integer import integer_split_with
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
    tolerance_caveat,
)
from ._fastrecover import flat_views, outside_count, rational_kernel, rational_rows
from ._params import ParameterError, SchemeParams
from ._registry import register
from ._scheme import Scheme
from ._types import Recovery, ShareImage, ShareVolume

#: SR-MSSS share-image precision in bits; chosen from the measured floor flips
#: (see ``benchmarks/schemes.py`` and the tests): float32 share images flip the
#: floor on a few per cent of pixels after the Lagrange amplification, float64 on
#: none measured.
DEFAULT_MSSS_PRECISION = 64


@dataclass(frozen=True)
class MSSSParams(SchemeParams):
    """SR-MSSS: k ≤ n, random coefficients a_i in [coef_min, coef_max] (default
    [257, 1024], paper 7.1.1: a_i > 256), share-image float precision 32 or 64 bits."""

    scheme = "msss"
    coef_min: int = DEFAULT_COEFF_RANGE[0]
    coef_max: int = DEFAULT_COEFF_RANGE[1]
    precision: int = DEFAULT_MSSS_PRECISION

    def _validate(self) -> None:
        lo, hi = self.coef_min, self.coef_max
        if not (0 <= lo <= hi):
            raise ParameterError(f"coefficient range must be 0 <= min <= max, got {lo}..{hi}")
        if self.precision not in (32, 64):
            raise ParameterError(f"SR-MSSS precision must be 32 or 64, got {self.precision}")
        if self.volume_share_max >= 2**63:
            raise ParameterError(f"coefficients up to {hi} make shares beyond int64")

    @property
    def channels(self) -> int:
        return 3

    @property
    def volume_share_max(self) -> int:
        """255 + a_max·Σ_{i<k} n^i (the largest share value)."""
        return integer_share_bound(self.k, self.n, (self.coef_min, self.coef_max))

    @property
    def image_value_bits(self) -> int:
        """The float precision, 32 or 64."""
        return self.precision

    @property
    def image_value_max(self) -> None:
        """Share images hold floats."""
        return None

    def describe(self) -> str:
        return (
            f"SR-MSSS ({self.k}, {self.n}), a_i in [{self.coef_min}, {self.coef_max}], "
            f"float{self.precision} share images"
        )


class MSSS(Scheme[MSSSParams]):
    """SR-MSSS: Shamir over the integers, float ray-casting (lossless, weaker secrecy)."""

    name = "msss"
    display_name = "SR-MSSS"
    wire_code = 2
    params_type = MSSSParams
    reveals = (
        "the colour modulo x exactly (F'(x) ≡ C mod x: about 2.3 bits per channel for "
        "x = 5), and a little more through the bounded coefficients; the opacity is public"
    )

    def volume_dtype(self, params: MSSSParams) -> np.dtype[Any]:
        """int32 when every share fits, else int64."""
        return np.dtype(np.int32 if params.volume_share_max < 2**31 else np.int64)

    def share_volume(
        self,
        rgba: RGBAVolume,
        params: MSSSParams,
        *,
        volume_id: str = "volume",
        progress: Callable[[float], None] | None = None,
        randomness: Randomness | None = None,
    ) -> list[ShareVolume]:
        """The n SR-MSSS share volumes of ``rgba`` (int32 values when they fit);
        ``randomness`` as SR-MPVR's."""
        p = self.check(params)
        rand = system_randomness() if randomness is None else randomness
        return split_blocks(
            rgba,
            p,
            lambda rgb, ids: self.share_secrets(rgb, ids, p, rand),
            dtype=self.volume_dtype(p),
            channels=3,
            volume_id=volume_id,
            progress=progress,
        )

    def share_secrets(
        self, secrets: np.ndarray, ids: np.ndarray, params: MSSSParams, randomness: Randomness
    ) -> np.ndarray:
        """C_{v,p} = C_v + Σ_i a_{v,i} p^i, a_{v,i} uniform on [coef_min, coef_max]."""
        p = self.check(params)
        m, c = secrets.shape
        el = element_ids(ids, c)
        span = p.coef_max - p.coef_min + 1
        coeffs = randomness.uniform(span, el, p.k - 1) + np.int64(p.coef_min)
        out = integer_split_with(secrets.reshape(-1), coeffs, p.n)
        return out.reshape(p.n, m, c).astype(self.volume_dtype(p), copy=False)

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
        """Datacenter p's float share image, at the scheme's precision (float32/float64)."""
        p = self.check(sv.params)
        prep = prepared_for(sv, prepared)
        c, a = render_float_shares(sv.values, prep, camera, step=step, tau=p.tau, options=options)
        vals = c.astype(np.float32) if p.precision == 32 else c
        op = opacity_u8(a) if with_opacity else None
        return bound_share_image(
            p, sv, vals, op, camera=camera, step=step, options=options, view_id=view_id
        )

    def recover(
        self, images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
    ) -> Recovery:
        """Recover from ≥ k share images; extra shares are checked by their residuals and
        corrected within the radius t (default coalition-safe, :mod:`._guarantee`)."""
        return recover(images, verify=verify, correct=correct)

    def add_colour_offset(self, im: ShareImage, delta: Sequence[np.ndarray]) -> np.ndarray:
        """C_p + δ per channel (a constant polynomial over the integers)."""
        self.check(im.params)
        vals = im.values.copy()
        for c in range(3):
            vals[..., c] = vals[..., c] + delta[c].astype(vals.dtype)
        return vals


def share_image_bound(params: MSSSParams, x: int) -> float:
    """The largest value an honest SR-MSSS share image at share number x can hold:
    S_x + δ(S_x), with S_x = 255 + a_max·Σ_{i=1}^{k−1} x^i and δ :func:`share_precision`.

    A share image value is C_x = Σ_i O_i Σ_v D_v C_{v,x}: the share volume's values
    C_{v,x} = C_v + Σ_i a_{v,i} x^i lie in [0, S_x] (colours in [0, 255], a_i ≥ 0), the
    trilinear weights D_v are ≥ 0 and sum to 1, and the compositing weights O_i ≥ 0 sum to
    1 − T ≤ 1, so 0 ≤ C_x ≤ S_x up to the float error δ.  Anything else (negative, larger,
    NaN, ±inf — e.g. the finite 1.7·10^308 that overflowed the residual check, issue 22)
    is not a share image value: its datacenter is inconsistent there."""
    p = params
    s = float(integer_share_bound(p.k, int(x), (p.coef_min, p.coef_max)))
    return s + float(share_precision(np.array([s]), p.precision)[0])


def share_precision(values: np.ndarray, precision: int) -> np.ndarray:
    """Bound δ on a share image value's absolute error.

    float64 compositing of up to ~10^4 samples errs by far less than 10^−9 relative;
    float32 storage adds half an ulp, 2^−24 relative. Both are doubled for margin.
    """
    rel = 2.0**-23 if precision == 32 else 1e-9
    return np.abs(values.astype(np.float64)) * rel + 1e-9


def recover(
    images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
) -> Recovery:
    """Recover from ≥ k share images; extra shares are checked by their residuals and
    corrected within the radius t (``correct``; default the coalition-safe
    max(0, m − 2k + 1)): the same counting as SR-MPVR, with "agree" meaning "within the
    share precision"."""
    p0, imgs = check_images(images)
    p = SCHEME.check(p0)
    xs = tuple(im.x for im in imgs)
    t, assumed = correction_for(len(imgs), p.k, correct, verify)
    opacity, op_wrong, op_unres = opacity_consensus(imgs, t, p.k)
    corrected_values = 0
    shape = imgs[0].values.shape
    wrong: dict[int, int] = {}
    unresolved = 0
    range_notes: list[str] = []
    caveat = ""
    if verify and len(imgs) > p.k:
        y = np.stack([im.values.astype(np.float64) for im in imgs])  # (m, H, W, 3)
        invalid = outside_range(y, [share_image_bound(p, x) for x in xs])
        found, range_notes = range_findings(xs, invalid, RANGE_WORDS)
        if found:
            y = np.where(invalid, 0.0, y)
        res = real_consistency_check(
            y,
            xs,
            p.k,
            precision=share_precision(y, p.precision),
            correct=t,
            invalid=invalid if found else None,
        )
        c0 = res.coefficients[0]
        rgb = np.clip(np.floor(c0 + FLOOR_EPSILON), 0, 255).astype(np.uint8)
        corrected_values = int(res.corrected.sum())
        mask = invalid if res.wrong_mask is None else res.wrong_mask | invalid
        counts = mask.reshape(len(xs), -1).sum(axis=1)
        wrong = {x: int(c) for x, c in zip(xs, counts, strict=True) if c}
        unresolved = int(res.ambiguous.sum())
        caveat = tolerance_caveat(res, (0,), 1.0, FLOOR_EPSILON)
        used, checked = xs, True
    else:
        use = imgs[: p.k]
        used = tuple(im.x for im in use)
        ys = flat_views([im.values for im in use])
        his = np.array([share_image_bound(p, x) for x in used])
        if outside_count(ys, his):  # that datacenter is inconsistent, not a crash
            y = np.stack([im.values for im in use])
            invalid = outside_range(y, list(his))
            wrong, range_notes = range_findings(used, invalid, RANGE_WORDS)
            unresolved = int(invalid.any(axis=0).sum())
            ys = flat_views(list(np.where(invalid, 0, y)))
        nums, dens = rational_rows([exact_lagrange_coefficients(used, 0)])
        out = np.empty((1, ys[0].size), dtype=np.uint8)
        rational_kernel(ys, nums, dens, 1.0, out, offset=FLOOR_EPSILON)
        rgb = out.reshape(shape)
        checked = False
    return finish_recovery(
        rgb,
        opacity,
        used,
        wrong,
        op_wrong,
        unresolved + op_unres,
        checked=checked,
        verify=verify,
        k=p.k,
        t=t,
        assumed=assumed,
        corrected_values=corrected_values,
        remarks=range_notes + ([f"{op_unres} opacity pixel(s) disagree"] if op_unres else []),
        caveat=caveat,
    )


#: the range of an SR-MSSS share image value, in words (:func:`share_image_bound`)
RANGE_WORDS = "[0, the largest honest share-image value 255 + a_max·Σ_{i<k} x^i]"


SCHEME = register(MSSS())
