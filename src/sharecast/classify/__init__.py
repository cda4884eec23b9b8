"""Pre-classification (owner side): gradients, transfer functions, Phong shading.

DESIGN §1 steps 2–5 (paper section 4.1, the pre ray-projection step)::

    from sharecast.classify import classify
    rgba = classify(volume, "ct-bone")               # preset mapped onto the volume's values
    rgba = classify(phantom, "colour-coded")         # lesion range from phantom.meta

Array layout as :class:`sharecast.volume.Volume`: ``[z, y, x]``; vector components last in
x, y, z order. Modules: ``_gradient`` (∇f, |∇f|, normals), ``_transfer`` (TransferFunction),
``_mapping`` (HU/MR presets onto other value ranges), ``_presets`` (Slicer presets, ct-skin,
colour-coded), ``_shading`` (Phong), ``_classify`` (the entry point), ``_errors`` (the
exception tree). Importing the package loads numpy only.

Public API (``__all__``):

* :func:`classify` — volume + transfer function → :class:`RGBAVolume` (shaded colours
  0..255 and opacities, the secrets the schemes share);
* :func:`classify_slabs` → :class:`SlabClassifier` — the same, slab by slab
  (:class:`ClassifiedSlab`, bounded memory; streamed sharing), :func:`opacity_u8` — the
  8-bit opacity a share volume carries, :func:`value_range` — min and max read by slabs;
* :class:`RGBAVolume` — the pre-classified volume;
* :class:`TransferFunction` — piecewise-linear colour, opacity and gradient opacity;
* :func:`get_preset`, :func:`list_presets` — the named transfer functions (``--preset``);
* :class:`Highlight` — a value range painted in one colour (``--highlight LO:HI[:COLOUR]``);
* :func:`value_mapping`, :class:`ValueMapping`, ``MAPPING_MODES`` — how a HU/MR preset is
  mapped onto a volume's values (``--mapping``; printed by ``sharecast info``);
* :class:`Phong` — the shading coefficients ``classify(..., phong=)`` takes;
* :func:`withhold`, :func:`apply_mask`, :func:`apply_crop`, :class:`CropBox` — share-time
  withholding (``--mask``, ``--crop``): voxels given zero opacity and colour, or cut away,
  before sharing (``_withhold``; SECURITY.md); :class:`WithheldSlabs` — the same slab by
  slab on a :class:`SlabClassifier` (streamed sharing), :func:`crop_origin` — the origin
  of a cropped grid;
* the error tree, below :class:`sharecast.SharecastError`: :class:`ClassifyError`,
  :class:`TransferFunctionError`, :class:`UnknownPresetError`, :class:`WithholdError`.
"""

from ._classify import (
    ClassifiedSlab,
    SlabClassifier,
    classify,
    classify_slabs,
    opacity_u8,
    value_range,
)
from ._errors import ClassifyError, TransferFunctionError, UnknownPresetError
from ._highlight import Highlight
from ._mapping import MODES as MAPPING_MODES
from ._mapping import ValueMapping, value_mapping
from ._presets import get_preset, list_presets
from ._shading import Phong
from ._transfer import TransferFunction
from ._types import RGBAVolume
from ._withhold import (
    CropBox,
    WithheldSlabs,
    WithholdError,
    apply_crop,
    apply_mask,
    crop_origin,
    withhold,
)

__all__ = [
    "ClassifiedSlab",
    "SlabClassifier",
    "classify_slabs",
    "opacity_u8",
    "value_range",
    "MAPPING_MODES",
    "ClassifyError",
    "CropBox",
    "Highlight",
    "Phong",
    "RGBAVolume",
    "TransferFunction",
    "TransferFunctionError",
    "UnknownPresetError",
    "WithheldSlabs",
    "WithholdError",
    "apply_crop",
    "apply_mask",
    "crop_origin",
    "classify",
    "ValueMapping",
    "get_preset",
    "list_presets",
    "value_mapping",
    "withhold",
]
