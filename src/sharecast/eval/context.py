"""State shared by the measurements while a run goes (not part of the results).

``images`` holds the arrays the figures are drawn from; ``shares`` and ``share_images``
hold the current data set's share volumes and main-view share images (released before the
next data set, so peak memory stays one data set).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..schemes import ShareImage, ShareVolume
from .config import EvalConfig
from .progress import Reporter


@dataclass
class Context:
    config: EvalConfig
    rep: Reporter
    head: str  # the data set standing for the paper's Head
    images: dict[str, np.ndarray] = field(default_factory=dict)
    shares: dict[str, list[ShareVolume]] = field(default_factory=dict)
    share_images: dict[str, list[ShareImage]] = field(default_factory=dict)

    def release(self) -> None:
        """Drop the current data set's shares and share images."""
        self.shares.clear()
        self.share_images.clear()
