"""State shared by the evaluation's sections while it runs.

``results`` is the JSON tree written to ``results.json`` (every number in the report comes
from it); ``images`` holds the arrays the figures are drawn from; ``shares`` and
``share_images`` hold the current data set's share volumes and main-view share images
(released before the next data set, so peak memory stays one data set).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..schemes import ShareImage, ShareVolume
from .config import EvalConfig
from .progress import Reporter


@dataclass
class Context:
    config: EvalConfig
    out: Path
    rep: Reporter
    head: str  # the data set standing for the paper's Head
    results: dict = field(default_factory=dict)
    images: dict[str, np.ndarray] = field(default_factory=dict)
    figures: dict[str, Path] = field(default_factory=dict)
    shares: dict[str, list[ShareVolume]] = field(default_factory=dict)
    share_images: dict[str, list[ShareImage]] = field(default_factory=dict)

    def section(self, name: str) -> dict:
        """The results subtree of one section (created on first use)."""
        return self.results.setdefault(name, {})

    def figure_path(self, name: str) -> Path:
        return self.out / name

    def release(self) -> None:
        """Drop the current data set's shares and share images."""
        self.shares.clear()
        self.share_images.clear()
