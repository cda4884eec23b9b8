"""Everything the paper reports that the evaluation compares against, in one place.

Mohanty et al., *Secret sharing approach for secure cloud-based pre-classification volume
ray-casting* (``../shared/paper/``). Each constant says where in the paper it comes from;
nothing else in :mod:`sharecast.eval` types a paper figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final


@dataclass(frozen=True)
class PaperDataset:
    """One row of the paper's Table 1: dims (x, y, z), bits per voxel, size as printed."""

    name: str
    dims: tuple[int, int, int]
    bits: int
    size: str


#: Table 1 (section 7): the four data sets, keyed by the name of the data set standing in
#: for each here (``sharecast.eval.datasets.DATASETS``).
TABLE1: Final[dict[str, PaperDataset]] = {
    "bucky": PaperDataset("Bucky", (32, 32, 32), 8, "32.2 KB"),
    "ironprot": PaperDataset("IronProt", (68, 68, 68), 8, "307.3 KB"),
    "cthead": PaperDataset("Head", (256, 256, 124), 8, "7.8 MB"),
    "bonsai": PaperDataset("Foot", (256, 256, 256), 8, "16 MB"),
}

#: 7.2.1: recovery time of a 512×512 image from k shares, ms (Core 2 Quad 2.83 GHz).
RECOVER_MS: Final[dict[str, float]] = {"mpvr": 132.0, "msss": 29.0, "rss": 34.0}
#: 7.2.1: the image size and the machine of those times.
RECOVER_SIZE: Final[tuple[int, int]] = (512, 512)
RECOVER_MACHINE: Final[str] = "Core 2 Quad 2.83 GHz"

#: 7.2.2: b, the bits of one share value: ⌈log2 q⌉ for d = 4, f = 6 (SR-MPVR); float32
#: (SR-MSSS); ⌈log2(65536·10)⌉ for g = 1 (SR-RSS).
B: Final[dict[str, int]] = {"mpvr": 42, "msss": 32, "rss": 20}
#: 7.2.2: the data overheads ("approximately 11 times", "8 times", "twice").
OVERHEAD: Final[dict[str, float]] = {"mpvr": 11.0, "msss": 8.0, "rss": 2.0}

#: Table 2: the paper's qualitative rows per scheme, as printed.
TABLE2: Final[dict[str, dict[str, str]]] = {
    "security": {
        "mpvr": "Perfect security",
        "msss": "Some information loss",
        "rss": "More information loss than SR-MSSS",
    },
    "overhead": {
        "mpvr": "Dependent on rounding bits. Typically, High",
        "msss": "Moderate",
        "rss": "Dependent on rounding bits. Typically, Low",
    },
    "cost": {"mpvr": "High", "msss": "Low", "rss": "Moderate"},
    "quality": {"mpvr": "Lossy", "msss": "Lossless", "rss": "Lossy"},
}

#: Section 6.2 / Theorem 1: the paper's (d, f) for SR-MPVR.
DEFAULT_DF: Final[tuple[int, int]] = (4, 6)
#: Theorem 1: samples per ray covered by d = 4, f = 6 (error ≤ 1).
THEOREM1_SAMPLES: Final[int] = 7000
#: Section 7: the paper's premise on ray length ("no ray takes more than 700 samples").
RAY_SAMPLES_PREMISE: Final[int] = 700
#: 6.4.3: the decimals g the paper rounds SR-RSS share images to.
RSS_G: Final[int] = 1
#: 7.1.1: the paper's claim for SR-MSSS: T (eq. 20) exceeds this for a_i > 256, x < 5.
T_CLAIM: Final[int] = 256
