"""``xray``: secret-shared X-ray (ray-sum) rendering — nothing but the box is public.

Owner:       μ^(d)_v = round(μ_v·10^d) ∈ [0, M] (:mod:`._attenuation`: HU→μ at 60 keV, or
             a linear map), shared with Shamir over GF(q) exactly as SR-MPVR:
             s_{v,p} = (μ^(d)_v + Σ_{i=1}^{k−1} a_{v,i} p^i) mod q, a_{v,i} uniform on [0, q)
             from the CSPRNG. No opacity, no colours, no brick sparsity: a datacenter
             holds one uniform value mod q per voxel and the public dims, spacing, origin
             and (k, n, q, d, f, M).
Datacenter:  S'_p = Σ_i Σ_v W_{i,v} s_{v,p} mod q, W_{i,v} = round(D_{i,v}·Δ·10^f) (the
             trilinear weight times the sample spacing Δ, in fixed point with f decimals;
             :mod:`sharecast.render._xray`), over **every** sample of the ray's interval
             inside the box: no skipping, no termination — the work per ray is a function
             of the public geometry only (the price: the empty space around the object is
             sampled too, unlike the paper schemes' skipping of empty blocks).
Client:      S' = Σ_p λ_p S'_p mod q over any k shares (with m > k, Reed–Solomon decoding
             corrects ⌊(m−k)/2⌋ wrong shares per pixel and names them, as SR-MPVR), the ray
             sum Ŝ = S'/10^(d+f) ≈ ∫ μ ds (dimensionless for μ in mm⁻¹ and spacing in mm;
             a share value outside [0, q) is a wrong share there, as in SR-MPVR),
             then at view time, on the client only: transmission exp(−Ŝ), window/level,
             colour map (:class:`XRayRecovery`).

**Error bound (Theorem 1's analogue).** Let S = Σ_{i=1}^{c} Δ·Σ_v D_{i,v} μ_v be the float
ray sum of the owner's μ (clipped to [0, M·10^−d]) at the same c samples. Then

    |Ŝ − S| ≤ ε(c, Δ) = c·(4·M·10^−(d+f) + Δ·10^−d / 2) + c·Δ·M·2^−50·10^−d.

*Proof.* Write W_{i,v} = 10^f Δ D_{i,v} + δ_{i,v} and μ^(d)_v = 10^d μ_v + η_v with
|η_v| ≤ ½ (rounding to nearest) and |δ_{i,v}| ≤ ½ + γ, where γ ≤ 10^f Δ·2^−52 covers the
float64 product D·(Δ·10^f) before ⌊·+½⌋. Honest shares are points of a degree-(k−1)
polynomial whose constant term is μ^(d) and the datacenter's map is linear with integer
weights, so any k share images interpolate to S' = Σ_i Σ_v W_{i,v} μ^(d)_v mod q; as
0 ≤ Σ_i Σ_v W_{i,v} μ^(d)_v ≤ M·c·(Δ·10^f + 5) < q (checked per view by
:func:`check_view`), the reduction is the identity and S' is that integer. Then

    10^(d+f)(Ŝ − S) = Σ_i Σ_v [δ_{i,v} μ^(d)_v + 10^f Δ D_{i,v} η_v],

and per sample |Σ_v δ_{i,v} μ^(d)_v| ≤ 8·(½ + γ)·M and |Σ_v 10^f Δ D_{i,v} η_v| ≤ 10^f Δ/2
(Σ_v D_{i,v} = 1). Summing over c samples and dividing by 10^(d+f) gives ε (with
8γM/10^(d+f) ≤ Δ·M·2^−49·10^−d; the float division S'/10^(d+f) is exact to 2^−53
relative, below the last term for S' < 2^52). ∎ Against the ray sum of μ^(d)/10^d itself
(the shared volume) the second term drops. The longest ray of a volume has
c ≤ ⌊diagonal/Δ⌋ + 1 samples (:func:`sharecast.render.max_samples_per_ray`).

**Chosen parameters.** d = 5 (μ to 10^−5 mm⁻¹ ≈ 0.5 HU), f = 5 (weights to 10^−5 mm),
M = 10^4 (μ ≤ 0.1 mm⁻¹ ≈ 3860 HU at 60 keV), q = the smallest prime above 2^42
(4398046511119, b = 43 bits). For the CT head (256×256×113, spacing 1, 1, 2 mm,
diagonal 425 mm) at Δ = 1 mm: c ≤ 426, ε ≤ 426·(4·10^−6 + 5·10^−6) ≈ 3.8·10^−3 (optical
depth; a soft-tissue path of 200 mm is ≈ 4), and M·c·(Δ·10^f + 5) ≈ 4.3·10^11 < q. q
serves any view with M·c·(Δ·10^f + 5) < q — rays up to ≈ 4 m at μ ≤ M — and the int64
arithmetic needs (q − 1)(Δ·10^f + 5) < 2^63, Δ ≤ 20 mm.

**Overhead.** A client receives k share images of one value of b = ⌈log2 q⌉ bits per
pixel and no opacity byte: k·b bits per pixel (129 for (3, 5)); against 32-bit RGBA
server-side rendering, k·b/32 − 1.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..classify import RGBAVolume
from ..field import is_prime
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
from ..render.shares import raysum_overflow_free, render_raysum_mod_q
from ..sharing import shamir_robust_decode
from ..sharing._shamir import shamir_split_with
from ..wire import Kind, ValueEncoding, ValueLayout
from ._attenuation import MU_WATER_60KEV, MuVolume, attenuation, hu_to_mu, linear_to_mu
from ._common import (
    BLOCK_VOXELS,
    bound_share_image,
    check_images,
    correction_for,
    finish_recovery,
    new_sharing_nonce,
    outside_range,
    range_findings,
)
from ._params import ParameterError, SchemeParams
from ._registry import register
from ._scheme import Scheme, _to_rgb
from ._types import Recovery, ShareImage, ShareVolume
from ._xray_view import picture


def _next_prime(n: int) -> int:
    """The smallest prime above n (n > 2)."""
    n += 1 if n % 2 == 0 else 2
    while not is_prime(n):
        n += 2
    return n


#: the smallest prime above 2^42
DEFAULT_Q = _next_prime(2**42)
DEFAULT_D = 5
DEFAULT_F = 5
#: μ^(d) cap: 0.1 mm⁻¹ at d = 5
DEFAULT_MU_MAX = 10_000


@dataclass(frozen=True)
class XRayParams(SchemeParams):
    """``xray``: k ≤ n, d (decimals of μ), f (decimals of the step weights), mu_max = M
    (largest μ^(d)), q prime with 2^11 < q < 2^52 and q > M·(10^f + 5)."""

    scheme = "xray"
    wire_required = ("q", "d", "f", "mu_max")
    d: int = DEFAULT_D
    f: int = DEFAULT_F
    mu_max: int = DEFAULT_MU_MAX
    q: int = DEFAULT_Q

    def _validate(self) -> None:
        if not (1 <= self.d <= 9 and 1 <= self.f <= 9):
            raise ParameterError(f"need 1 <= d <= 9 and 1 <= f <= 9, got d={self.d}, f={self.f}")
        if self.mu_max < 1:
            raise ParameterError(f"mu_max must be at least 1, got {self.mu_max}")
        if not (2**11 < self.q < 2**52) or not is_prime(self.q):
            raise ParameterError(f"q = {self.q} must be a prime with 2^11 < q < 2^52")
        if self.q <= self.mu_max * (10**self.f + 5):
            raise ParameterError(
                f"q = {self.q} must exceed mu_max·(10^f + 5) = {self.mu_max * (10**self.f + 5)}"
            )

    @property
    def channels(self) -> int:
        return 1

    @property
    def tau(self) -> float:
        """No termination: every sample of the ray is summed."""
        return 0.0

    @property
    def volume_share_max(self) -> int:
        return self.q - 1

    @property
    def image_value_bits(self) -> int:
        """b = ⌈log2 q⌉ (43 for the default q)."""
        return (self.q - 1).bit_length()

    @property
    def image_value_max(self) -> int:
        return self.q - 1

    @property
    def bits_per_pixel(self) -> int:
        """k·b: k share images of one value each, no opacity byte."""
        return self.k * self.image_value_bits

    @property
    def scale(self) -> int:
        """10^(d+f): Ŝ = S'/10^(d+f)."""
        return int(10 ** (self.d + self.f))

    def describe(self) -> str:
        return (
            f"X-ray ({self.k}, {self.n}), d={self.d}, f={self.f}, mu_max={self.mu_max}, q={self.q}"
        )


def error_bound(params: XRayParams, samples: int, step: float, *, of_shared: bool = False) -> float:
    """ε(c, Δ) of the module docstring: |Ŝ − S| for rays of at most ``samples`` samples at
    spacing ``step`` (``of_shared``: against the ray sum of μ^(d)/10^d, without the
    owner's rounding term)."""
    p, c, s = params, int(samples), float(step)
    eps = c * 4 * p.mu_max * 10.0 ** -(p.d + p.f) + c * s * p.mu_max * 2.0**-50 * 10.0**-p.d
    if not of_shared:
        eps += c * s * 10.0**-p.d / 2
    return eps


def view_bound(params: XRayParams, geometry: Geometry, step: float | None = None) -> float:
    """ε for the longest ray of the volume at ``step`` (against the owner's float μ)."""
    s = resolve_step(geometry, step)
    return error_bound(params, max_samples_per_ray(geometry, s), s)


def check_view(params: XRayParams, geometry: Geometry, step: float | None) -> float:
    """The step, after refusing a view whose ray sum could reach q or overflow int64."""
    s = resolve_step(geometry, step)
    c = max_samples_per_ray(geometry, s)
    top = params.mu_max * c * (int(s * 10**params.f) + 5)
    if top >= params.q or not raysum_overflow_free(params.q, params.f, s, c):
        raise ParameterError(
            f"rays through this volume take up to {c} samples at step {s:g}: the ray sum "
            f"could reach {top} >= q = {params.q} or overflow int64; use another step"
        )
    return s


@dataclass(frozen=True)
class XRayRecovery(Recovery):
    """A recovered X-ray: the linear ray sum, and a default picture of it in ``rgb``.

    ray_sum_fixed: int64 (H, W) S' (the exact recovered integer); ray_sum: float64 (H, W)
    Ŝ = S'/10^(d+f) ≈ ∫ μ ds. ``rgb`` is :meth:`picture` with its defaults; a viewer calls
    :meth:`picture` again with other window/level/transmission/colour map — no new frame
    from the datacenters.
    """

    ray_sum_fixed: np.ndarray | None = None
    ray_sum: np.ndarray | None = None

    def picture(
        self,
        window: float | None = None,
        level: float | None = None,
        *,
        transmission: bool = False,
        colormap: str = "grey",
    ) -> np.ndarray:
        """uint8 (H, W, 3) of the ray sum (or exp(−Ŝ)) through window/level and a colour map
        (:func:`sharecast.schemes._xray_view.picture`)."""
        assert self.ray_sum is not None
        return picture(self.ray_sum, window, level, transmission=transmission, colormap=colormap)


class XRay(Scheme[XRayParams]):
    """Shamir over GF(q) of μ^(d), fixed-point ray sums: the whole volume hidden."""

    name = "xray"
    display_name = "X-ray"
    wire_code = 4
    params_type = XRayParams
    reveals = (
        "nothing but the box: one share value is uniform on [0, q) whatever μ is (perfect "
        "secrecy); dims, spacing, origin, the parameters and the cameras are public"
    )
    corrects = True
    #: the owner shares attenuation from the scalar volume, not a pre-classified RGBA
    pre_classified = False

    def warm_up_input(self, rgba: RGBAVolume, params: XRayParams) -> MuVolume:
        """μ^(d) = 0 over ``rgba``'s box."""
        return MuVolume(np.zeros(rgba.shape, dtype=np.int64), params.d, rgba.spacing, rgba.origin)

    def volume_dtype(self, params: XRayParams) -> np.dtype[Any]:
        return np.dtype(np.int64)

    def share_volume(
        self,
        rgba: RGBAVolume | MuVolume,
        params: XRayParams,
        *,
        volume_id: str = "volume",
        progress: Callable[[float], None] | None = None,
        randomness: Randomness | None = None,
    ) -> list[ShareVolume]:
        """The n share volumes of a :class:`MuVolume` (an RGBA volume is refused: the
        X-ray scheme shares attenuation, :func:`sharecast.schemes.xray.attenuation`);
        ``randomness`` as SR-MPVR's."""
        p = self.check(params)
        rand = system_randomness() if randomness is None else randomness
        if not isinstance(rgba, MuVolume):
            raise ParameterError(
                "the X-ray scheme shares attenuation μ, not colours: map the scalar volume "
                "with sharecast.schemes.xray.attenuation() first"
            )
        mu = rgba.mu_fixed
        if rgba.d != p.d:
            raise ParameterError(f"μ has {rgba.d} decimals, the parameters say d = {p.d}")
        if mu.size and (int(mu.min()) < 0 or int(mu.max()) > p.mu_max):
            raise ParameterError(f"μ^(d) must lie in [0, mu_max = {p.mu_max}]")
        flat = mu.reshape(-1, 1)
        nvox = flat.shape[0]
        out = [np.empty((nvox, 1), dtype=np.int64) for _ in range(p.n)]
        for b0 in range(0, nvox, BLOCK_VOXELS):
            b1 = min(nvox, b0 + BLOCK_VOXELS)
            s = self.share_secrets(flat[b0:b1], np.arange(b0, b1, dtype=np.int64), p, rand)
            for i in range(p.n):
                out[i][b0:b1] = s[i]
            if progress:
                progress(b1 / nvox)
        shape = rgba.shape
        zero = np.zeros(shape, dtype=np.float32)  # no opacity: a constant, public nothing
        nonce = new_sharing_nonce()  # binds every share image to this one sharing
        return [
            ShareVolume(
                p,
                i + 1,
                out[i].reshape(shape + (1,)),
                zero,
                rgba.spacing,
                rgba.origin,
                volume_id,
                sharing_nonce=nonce,
            )
            for i in range(p.n)
        ]

    def share_secrets(
        self, secrets: np.ndarray, ids: np.ndarray, params: XRayParams, randomness: Randomness
    ) -> np.ndarray:
        """Shamir shares mod q of μ^(d) ``(m, 1)`` in [0, mu_max] (coefficients uniform on
        [0, q))."""
        p = self.check(params)
        m = secrets.shape[0]
        if m and (int(secrets.min()) < 0 or int(secrets.max()) > p.mu_max):
            raise ParameterError(f"μ^(d) must lie in [0, mu_max = {p.mu_max}]")
        coeffs = randomness.uniform(p.q, np.asarray(ids, dtype=np.int64), p.k - 1)
        out = shamir_split_with(secrets.reshape(-1).astype(np.int64), coeffs, p.n, p.q)
        return out.reshape(p.n, m, 1)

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
        """Datacenter p's share image S'_p (H, W, 1); never an opacity (there is none).

        View-time controls: jitter and τ do not apply (every sample of every ray is summed
        at fixed steps); crop boxes, clip planes, opacity changes and presets are refused
        (:class:`ParameterError`) — not available for the ray sum yet."""
        p = self.check(sv.params)
        if options.crop is not None or options.clip or options.preset:
            raise ParameterError(
                "the xray scheme takes no crop box, clip planes or presets (not available "
                "for the ray sum yet)"
            )
        if options.opacity_scale != 1.0 or options.opacity_curve:
            raise ParameterError("the xray scheme has no opacity to adjust")
        geom = Geometry(sv.shape, sv.spacing, sv.origin)
        s = check_view(p, geom, step)
        vals = render_raysum_mod_q(sv.values, geom, camera, q=p.q, f=p.f, step=s)
        return bound_share_image(
            p, sv, vals, None, camera=camera, step=step, options=options, view_id=view_id
        )

    def recover(
        self, images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
    ) -> XRayRecovery:
        """The ray sum from ≥ k share images; with more than k (and ``verify``), detect, and
        correct within the radius t (default coalition-safe, :mod:`._guarantee`) and name
        wrong shares (Reed–Solomon, as SR-MPVR)."""
        return recover(images, verify=verify, correct=correct)

    def preview(self, im: ShareImage) -> np.ndarray:
        """255·S'_p / q: uniform noise over the box's projection (0 where rays miss it)."""
        p = self.check(im.params)
        return _to_rgb(im.values.astype(np.float64) / p.q * 255.0)

    def layout(self, kind: Kind, params: XRayParams) -> ValueLayout:
        """Volumes and images: 1 × [0, q) at b = ⌈log2 q⌉ bits."""
        return ValueLayout(
            1,
            ValueEncoding.UINT,
            bit_width=params.image_value_bits,
            max_value=params.q - 1,
            what="q - 1",
            parsed=params,
        )


def recover(
    images: Sequence[ShareImage], *, verify: bool = True, correct: int | None = None
) -> XRayRecovery:
    """S' from the share images, Ŝ = S'/10^(d+f), and what the check found; with more than
    k images, wrong ones are corrected within the radius t (``correct``; default the
    coalition-safe max(0, m − 2k + 1)) and the rest detected."""
    p0, imgs = check_images(images)
    p = SCHEME.check(p0)
    use = imgs if (verify and len(imgs) > p.k) else imgs[: p.k]
    t, assumed = correction_for(len(use), p.k, correct, verify)
    xs = tuple(im.x for im in use)
    y = np.stack([im.values[..., 0] for im in use])  # (m, H, W)
    # a value outside [0, q) is no share of GF(q): its datacenter is inconsistent there
    invalid = outside_range(y, [p.q - 1] * len(use))
    found, remarks = range_findings(xs, invalid, f"[0, q − 1 = {p.q - 1}]")
    res = shamir_robust_decode(y, xs, p.k, p.q, correct=t, invalid=invalid if found else None)
    checked = len(use) > p.k
    wrong = dict(zip(xs, (int(c) for c in res.wrong_counts), strict=True)) if checked else found
    unresolved = int(res.uncorrectable.sum()) if (checked or found) else 0
    fixed = res.values.astype(np.int64)
    ray = fixed.astype(np.float64) / float(p.scale)
    shape = fixed.shape
    rgb = picture(ray)
    base = finish_recovery(
        rgb,
        np.full(shape, 255, dtype=np.uint8),
        xs,
        wrong,
        {},
        unresolved,
        checked=checked,
        verify=verify,
        k=p.k,
        t=t,
        assumed=assumed,
        corrected_values=int(res.corrected.sum()) if checked else 0,
        remarks=remarks,
    )
    kw = {f.name: getattr(base, f.name) for f in fields(base)}
    return XRayRecovery(**kw, ray_sum_fixed=fixed, ray_sum=ray)


SCHEME = register(XRay())

__all__ = [
    "MU_WATER_60KEV",
    "MuVolume",
    "XRay",
    "XRayParams",
    "XRayRecovery",
    "attenuation",
    "check_view",
    "error_bound",
    "hu_to_mu",
    "linear_to_mu",
    "recover",
    "view_bound",
]
