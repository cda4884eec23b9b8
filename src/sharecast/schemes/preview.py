"""A picture of what a datacenter holds: a share image shown as colours.

Each scheme draws its own (:meth:`sharecast.schemes.Scheme.preview`): SR-MPVR values as
``255·C'_p / q`` per channel (uniform noise where the ray hit anything), SR-MSSS values
scaled by the image's maximum, SR-RSS's single channel as grey. Pixels the ray missed are
black in every scheme: the opacity (the shape) is public, as the paper states.
"""

from __future__ import annotations

import numpy as np

from ._registry import get_scheme
from ._types import ShareImage


def share_preview(im: ShareImage) -> np.ndarray:
    """uint8 (H, W, 3) visualisation of a share image's colour values."""
    return get_scheme(im.params.scheme).preview(im)
