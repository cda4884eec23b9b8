"""TEST / DEMO ADVERSARY — a datacenter that alters its share images (``--tamper MODE``).

Nothing here belongs in a real deployment. It exists to show what the client does about a
dishonest datacenter (DESIGN §1, "Integrity and availability"): SR-MPVR (3, 5) corrects one
wrong share per pixel and names it; SR-MSSS detects (and names with m >= k + 2); SR-RSS
(3, 4, 5) detects without attribution.

Modes (colour share values only; the opacity is left honest, so the damage is in what the
datacenter is trusted to compute, and every altered value stays encodable on the wire):

``pixels``  about 1 % of the pixels (at least one) get random values;
``image``   every value of the image is random;
``shift``   every value is shifted by one constant, the same for every frame (mod q for
            SR-MPVR, mod share_max·10^g + 1 for SR-RSS, an added float for SR-MSSS).

Randomness comes from ``os.urandom`` (:mod:`sharecast.field`), like everything in ``src``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..field import uniform_below
from ..schemes import ShareImage
from .errors import ConfigError

MODES = ("pixels", "image", "shift")
_UNIT = float(2**53)


def check_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`MODES`."""
    if mode not in MODES:
        raise ConfigError(f"tamper mode must be one of {', '.join(MODES)}, got {mode!r}")
    return mode


def _bound(im: ShareImage) -> int:
    """Largest value a share image of this scheme may hold on the wire (integer schemes)."""
    p = im.params
    return p.q - 1 if p.scheme == "mpvr" else p.volume_share_max * 10**p.g


def _random_like(im: ShareImage, shape: tuple[int, ...], hi_float: float) -> np.ndarray:
    if im.params.scheme == "msss":
        return uniform_below(shape, 2**53).astype(np.float64) / _UNIT * hi_float
    return uniform_below(shape, _bound(im) + 1)


@dataclass
class Tamperer:
    """Alters share images as ``mode`` says; ``fraction`` of pixels for ``pixels``."""

    mode: str
    fraction: float = 0.01
    _shift: dict[tuple[str, int, int], int | float] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        check_mode(self.mode)
        if not 0.0 < self.fraction <= 1.0:
            raise ConfigError(f"tamper fraction must be in (0, 1], got {self.fraction}")

    def shift_for(self, im: ShareImage) -> int | float:
        """The constant of ``shift`` mode for this scheme (drawn once, then kept)."""
        key = (im.params.scheme, im.params.q, im.params.g)
        if key not in self._shift:
            if im.params.scheme == "msss":
                self._shift[key] = 37.0 + float(uniform_below(1, 1000)[0])
            else:
                b = _bound(im)
                self._shift[key] = int(uniform_below(1, b)[0]) + 1  # 1..b: never a no-op
        return self._shift[key]

    def __call__(self, im: ShareImage) -> ShareImage:
        vals = np.array(im.values, copy=True)
        h, w, c = vals.shape
        top = float(np.abs(vals).max()) + 1.0 if im.params.scheme == "msss" else 0.0
        if self.mode == "image":
            vals = _random_like(im, vals.shape, top).astype(vals.dtype)
        elif self.mode == "pixels":
            count = max(1, int(round(self.fraction * h * w)))
            idx = uniform_below(count, h * w)
            flat = vals.reshape(h * w, c)
            flat[idx] = _random_like(im, (count, c), top).astype(vals.dtype)
        else:
            s = self.shift_for(im)
            if im.params.scheme == "msss":
                vals = vals + s
            else:
                vals = (vals + s) % (_bound(im) + 1)
        return replace(im, values=np.ascontiguousarray(vals))
