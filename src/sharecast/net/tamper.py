"""TEST / DEMO ADVERSARY — a datacenter that alters its share images (``--tamper MODE``).

Nothing here belongs in a real deployment. It exists to show what the client does about a
dishonest datacenter (DESIGN §1, "Integrity and availability"): SR-MPVR (3, 5) corrects one
wrong share per pixel and names it; SR-MSSS detects (and names with m >= k + 2); SR-RSS
(3, 4, 5) detects without attribution.

Modes (colour share values only; the opacity is left honest, so the damage is in what the
datacenter is trusted to compute, and every altered value stays encodable on the wire):

``pixels``  about 1 % of the pixels (at least one) get random values;
``image``   every value of the image is random;
``shift``   every value is shifted by one constant, the same for every frame (mod the
            image's value range + 1 for integer share images: q for SR-MPVR,
            share_max·10^g + 1 for SR-RSS; an added float for float share images, SR-MSSS).
``collude`` the coordinated forgery of issue 9 (datacenters started with this mode act as
            ONE coalition, without talking to each other): share x is shifted by
            Q(x)·c with Q(x) = Π_{j∈R} (x − j) over the k − 1 "spared" indices
            R = {1, 3, 5, …, 2k − 3} (the first k − 1 odd ones), so every share at an index
            in R or in the coalition lies on P(x) + c·Q(x): a polynomial of degree k − 1
            that recovers every colour shifted by :data:`COLLUDE_LEVELS` levels.  SR-MPVR:
            c = 60·10^(d+f)·Q(0)⁻¹ mod q; SR-MSSS: c = 60 / Q(0) (floats); SR-RSS: the monic
            Q scaled by 10^g·20 (its top coefficients move G and B; clipped to the share range,
            which can make it detectable).  For SR-MPVR (3, 5)
            with datacenters 2 and 4 colluding: shifts −c and +3c, shares 1–4 on
            P + c(x − 1)(x − 3), only share 5 disagrees.

Randomness comes from ``os.urandom`` (:mod:`sharecast.field`), like everything in ``src``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..field import uniform_below
from ..schemes import MPVRParams, SchemeParams, ShareImage
from .errors import ConfigError

MODES = ("pixels", "image", "shift", "collude")
#: colour levels the ``collude`` forgery adds to every recovered colour (SR-MPVR, SR-MSSS)
COLLUDE_LEVELS = 60
_UNIT = float(2**53)


def check_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`MODES`."""
    if mode not in MODES:
        raise ConfigError(f"tamper mode must be one of {', '.join(MODES)}, got {mode!r}")
    return mode


def _bound(im: ShareImage) -> int:
    """Largest value a share image of this scheme may hold on the wire (integer schemes)."""
    top = im.params.image_value_max
    assert top is not None, "float share images have no integer bound"
    return top


def _is_float(im: ShareImage) -> bool:
    return im.params.image_value_max is None


def _random_like(im: ShareImage, shape: tuple[int, ...], hi_float: float) -> np.ndarray:
    if _is_float(im):
        return uniform_below(shape, 2**53).astype(np.float64) / _UNIT * hi_float
    return uniform_below(shape, _bound(im) + 1)


@dataclass
class Tamperer:
    """Alters share images as ``mode`` says; ``fraction`` of pixels for ``pixels``."""

    mode: str
    fraction: float = 0.01
    _shift: dict[SchemeParams, int | float] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        check_mode(self.mode)
        if not 0.0 < self.fraction <= 1.0:
            raise ConfigError(f"tamper fraction must be in (0, 1], got {self.fraction}")

    def shift_for(self, im: ShareImage) -> int | float:
        """The constant of ``shift`` mode for this scheme (drawn once, then kept)."""
        key = im.params
        if key not in self._shift:
            if _is_float(im):
                self._shift[key] = 37.0 + float(uniform_below(1, 1000)[0])
            else:
                b = _bound(im)
                self._shift[key] = int(uniform_below(1, b)[0]) + 1  # 1..b: never a no-op
        return self._shift[key]

    def __call__(self, im: ShareImage) -> ShareImage:
        if self.mode == "collude":
            return replace(im, values=np.ascontiguousarray(collude(im)))
        vals = np.array(im.values, copy=True)
        h, w, c = vals.shape
        top = float(np.abs(vals).max()) + 1.0 if _is_float(im) else 0.0
        if self.mode == "image":
            vals = _random_like(im, vals.shape, top).astype(vals.dtype)
        elif self.mode == "pixels":
            count = max(1, int(round(self.fraction * h * w)))
            idx = uniform_below(count, h * w)
            flat = vals.reshape(h * w, c)
            flat[idx] = _random_like(im, (count, c), top).astype(vals.dtype)
        else:
            s = self.shift_for(im)
            if _is_float(im):
                vals = vals + s
            else:
                vals = (vals + s) % (_bound(im) + 1)
        return replace(im, values=np.ascontiguousarray(vals))


def _spared(k: int) -> list[int]:
    """R = {1, 3, …, 2k − 3}: the k − 1 share indices the coalition's polynomial keeps."""
    return [2 * j + 1 for j in range(k - 1)]


def collude(im: ShareImage) -> np.ndarray:
    """``im``'s values after the ``collude`` shift (module docstring): P(x) + c·Q(x)."""
    p = im.params
    spared = _spared(p.k)
    qx = math.prod(im.x - j for j in spared)
    q0 = math.prod(-j for j in spared)
    vals = im.values
    if isinstance(p, MPVRParams):
        mod = p.q
        scale = 10 ** (p.d + p.f)
        c = COLLUDE_LEVELS * scale * pow(q0 % mod, -1, mod) % mod
        return np.asarray((vals + (qx * c) % mod) % mod, dtype=vals.dtype)
    if _is_float(im):
        return np.asarray(vals + COLLUDE_LEVELS * qx / q0, dtype=vals.dtype)
    # integer real-valued shares (SR-RSS): the monic Q, scaled, in the share range
    shift = 20 * 10 ** int(getattr(p, "g", 0)) * qx
    return np.asarray(np.clip(vals + shift, 0, _bound(im)), dtype=vals.dtype)
