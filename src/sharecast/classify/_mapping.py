"""Mapping a preset's value axis (HU or Slicer's MR scale) onto a volume's own values.

A preset is written in Hounsfield units (CT) or in Slicer's MR scale; a volume may store
something else (uint8 rescaled CT, unsigned 12-bit CT, arbitrary MR intensities). The map is
affine, ``v_data = scale · v_preset + offset`` (``scale > 0``), chosen by :func:`value_mapping`.

Modes (``mode="auto"`` picks one by the rules below; any can be forced by name):

``"identity"``  ``v_data = v_HU``.
``"offset"``    ``v_data = v_HU + 1024``: unsigned CT storage with DICOM's usual
                RescaleIntercept of −1024 (air ≈ 0, water ≈ 1024).
``"linear"``    the preset's reference window is stretched linearly onto the data's robust
                range ``[p_lo, p_hi]`` = the 0.1th and 99.9th percentiles of the values
                (min/max if those coincide): window ``[−1000, 3000]`` for HU presets,
                ``[0, 1024]`` for MR presets.

``"auto"`` for an **HU** preset, in this order:

1. ``volume.meta["units"]`` is ``"HU"`` (any case, also "hounsfield") → identity;
2. ``meta["units"]`` is something else → linear (the values are not HU);
3. no units, and the data go below −100 (signed CT) → identity;
4. no units, integer data in ``0..4095`` with a maximum above 255 (12-bit CT stored
   unsigned, e.g. the UNC CT head, values 0..3272) → offset;
5. otherwise (uint8 data such as bucky, bonsai, engine; floats; unknown) → linear.

``"auto"`` for an **MR** preset: identity if ``meta["units"]`` is ``"MR"``, otherwise linear
(MR intensities have no absolute scale). ``"data"`` presets are never mapped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..volume import Volume
from ._errors import ClassifyError

__all__ = ["ValueMapping", "value_mapping", "robust_range", "HU_WINDOW", "MR_WINDOW", "MODES"]

#: Reference windows stretched onto the data range in ``"linear"`` mode.
HU_WINDOW = (-1000.0, 3000.0)
MR_WINDOW = (0.0, 1024.0)
MODES = ("auto", "identity", "offset", "linear")
_HU_NAMES = {"hu", "hounsfield", "hounsfield unit", "hounsfield units"}
_SAMPLE = 1 << 21  # at most this many voxels feed the percentiles (a fixed stride)


@dataclass(frozen=True)
class ValueMapping:
    """``v_data = scale · v_preset + offset``, with the mode and the reason it was chosen."""

    scale: float
    offset: float
    mode: str
    reason: str

    def __call__(self, v: np.ndarray | float) -> np.ndarray | float:
        return self.scale * v + self.offset


def robust_range(data: np.ndarray) -> tuple[float, float]:
    """``(p0.1, p99.9)`` percentiles of the values (of a fixed-stride sample for big volumes).

    Falls back to ``(min, max)`` when they coincide and to ``(v, v + 1)`` for constant data.
    """
    if data.size == 0:
        raise ClassifyError("cannot take the value range of an empty volume")
    step = max(1, data.size // _SAMPLE)
    if data.flags.c_contiguous:
        sample = data.reshape(-1)[::step]
    else:  # e.g. a reversed view of a memory-mapped volume: no copy of the whole
        sample = data[np.unravel_index(np.arange(0, data.size, step), data.shape)]
    lo, hi = (float(p) for p in np.percentile(sample, [0.1, 99.9]))
    if hi <= lo:
        lo, hi = float(data.min()), float(data.max())
    if hi <= lo:
        hi = lo + 1.0
    return lo, hi


def _linear(data: np.ndarray, window: tuple[float, float], why: str) -> ValueMapping:
    lo, hi = robust_range(data)
    scale = (hi - lo) / (window[1] - window[0])
    return ValueMapping(
        scale,
        lo - scale * window[0],
        "linear",
        f"{why}: window [{window[0]:g}, {window[1]:g}] -> data [{lo:g}, {hi:g}]",
    )


def value_mapping(volume: Volume, units: str, mode: str = "auto") -> ValueMapping:
    """Choose the affine map from a preset's ``units`` onto ``volume``'s values (see module doc)."""
    if mode not in MODES:
        raise ClassifyError(f"mapping mode must be one of {MODES}, got {mode!r}")
    if units == "data":
        if mode not in ("auto", "identity"):
            raise ClassifyError(f"a transfer function in data units cannot be mapped with {mode!r}")
        return ValueMapping(1.0, 0.0, "identity", "transfer function is in data units")
    if units not in ("HU", "MR"):
        raise ClassifyError(f"unknown preset units {units!r}")
    data = volume.data
    window = HU_WINDOW if units == "HU" else MR_WINDOW
    if mode == "identity":
        return ValueMapping(1.0, 0.0, "identity", "forced")
    if mode == "offset":
        return ValueMapping(1.0, 1024.0, "offset", "forced")
    if mode == "linear":
        return _linear(data, window, "forced")
    meta_units = volume.meta.get("units") if isinstance(volume.meta, dict) else None
    tag = str(meta_units).strip().lower() if meta_units is not None else None
    if units == "MR":
        if tag == "mr":
            return ValueMapping(1.0, 0.0, "identity", "meta units are MR")
        return _linear(data, window, "MR intensities have no absolute scale")
    if tag in _HU_NAMES:
        return ValueMapping(1.0, 0.0, "identity", "meta units are HU")
    if tag is not None:
        return _linear(data, window, f"meta units are {meta_units!r}, not HU")
    if data.size == 0:
        raise ClassifyError("cannot map a preset onto an empty volume")
    vmin, vmax = float(data.min()), float(data.max())
    if vmin < -100:
        return ValueMapping(1.0, 0.0, "identity", f"signed data down to {vmin:g}: taken as HU")
    if np.issubdtype(data.dtype, np.integer) and vmin >= 0 and 255 < vmax <= 4095:
        return ValueMapping(
            1.0,
            1024.0,
            "offset",
            f"integer data in 0..{vmax:g}: taken as unsigned 12-bit CT (HU + 1024)",
        )
    return _linear(data, window, f"{data.dtype} data in [{vmin:g}, {vmax:g}] without units")
