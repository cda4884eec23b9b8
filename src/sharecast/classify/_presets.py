"""Transfer-function presets: 3D Slicer's volume-rendering presets, a skin preset and a
colour-coded preset that paints a lesion.

Slicer presets
    Control points copied from 3D Slicer's
    ``Modules/Loadable/VolumeRendering/Resources/presets.xml`` (repository Slicer/Slicer,
    BSD-style Slicer licence; the attributes ``scalarOpacity``, ``colorTransfer`` and
    ``gradientOpacity`` of each ``VolumeProperty``, in VTK's ``"n x y …"`` form). CT presets
    are in Hounsfield units, MR presets in Slicer's MR scale (0..1024). Every gradient
    opacity in that file is 1 everywhere, so none of these presets modulates by gradient.
    Slicer's material settings (ambient, diffuse, specular) are not taken over: shading is
    :class:`sharecast.classify.Phong`'s. Slicer's ``CT-MIP`` and ``MR-MIP`` are **not**
    offered (:data:`WITHDRAWN`): they are meant for a maximum-intensity projection, and a
    MIP of secret colours cannot be computed from shares — the maximum along a ray is not
    a linear function of the colour values, while the datacenters can only form linear
    combinations (the compositing sum) of their Shamir shares, which reveal nothing about
    which value is larger. Under sharecast's compositing those presets were ordinary
    (and misleadingly named) opaque white compositing. ``--highlight`` paints a value
    range instead.

``ct-skin`` (not in Slicer's file)
    An opaque skin surface: opacity ramps from 0 at −600 HU to 0.9 at −300 HU (the air/skin
    partial-volume transition is centred near −500 HU) and stays there; flesh colour
    (240, 184, 160)/255 — VTK's Medical4 example — up to 150 HU, ivory (255, 255, 240)/255
    from 400 HU. Transparent air has the flesh colour too, so interpolating it with skin does
    not darken the surface.

``colour-coded`` (alias ``lesion``)
    The head seen through, in HU: skin as a faint *surface* — opacity 0 at −600, 0.12 from
    −500 to 60, 0 again from 100, multiplied by a gradient opacity that is 0 below 20 HU/mm
    and 1 above 100 HU/mm (gradient weight 1 up to 100 HU, 0 from 300 HU), so the
    homogeneous brain and CSF stay clear; bone faint ivory (opacity 0.08 from 700 HU, no
    gradient term, so a skull a few voxels thick still shows what lies behind it); and the
    lesion value range painted saturated magenta (255, 0, 255) with opacity 0.85 and no
    gradient modulation — the confidential, colour-coded information. The range comes from
    ``lesion_range=`` or ``volume.meta["lesion_range"]`` and is in the **volume's own
    values** (the Shepp–Logan phantom's values are HU); it is painted by
    :meth:`TransferFunction.with_range` after the head part has been mapped onto the data.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace

from ..volume import Volume
from ._errors import TransferFunctionError, UnknownPresetError
from ._highlight import Highlight
from ._mapping import value_mapping
from ._transfer import TransferFunction

__all__ = ["get_preset", "list_presets", "LESION_RGB", "LESION_OPACITY", "WITHDRAWN"]

_SLICER = "3D Slicer presets.xml (Slicer/Slicer Modules/Loadable/VolumeRendering/Resources)"

# name: (scalarOpacity, colorTransfer, gradientOpacity, units) — verbatim numbers from Slicer.
_SLICER_PRESETS: dict[str, tuple[str, str, str, str]] = {
    "CT-AAA": (
        "12 -3024 0 143.556 0 166.222 0.686275 214.389 0.696078 419.736 0.833333 3071 0.803922",
        "24 -3024 0 0 0 143.556 0.615686 0.356863 0.184314 166.222 0.882353 0.603922 0.290196"
        " 214.389 1 1 1 419.736 1 0.937033 0.954531 3071 0.827451 0.658824 1",
        "4 0 1 255 1",
        "HU",
    ),
    "CT-Bone": (
        "8 -3024 0 -16.4458 0 641.385 0.715686 3071 0.705882",
        "16 -3024 0 0 0 -16.4458 0.729412 0.254902 0.301961 641.385 0.905882 0.815686 0.552941"
        " 3071 1 1 1",
        "4 0 1 255 1",
        "HU",
    ),
    "CT-Bones": (
        "8 -1000 0 152.19 0 278.93 0.190476 952 0.2",
        "20 -1000 0.3 0.3 1 -488 0.3 1 0.3 463.28 1 0 0 659.15 1 0.912535 0.0374849 953 1 0.3 0.3",
        "4 0 1 985.12 1",
        "HU",
    ),
    "CT-Cardiac": (
        "12 -3024 0 -77.6875 0 94.9518 0.285714 179.052 0.553571 260.439 0.848214 3071 0.875",
        "24 -3024 0 0 0 -77.6875 0.54902 0.25098 0.14902 94.9518 0.882353 0.603922 0.290196"
        " 179.052 1 0.937033 0.954531 260.439 0.615686 0 0 3071 0.827451 0.658824 1",
        "4 0 1 255 1",
        "HU",
    ),
    "CT-Chest-Contrast-Enhanced": (
        "10 -3024 0 67.0106 0 251.105 0.446429 439.291 0.625 3071 0.616071",
        "20 -3024 0 0 0 67.0106 0.54902 0.25098 0.14902 251.105 0.882353 0.603922 0.290196"
        " 439.291 1 0.937033 0.954531 3071 0.827451 0.658824 1",
        "4 0 1 255 1",
        "HU",
    ),
    "CT-Lung": (
        "12 -1000 0 -600 0 -599 0.15 -400 0.15 -399 0 2952 0",
        "24 -1000 0.3 0.3 1 -600 0 0 1 -530 0.134704 0.781726 0.0724558 -460 0.929244 1"
        " 0.109473 -400 0.888889 0.254949 0.0240258 2952 1 0.3 0.3",
        "6 0 1 985.12 1 988 1",
        "HU",
    ),
    "CT-Muscle": (
        "10 -3024 0 -155.407 0 217.641 0.676471 419.736 0.833333 3071 0.803922",
        "20 -3024 0 0 0 -155.407 0.54902 0.25098 0.14902 217.641 0.882353 0.603922 0.290196"
        " 419.736 1 0.937033 0.954531 3071 0.827451 0.658824 1",
        "4 0 1 255 1",
        "HU",
    ),
    "CT-Soft-Tissue": (
        "10 -2048 0 -167.01 0 -160 1 240 1 3661 1",
        "20 -2048 0 0 0 -167.01 0 0 0 -160 0.0556356 0.0556356 0.0556356 240 1 1 1 3661 1 1 1",
        "4 0 1 255 1",
        "HU",
    ),
    "MR-Angio": (
        "12 -2048 0 151.354 0 158.279 0.4375 190.112 0.580357 200.873 0.732143 3661 0.741071",
        "24 -2048 0 0 0 151.354 0 0 0 158.279 0.74902 0.376471 0 190.112 1 0.866667 0.733333"
        " 200.873 0.937255 0.937255 0.937255 3661 1 1 1",
        "4 0 1 255 1",
        "MR",
    ),
    "MR-Default": (
        "12 0 0 20 0 40 0.15 120 0.3 220 0.375 1024 0.5",
        "24 0 0 0 0 20 0.168627 0 0 40 0.403922 0.145098 0.0784314 120 0.780392 0.607843"
        " 0.380392 220 0.847059 0.835294 0.788235 1024 1 1 1",
        "4 0 1 255 1",
        "MR",
    ),
    "MR-T2-Brain": (
        "10 0 0 36.05 0 218.302 0.171429 412.406 1 641 1",
        "16 0 0 0 0 98.7223 0.956863 0.839216 0.192157 412.406 0 0.592157 0.807843 641 1 1 1",
        "4 0 1 160.25 1",
        "MR",
    ),
}

_FLESH = (240 / 255, 184 / 255, 160 / 255)
_IVORY = (1.0, 1.0, 240 / 255)
#: The lesion's colour (saturated magenta) and opacity in the colour-coded preset.
LESION_RGB = (1.0, 0.0, 1.0)
LESION_OPACITY = 0.85

_CT_SKIN = TransferFunction(
    color=((-3024, *_FLESH), (150, *_FLESH), (400, *_IVORY), (3071, *_IVORY)),
    opacity=((-3024, 0.0), (-600, 0.0), (-300, 0.9), (3071, 0.9)),
    units="HU",
    name="ct-skin",
    description="sharecast's own; colours from VTK Medical4",
)

_HEAD = TransferFunction(
    color=((-3024, *_FLESH), (150, *_FLESH), (500, *_IVORY), (3071, *_IVORY)),
    opacity=(
        (-3024, 0.0),
        (-600, 0.0),
        (-500, 0.12),
        (60, 0.12),
        (100, 0.0),
        (300, 0.0),
        (700, 0.08),
        (3071, 0.08),
    ),
    gradient_opacity=((0.0, 0.0), (20.0, 0.0), (100.0, 1.0)),
    gradient_weight=((-3024, 1.0), (100, 1.0), (300, 0.0), (3071, 0.0)),
    units="HU",
    name="colour-coded",
    description="sharecast's colour-coded head: faint skin surface and bone, lesion painted",
)

#: Preset names that are refused, with the reason (see the module docstring).
WITHDRAWN = {
    "ct-mip": "maximum-intensity projection",
    "mr-mip": "maximum-intensity projection",
}
_MIP_WHY = (
    "is a maximum-intensity-projection preset, and a MIP of secret colours cannot be "
    "computed from shares (the maximum is not a linear function of Shamir shares); use a "
    "compositing preset, e.g. ct-bone, and --highlight LO:HI[:COLOUR] to mark a value range"
)

_ALIASES = {"lesion": "colour-coded", "color-coded": "colour-coded", "colour_coded": "colour-coded"}


def _canonical(name: str) -> str:
    key = name.strip().lower().replace("_", "-").replace(" ", "-")
    return _ALIASES.get(key, key)


def _slicer(name: str) -> TransferFunction:
    so, ct, go, units = _SLICER_PRESETS[name]
    return TransferFunction.from_slicer(
        so, ct, go, units=units, name=name.lower(), description=f"{name} from {_SLICER}"
    )


_BUILTIN: dict[str, TransferFunction] = {n.lower(): _slicer(n) for n in _SLICER_PRESETS}
_BUILTIN["ct-skin"] = _CT_SKIN
_BUILTIN["colour-coded"] = _HEAD


def list_presets() -> list[str]:
    """Names :func:`get_preset` accepts (lower case; also ``lesion``, ``color-coded``)."""
    return sorted(_BUILTIN)


def get_preset(
    name: str,
    volume: Volume | None = None,
    *,
    mapping: str = "auto",
    lesion_range: Sequence[float] | None = None,
    highlight: Sequence[Highlight] = (),
) -> TransferFunction:
    """A preset by name (case-insensitive; Slicer's own names such as ``"CT-Bone"`` work).

    Args:
        name: one of :func:`list_presets`, an alias, or the path of a JSON file written by
            :meth:`TransferFunction.save` (``*.json``).
        volume: if given, the preset is mapped onto its values (:func:`value_mapping`) and
            comes back in ``"data"`` units; without it, in the preset's own units.
        mapping: ``"auto"``, ``"identity"``, ``"offset"`` or ``"linear"``.
        lesion_range: ``(lo, hi)`` for ``colour-coded``, in the volume's values (in the
            preset's HU when ``volume`` is None); default ``volume.meta["lesion_range"]``.
        highlight: value ranges painted over the (mapped) preset, in the volume's values
            (:class:`~sharecast.classify.Highlight`), in order (a later one wins).
    """
    if name.lower().endswith(".json") and os.path.isfile(name):
        tf = TransferFunction.load(name)
    else:
        key = _canonical(name)
        if key in WITHDRAWN:
            raise UnknownPresetError(f"preset {name!r} {_MIP_WHY}")
        if key not in _BUILTIN:
            raise UnknownPresetError(
                f"unknown preset {name!r}; choose one of {list_presets()} "
                "(or 'lesion'), or give a .json file"
            )
        tf = _BUILTIN[key]
    mapped = tf
    if volume is not None and tf.units != "data":
        m = value_mapping(volume, tf.units, mapping)
        mapped = tf.remapped(m.scale, m.offset)
        mapped = replace(mapped, description=f"{tf.description}; mapped: {m.mode} ({m.reason})")
    if tf.name != "colour-coded":
        if lesion_range is not None:
            raise TransferFunctionError(
                f"--lesion-range (lesion_range=) applies to 'colour-coded', not {name!r}"
            )
        return apply_highlights(mapped, highlight)
    if lesion_range is None:
        meta = volume.meta if volume is not None else {}
        lesion_range = meta.get("lesion_range") if isinstance(meta, dict) else None
    if lesion_range is None:
        raise TransferFunctionError(
            "the colour-coded preset needs the value range to paint: give --lesion-range LO HI "
            "(lesion_range=(lo, hi) in Python) or a volume whose meta has 'lesion_range'"
        )
    try:
        lo, hi = (float(v) for v in lesion_range)
    except (TypeError, ValueError):
        raise TransferFunctionError(
            f"lesion_range must be two numbers (lo, hi), got {lesion_range!r}"
        ) from None
    return apply_highlights(mapped.with_range(lo, hi, LESION_RGB, LESION_OPACITY), highlight)


def apply_highlights(tf: TransferFunction, highlight: Sequence[Highlight]) -> TransferFunction:
    """``tf`` with each highlight's range painted (:meth:`TransferFunction.with_range`)."""
    for h in highlight:
        tf = tf.with_range(h.lo, h.hi, h.rgb, h.opacity)
    return tf
