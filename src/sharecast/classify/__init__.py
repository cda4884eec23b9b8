"""Pre-classification (owner side): gradients, transfer functions, Phong shading.

DESIGN §1 steps 2–5 (paper section 4.1, the pre ray-projection step)::

    from sharecast.classify import classify
    rgba = classify(volume, "ct-bone")               # preset mapped onto the volume's values
    rgba = classify(phantom, "colour-coded")         # lesion range from phantom.meta

Array layout as :class:`sharecast.volume.Volume`: ``[z, y, x]``; vector components last in
x, y, z order. Modules: ``_gradient`` (∇f, |∇f|, normals), ``_transfer`` (TransferFunction),
``_mapping`` (HU/MR presets onto other value ranges), ``_presets`` (Slicer presets, ct-skin,
colour-coded), ``_shading`` (Phong), ``_classify`` (the entry point).
"""

from ._classify import DEFAULT_LIGHT, classify
from ._gradient import gradient, gradient_magnitude, normals
from ._mapping import HU_WINDOW, MR_WINDOW, ValueMapping, robust_range, value_mapping
from ._presets import LESION_OPACITY, LESION_RGB, get_preset, list_presets
from ._shading import Phong, shade, unit_light
from ._transfer import TransferFunction, TransferFunctionError
from ._types import RGBAVolume

__all__ = [
    "RGBAVolume",
    "classify",
    "DEFAULT_LIGHT",
    "gradient",
    "gradient_magnitude",
    "normals",
    "TransferFunction",
    "TransferFunctionError",
    "get_preset",
    "list_presets",
    "LESION_RGB",
    "LESION_OPACITY",
    "ValueMapping",
    "value_mapping",
    "robust_range",
    "HU_WINDOW",
    "MR_WINDOW",
    "Phong",
    "shade",
    "unit_light",
]
