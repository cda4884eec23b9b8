"""What the evaluation measures and how hard: image sizes, runs, sweep points, data.

:meth:`EvalConfig.full` is what ``sharecast evaluate`` runs (well under 30 minutes on a
2-core machine); :meth:`EvalConfig.tiny` is the test's (the phantom at 32³, 64² images,
two sweep points).
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

#: (d, f) pairs of the SR-MPVR quality-vs-overhead sweep: every split of d + f into
#: 1 ≤ d ≤ 6, 1 ≤ f ≤ 8 for d + f in 3..10 and 12 (the paper plots the best PSNR at each
#: overhead, and the overhead depends on d + f only).
MPVR_SWEEP: tuple[tuple[int, int], ...] = tuple(
    (d, s - d) for s in (3, 4, 5, 6, 7, 8, 9, 10, 12) for d in range(1, 7) if 1 <= s - d <= 8
)
#: SR-RSS decimals g of the sweep (paper: g = 1; sharecast's default g = 2).
RSS_SWEEP: tuple[int, ...] = (0, 1, 2, 3)
#: Azimuths of the multi-view figure of the head (paper Fig. 8).
HEAD_VIEWS: tuple[float, ...] = (0.0, 60.0, 120.0, 180.0, 240.0, 300.0)


def default_data_dir() -> Path:
    """``$SHARECAST_DATA``, else ``../shared/data`` beside the repository (or the current
    folder), as the tests find it."""
    env = os.environ.get("SHARECAST_DATA")
    if env:
        return Path(env)
    candidates = [
        Path.cwd().parent / "shared" / "data",
        Path(__file__).resolve().parents[3].parent / "shared" / "data",
    ]
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[0]


@dataclass(frozen=True)
class EvalConfig:
    """Parameters of one evaluation run."""

    data_dir: Path = field(default_factory=default_data_dir)
    datasets: tuple[str, ...] = ("bucky", "ironprot", "cthead", "bonsai")
    force_phantom: bool = False  # use the phantom even where the data exists
    phantom_size: int = 128  # the fallback phantom's edge
    size: int = 512  # pictures, recovery timing, bytes, render timing
    sweep_size: int = 256  # quality-vs-overhead sweep
    view_size: int = 256  # the multi-view figure of the head
    runs: int = 7  # alternating timed runs of rendering
    recovery_runs: int = 21  # alternating timed runs of recovery (cheap, noisy)
    creation_runs: int = 3  # alternating timed runs of share creation
    warmup: int = 1
    mpvr_sweep: tuple[tuple[int, int], ...] = MPVR_SWEEP
    rss_sweep: tuple[int, ...] = RSS_SWEEP
    head_views: tuple[float, ...] = HEAD_VIEWS
    render_timing_datasets: tuple[str, ...] = ("cthead", "bonsai")
    vtk: bool = True  # compare against VTK's CPU ray caster when VTK is installed
    threads: int | None = None  # render engine threads (None: the engine's default)
    security_voxels: int = 1 << 18  # leakage sample (visible voxels drawn at random)
    security_permutations: int = 20  # permutation baseline of the MI estimates
    dpi: int = 140  # figure resolution (a 512² picture panel is shown at about 400 pixels)
    xray_datasets: tuple[str, ...] = ("cthead", "bonsai")  # the X-ray section, when present
    xray_size: int = 256  # its images
    xray_runs: int = 2  # its alternating timed runs
    gallery: bool = True  # the figure of every data set in the data folder
    gallery_size: int = 160
    jitter_size: int = 192  # the jitter before/after figure (MR head, CT head)

    @classmethod
    def full(cls, **kw: Any) -> EvalConfig:
        return cls(**kw)

    @classmethod
    def tiny(cls, **kw: Any) -> EvalConfig:
        """The test configuration: phantom 32³, 64² images, two sweep points."""
        base = cls(
            force_phantom=True,
            phantom_size=32,
            size=64,
            sweep_size=64,
            view_size=64,
            runs=2,
            recovery_runs=2,
            creation_runs=1,
            warmup=1,
            mpvr_sweep=((2, 3), (4, 6)),
            rss_sweep=(1, 2),
            head_views=(0.0, 180.0),
            dpi=72,
            security_voxels=1 << 12,
            security_permutations=5,
            xray_size=32,
            xray_runs=1,
            gallery_size=32,
            jitter_size=32,
        )
        return replace(base, **kw)

    def with_(self, **kw: Any) -> EvalConfig:
        return replace(self, **kw)

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["data_dir"] = str(self.data_dir)
        return d
