"""Pre-classification (owner side): gradients, transfer functions, Phong shading."""

from ._types import RGBAVolume

__all__ = ["RGBAVolume"]
