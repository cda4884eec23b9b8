"""Public parameters of the three schemes, validated in one place.

Nothing here is secret: the parameters travel in every share file and manifest.

=========  =======================================================================
scheme     parameters
=========  =======================================================================
``mpvr``   k ≤ n, d, f (DESIGN defaults 4, 6), q prime > (255 + ε_max)·10^(d+f)
``msss``   k ≤ n, random coefficients a_i in [coef_min, coef_max] (default
           [257, 1024], paper 7.1.1: a_i > 256), share-image float precision 32/64
``rss``    k = t + 3 shares needed (t random coefficients, (3, 4, 5): t = 1), n ≥ k,
           a_j in [coef_min, coef_max] (default [0, 26010] for (3, 4, 5): 16-bit
           shares), share images rounded to g decimals (default g = 2, see errata)
=========  =======================================================================
"""

from __future__ import annotations

import operator
from dataclasses import asdict, dataclass, replace

from ..errors import SharecastError
from ..field import (
    DEFAULT_D,
    DEFAULT_EPS_MAX,
    DEFAULT_F,
    choose_q,
    is_prime,
    max_samples_eq15,
    mpvr_max_scaled_colour,
)
from ..render import DEFAULT_TAU
from ..sharing._integer import DEFAULT_COEFF_RANGE, integer_share_bound
from ..sharing._ramp import ramp_default_coeff_range, ramp_share_bound

SCHEMES = ("mpvr", "msss", "rss")
#: SR-MSSS share-image precision in bits; chosen from the measured floor flips
#: (see ``benchmarks/schemes.py`` and the tests): float32 share images flip the
#: floor on a few per cent of pixels after the Lagrange amplification, float64 on
#: none measured.
DEFAULT_MSSS_PRECISION = 64
#: SR-RSS share-image decimals (errata: g = 1 can exceed an error of 1).
DEFAULT_RSS_G = 2
MAX_SHARES = 64


class ParameterError(SharecastError, ValueError):
    """Scheme parameters that cannot work; the message says which and why."""


@dataclass(frozen=True)
class SchemeParams:
    """The public parameters of one sharing of one volume."""

    scheme: str
    k: int
    n: int
    d: int = DEFAULT_D
    f: int = DEFAULT_F
    q: int = 0
    g: int = DEFAULT_RSS_G
    coef_min: int = -1
    coef_max: int = -1
    precision: int = DEFAULT_MSSS_PRECISION

    def __post_init__(self) -> None:
        s = self.scheme
        if s not in SCHEMES:
            raise ParameterError(f"unknown scheme {s!r}: choose one of {', '.join(SCHEMES)}")
        try:
            for name in ("k", "n", "d", "f", "q", "g", "coef_min", "coef_max", "precision"):
                object.__setattr__(self, name, operator.index(getattr(self, name)))
        except TypeError as exc:
            raise ParameterError(f"scheme parameters must be integers: {exc}") from None
        k, n = self.k, self.n
        if not (1 <= k <= n <= MAX_SHARES):
            raise ParameterError(f"need 1 <= k <= n <= {MAX_SHARES}, got k={k}, n={n}")
        if s == "mpvr":
            self._check_mpvr()
        elif s == "msss":
            if k < 2:
                raise ParameterError("SR-MSSS needs k >= 2 (k = 1 hands out the colour)")
            lo, hi = DEFAULT_COEFF_RANGE if self.coef_min < 0 else (self.coef_min, self.coef_max)
            if not (0 <= lo <= hi):
                raise ParameterError(f"coefficient range must be 0 <= min <= max, got {lo}..{hi}")
            object.__setattr__(self, "coef_min", lo)
            object.__setattr__(self, "coef_max", hi)
            if self.precision not in (32, 64):
                raise ParameterError(f"SR-MSSS precision must be 32 or 64, got {self.precision}")
        else:
            if k < 4:
                raise ParameterError(
                    f"SR-RSS shares R, G, B in one polynomial with t >= 1 random coefficients: "
                    f"k = t + 3 >= 4, got k={k}"
                )
            if self.coef_min < 0:
                lo, hi = ramp_default_coeff_range(self.t, 3, n)
            else:
                lo, hi = self.coef_min, self.coef_max
            if not (0 <= lo <= hi):
                raise ParameterError(f"coefficient range must be 0 <= min <= max, got {lo}..{hi}")
            object.__setattr__(self, "coef_min", lo)
            object.__setattr__(self, "coef_max", hi)
            if not (0 <= self.g <= 6):
                raise ParameterError(f"SR-RSS g must be in 0..6, got {self.g}")

    def _check_mpvr(self) -> None:
        if not (1 <= self.d <= 9 and 1 <= self.f <= 12):
            raise ParameterError(f"need 1 <= d <= 9 and 1 <= f <= 12, got d={self.d}, f={self.f}")
        if self.q == 0:
            object.__setattr__(self, "q", choose_q(self.d, self.f))
        q, bound = self.q, mpvr_max_scaled_colour(self.d, self.f, DEFAULT_EPS_MAX)
        if q <= bound:
            raise ParameterError(
                f"q = {q} must exceed the largest reconstructed colour (255 + ε_max)·10^(d+f) "
                f"= {bound} (paper eq. 13)"
            )
        if q >= 2**62 or not is_prime(q):
            raise ParameterError(f"q = {q} must be a prime below 2^62")

    # -- derived quantities -------------------------------------------------------------

    @property
    def t(self) -> int:
        """SR-RSS: number of random coefficients (k − 3)."""
        return self.k - 3

    @property
    def tau(self) -> float:
        """Early-termination threshold the datacenters and the plain reference use."""
        return 0.5 * 10.0 ** (-self.f) if self.scheme == "mpvr" else DEFAULT_TAU

    @property
    def channels(self) -> int:
        """Share channels per voxel / pixel: 3, or 1 for SR-RSS."""
        return 1 if self.scheme == "rss" else 3

    @property
    def max_samples(self) -> int | None:
        """SR-MPVR: the most samples per ray with |ε| ≤ 1 by eq. 15 (Theorem 1)."""
        return max_samples_eq15(self.d, self.f) if self.scheme == "mpvr" else None

    @property
    def volume_share_max(self) -> int:
        """Largest value a share volume can hold."""
        if self.scheme == "mpvr":
            return self.q - 1
        if self.scheme == "msss":
            return integer_share_bound(self.k, self.n, (self.coef_min, self.coef_max))
        return ramp_share_bound(self.t, 3, self.n, self.coef_max)

    @property
    def image_value_bits(self) -> int:
        """Bits per share-image value on the wire (b of the paper's 3bk + 8 / 4b + 8)."""
        if self.scheme == "mpvr":
            return (self.q - 1).bit_length()
        if self.scheme == "msss":
            return self.precision
        return (self.volume_share_max * 10**self.g).bit_length()

    def with_(self, **kw) -> SchemeParams:
        """A copy with some fields changed (re-validated)."""
        return replace(self, **kw)

    def to_dict(self) -> dict:
        """Plain dict (JSON manifests, wire parameter blocks)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> SchemeParams:
        """Inverse of :meth:`to_dict`; unknown keys are refused."""
        allowed = set(cls.__dataclass_fields__)
        extra = set(d) - allowed
        if extra:
            raise ParameterError(f"unknown scheme parameter(s): {', '.join(sorted(extra))}")
        return cls(**d)

    def describe(self) -> str:
        """One line for humans."""
        if self.scheme == "mpvr":
            return f"SR-MPVR ({self.k}, {self.n}), d={self.d}, f={self.f}, q={self.q}"
        if self.scheme == "msss":
            return (
                f"SR-MSSS ({self.k}, {self.n}), a_i in [{self.coef_min}, {self.coef_max}], "
                f"float{self.precision} share images"
            )
        return (
            f"SR-RSS (3, {self.k}, {self.n}), a_j in [{self.coef_min}, {self.coef_max}], g={self.g}"
        )


def default_params(scheme: str, k: int | None = None, n: int | None = None, **kw) -> SchemeParams:
    """Defaults: SR-MPVR and SR-MSSS (3, 5); SR-RSS (3, 4, 5)."""
    if k is None:
        k = 4 if scheme == "rss" else 3
    if n is None:
        n = 5
    return SchemeParams(scheme, k, n, **kw)
