"""A picture of what a datacenter holds: a share image shown as colours.

SR-MPVR values are shown as ``255·C'_p / q`` per channel (uniform noise where the ray
hit anything), SR-MSSS values scaled by the image's maximum, SR-RSS's single channel as
grey. Pixels the ray missed are black in every scheme: the opacity (the shape) is
public, as the paper states.
"""

from __future__ import annotations

import numpy as np

from ._types import ShareImage


def share_preview(im: ShareImage) -> np.ndarray:
    """uint8 (H, W, 3) visualisation of a share image's colour values."""
    v = im.values.astype(np.float64)
    if im.params.scheme == "mpvr":
        out = v / im.params.q * 255.0
    else:
        top = float(v.max()) if v.size and v.max() > 0 else 1.0
        out = v / top * 255.0
    if out.shape[-1] == 1:
        out = np.repeat(out, 3, axis=-1)
    return np.clip(np.floor(out), 0, 255).astype(np.uint8)
