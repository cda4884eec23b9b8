"""Highlights: a value range drawn in one distinct colour over any preset (``--highlight``).

The colour-coded idea (paper section 5: confidential information coded by colour) on real
data: ``Highlight(lo, hi, rgb, opacity)`` paints the values ``[lo, hi]`` — in the
**volume's own values**, after the preset has been mapped onto them — with colour ``rgb``
and opacity ``opacity`` by :meth:`TransferFunction.with_range` (linear ramps of
``min(1e-3·span, (hi − lo)/4)`` on either side, gradient weight 0 inside so the region is
solid, not only its surface). The colour, like every colour, is secret: it is shared;
the opacity is public, as always.

Text form (the command line): ``LO:HI[:COLOUR]`` with COLOUR a name
(:data:`COLOUR_NAMES`) or ``#rrggbb``; default magenta. Negative bounds need ``=``:
``--highlight=-100:50:red``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._errors import TransferFunctionError

__all__ = ["COLOUR_NAMES", "DEFAULT_HIGHLIGHT_OPACITY", "Highlight", "parse_colour"]

#: Named highlight colours, 0..1.
COLOUR_NAMES: dict[str, tuple[float, float, float]] = {
    "magenta": (1.0, 0.0, 1.0),
    "red": (1.0, 0.0, 0.0),
    "green": (0.0, 1.0, 0.0),
    "blue": (0.0, 0.0, 1.0),
    "yellow": (1.0, 1.0, 0.0),
    "cyan": (0.0, 1.0, 1.0),
    "orange": (1.0, 0.5, 0.0),
    "white": (1.0, 1.0, 1.0),
}
DEFAULT_HIGHLIGHT_OPACITY = 0.85


def parse_colour(text: str) -> tuple[float, float, float]:
    """A colour name of :data:`COLOUR_NAMES` or ``#rrggbb`` → ``(r, g, b)`` in 0..1."""
    s = text.strip().lower()
    if s in COLOUR_NAMES:
        return COLOUR_NAMES[s]
    if len(s) == 7 and s.startswith("#"):
        try:
            r, g, b = (int(s[i : i + 2], 16) / 255.0 for i in (1, 3, 5))
            return (r, g, b)
        except ValueError:
            pass
    raise TransferFunctionError(
        f"unknown colour {text!r}: use {', '.join(COLOUR_NAMES)} or #rrggbb"
    )


@dataclass(frozen=True)
class Highlight:
    """Paint ``[lo, hi]`` (volume values) with ``rgb`` (0..1) and ``opacity``."""

    lo: float
    hi: float
    rgb: tuple[float, float, float] = COLOUR_NAMES["magenta"]
    opacity: float = DEFAULT_HIGHLIGHT_OPACITY

    def __post_init__(self) -> None:
        lo, hi = float(self.lo), float(self.hi)
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
            raise TransferFunctionError(f"highlight range must be finite, lo <= hi: {lo}:{hi}")
        if not 0.0 <= float(self.opacity) <= 1.0:
            raise TransferFunctionError(f"highlight opacity must be in [0, 1], got {self.opacity}")
        rgb = tuple(float(c) for c in self.rgb)
        if len(rgb) != 3 or not all(0.0 <= c <= 1.0 for c in rgb):
            raise TransferFunctionError(f"highlight colour must be 3 values in 0..1, got {rgb}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "rgb", rgb)

    @classmethod
    def parse(cls, text: str) -> Highlight:
        """``"LO:HI"`` or ``"LO:HI:COLOUR"``."""
        parts = text.split(":")
        if len(parts) not in (2, 3):
            raise TransferFunctionError(f"--highlight takes LO:HI[:COLOUR], got {text!r}")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise TransferFunctionError(
                f"--highlight: LO and HI must be numbers, got {text!r}"
            ) from None
        rgb = parse_colour(parts[2]) if len(parts) == 3 else COLOUR_NAMES["magenta"]
        return cls(lo, hi, rgb)
