"""The evaluation's typed results: what :mod:`sharecast.eval.measure` returns and
:mod:`sharecast.eval.report` renders.

Every class is a frozen dataclass of typed fields; ``results.json`` is written from a
:class:`Results` by :func:`to_jsonable`, the one conversion path (dataclasses field by
field, or their ``to_dict`` where they add derived figures; tuples to lists; mapping keys
to strings, a share pair (x_i, x_j) as "x_i,x_j"; an infinite float, e.g. the PSNR of
identical images, to ``null``).
Per-scheme mappings are keyed by the scheme's name (``"mpvr"``, ``"msss"``, ``"rss"``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .config import EvalConfig
from .environment import Environment
from .guessing import GuessCount
from .metrics import ImageQuality
from .overhead import FrameBytes
from .sweep import SweepPoint
from .timing import Timing
from .xray import XRayMeasurement

Json = None | bool | int | float | str | list["Json"] | dict[str, "Json"]


def to_jsonable(obj: object) -> Json:
    """Plain JSON values of a result tree (see the module docstring)."""
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    if isinstance(obj, float):
        return None if math.isinf(obj) else obj
    if isinstance(obj, Path):
        return str(obj)
    to_dict = getattr(obj, "to_dict", None)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        if callable(to_dict):
            return to_jsonable(to_dict())
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {_key(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    item = getattr(obj, "item", None)  # numpy scalars
    if callable(item):
        return to_jsonable(item())
    tolist = getattr(obj, "tolist", None)
    if callable(tolist):
        return to_jsonable(tolist())
    return str(obj)


def _key(k: object) -> str:
    """A mapping key as JSON: a share pair (4, 5) as "4,5", anything else by str()."""
    if isinstance(k, tuple):
        return ",".join(str(v) for v in k)
    return str(k)


# -- section 1: data sets -------------------------------------------------------------------


@dataclass(frozen=True)
class DatasetInfo:
    """One data set as read and classified (Table 1's row here)."""

    name: str
    label: str
    short: str
    paper_name: str
    file: str
    fallback: str | None  # why the phantom stands in, or None
    dims: tuple[int, int, int]  # x, y, z
    dtype: str
    bits_per_voxel: int
    bytes: int
    value_range: tuple[float, float]
    spacing: tuple[float, ...]
    preset: str
    opaque_voxels: float  # fraction with opacity > 0
    rgba_bytes: int
    note: str
    step: float
    max_samples_per_ray: int


# -- section 2: pictures --------------------------------------------------------------------


@dataclass(frozen=True)
class SchemeQuality:
    """One scheme at its default parameters on one data set's main view."""

    scheme: str
    params: str
    k: int
    n: int
    from_k: ImageQuality  # shares 1..k, no verification
    from_n: ImageQuality  # all n, verified
    verified: bool
    summary: str


@dataclass(frozen=True)
class PicturesOfDataset:
    name: str
    label: str
    view: str
    schemes: dict[str, SchemeQuality]


@dataclass(frozen=True)
class Views:
    """The multi-view figure of the head (paper Fig. 8)."""

    dataset: str
    azimuths: tuple[float, ...]
    view: str


# -- section 3: tampering -------------------------------------------------------------------


@dataclass(frozen=True)
class Verdict:
    """What sharecast's verified recovery from all n said."""

    tampered: bool
    verified: bool
    corrected: bool
    named: tuple[int, ...]
    unresolved: int
    summary: str
    verdict: str


@dataclass(frozen=True)
class TamperCase:
    """One scheme, one tampering case: the paper's k-subset check and sharecast's."""

    subsets: int
    distinct_images: int
    detected_by_subsets: bool
    first_subset: tuple[int, ...]
    first_subset_quality: ImageQuality
    sharecast: Verdict
    sharecast_quality: ImageQuality


@dataclass(frozen=True)
class Tampering:
    dataset: str
    view: str
    delta: tuple[int, int, int]
    region: tuple[int, int, int, int]  # row start, row stop, column start, column stop
    schemes: dict[str, dict[str, TamperCase]]  # scheme → case ("none", "one", …) → result


# -- section 4: quality against overhead ----------------------------------------------------


@dataclass(frozen=True)
class MpvrCheck:
    """The (1, 1) shortcut of the sweep checked against real shares."""

    d: int
    f: int
    shares: str
    identical: bool


@dataclass(frozen=True)
class QualitySweep:
    """Quality against overhead on one data set (paper Fig. 10)."""

    name: str
    label: str
    view: str
    mpvr: tuple[SweepPoint, ...]
    mpvr_best: tuple[SweepPoint, ...]  # the best (d, f) at each overhead
    mpvr_checks: tuple[MpvrCheck, ...]
    rss: tuple[SweepPoint, ...]
    msss: tuple[SweepPoint, ...]

    def mpvr_at(self, d: int, f: int) -> SweepPoint | None:
        return next(
            (p for p in self.mpvr if p.setting.get("d") == d and p.setting.get("f") == f), None
        )


# -- section 5: cost ------------------------------------------------------------------------


@dataclass(frozen=True)
class SchemeCreation:
    scheme: str
    timing: Timing
    params: str
    share_volume_bytes: int
    bytes_per_voxel: float
    n: int
    #: one share file as ``sharecast share`` writes it (streamed, sparse: present bricks
    #: only, 8-bit opacity), its brick edge, and the public count of voxels with opacity > 0
    sparse_bytes: int | None = None
    sparse_brick: int | None = None
    nonzero_voxels: int | None = None

    @property
    def bytes_per_nonzero_voxel(self) -> float | None:
        """Sparse share-file bytes per voxel with opacity > 0 (one datacenter)."""
        if self.sparse_bytes is None or not self.nonzero_voxels:
            return None
        return self.sparse_bytes / self.nonzero_voxels


@dataclass(frozen=True)
class Creation:
    """Share creation on one data set (alternating runs over the schemes)."""

    name: str
    label: str
    short: str
    voxels: int
    how: str
    schemes: dict[str, SchemeCreation]


@dataclass(frozen=True)
class VtkImageCheck:
    mean_abs_diff: float
    max_abs_diff: int
    pixels_off_by_more_than_16: float


@dataclass(frozen=True)
class VtkComparison:
    version: str
    window: str
    mapper: str
    image_check: VtkImageCheck
    ratio: dict[str, float]  # candidate → median / VTK median


@dataclass(frozen=True)
class RenderTiming:
    """Datacenter render time per scheme against the plain renderer (the anchor) and VTK."""

    name: str
    label: str
    short: str
    view: str
    threads: int
    how: str
    timings: dict[str, Timing]  # "plain", the schemes, "vtk"
    vtk: VtkComparison | None
    vtk_missing: str | None  # why there is no VTK comparison


@dataclass(frozen=True)
class SchemeRecovery:
    scheme: str
    k: int
    n: int
    from_k: Timing
    verified_n: Timing


@dataclass(frozen=True)
class RecoveryTiming:
    label: str
    view: str
    size: tuple[int, int]
    how: str
    schemes: dict[str, SchemeRecovery]


@dataclass(frozen=True)
class SchemeBytes:
    params: str
    fast: FrameBytes  # the k images a client needs, opacity once
    verify: FrameBytes  # all n images, each with its opacity


@dataclass(frozen=True)
class FrameBytesOfView:
    label: str
    size: tuple[int, int]
    schemes: dict[str, SchemeBytes]


@dataclass(frozen=True)
class Cost:
    creation: dict[str, Creation] = field(default_factory=dict)
    render: dict[str, RenderTiming] = field(default_factory=dict)
    recovery: RecoveryTiming | None = None
    bytes: FrameBytesOfView | None = None


# -- section 6: security --------------------------------------------------------------------


@dataclass(frozen=True)
class Uniformity:
    """χ² test of one SR-MPVR share volume on [0, q)."""

    stat: float
    p: float


@dataclass(frozen=True)
class LeakageRow:
    """Leakage of share x of one scheme about one colour channel (bits)."""

    channel: str
    mi_bits: float
    baseline_bits: float
    baseline_std: float
    z: float
    exact_bits: float
    secret_entropy_bits: float
    guess_success: float
    prior_success: float
    mi_residue_bits: float | None = None  # SR-MSSS: (bin, share mod x)
    residue_baseline_bits: float | None = None

    @property
    def excess_bits(self) -> float:
        return self.mi_bits - self.baseline_bits

    @property
    def residue_excess_bits(self) -> float | None:
        if self.mi_residue_bits is None or self.residue_baseline_bits is None:
            return None
        return self.mi_residue_bits - self.residue_baseline_bits


@dataclass(frozen=True)
class AttackResult:
    """The two-datacenter SR-RSS attack, one adversary model (fractions of voxels)."""

    exact: float
    within: dict[int, float]  # tolerance → fraction with every channel within it
    certain: float
    channel_certain: tuple[float, float, float]
    truth_consistent: float
    median_candidates: float
    mean_log2_candidates: float
    voxels: int


@dataclass(frozen=True)
class AttackModes:
    blind: AttackResult
    coherent: AttackResult
    palette: AttackResult


@dataclass(frozen=True)
class OpacityStats:
    nonzero_fraction: float
    opaque_fraction: float
    mean: float


@dataclass(frozen=True)
class SecurityNumbers:
    """Everything :func:`sharecast.eval.security.measure_security` measured (numbers)."""

    voxels: int
    visible_fraction: float
    region: str
    measured_voxels: int
    bins: int
    permutations: int
    uniformity: dict[int, Uniformity]  # share x → χ²
    leakage: dict[str, dict[int, tuple[LeakageRow, ...]]]  # scheme → x → R, G, B
    rss_whole_colour_exact_bits: dict[int, float]  # share x → bits
    t_table: tuple[GuessCount, ...]
    rss_attack: dict[tuple[int, int], AttackModes]  # (x_i, x_j) → the three adversaries
    opacity: OpacityStats
    summary: dict[str, str]  # scheme → one line

    @property
    def max_x(self) -> int:
        return max(self.rss_whole_colour_exact_bits)


@dataclass(frozen=True)
class BruteForceChecks:
    """eq. 20 and the guessing figures against enumeration, on small cases."""

    eq20_cases: int
    eq20_mismatches: tuple[tuple[int, int, int], ...]  # (k, x, share)
    guess_cases: int
    guess_mismatches: tuple[tuple[int, tuple[int, int], int], ...]  # (k, range, x)
    eq20_shares_below: int
    guess_setups: tuple[tuple[int, tuple[int, int], int], ...]  # (k, range, max colour)


@dataclass(frozen=True)
class Security:
    dataset: str
    view: str
    numbers: SecurityNumbers
    checks: BruteForceChecks
    opacity_images_identical: bool
    opacity_equals_plain: bool


# -- section 8: the fully hidden mode (X-ray) ---------------------------------------------
# XRayMeasurement (sharecast.eval.xray): one data set's error, bound, uniformity, bits per
# pixel and render times.

# -- section 9: the gallery and the jitter before/after -------------------------------------


@dataclass(frozen=True)
class GalleryEntry:
    """One data set of the shared folder rendered with the default view."""

    name: str
    file: str
    dims: tuple[int, int, int]  # x, y, z
    dtype: str
    spacing: tuple[float, float, float]  # x, y, z
    preset: str
    up: str
    opaque_voxels: float  # fraction with opacity > 0
    seconds: float  # load, classify and render


@dataclass(frozen=True)
class Gallery:
    size: int
    azimuth: float
    elevation: float
    entries: tuple[GalleryEntry, ...]
    missing: tuple[str, ...]  # data sets of the README whose file is absent


@dataclass(frozen=True)
class JitterRow:
    """One data set and step rendered with a fixed ray start and with the jitter."""

    name: str
    step: float | None  # None: the default step
    label: str
    changed_pixels: float  # fraction of pixels whose colour differs
    mean_abs_diff: float  # per channel, 0–255
    max_abs_diff: int


@dataclass(frozen=True)
class JitterComparison:
    size: int
    rows: tuple[JitterRow, ...]
    missing: tuple[str, ...]


# -- the whole run --------------------------------------------------------------------------


@dataclass(frozen=True)
class Results:
    """One evaluation run: every number of REPORT.md (``results.json``)."""

    config: EvalConfig
    environment: Environment
    head: str  # the data set standing for the paper's Head
    datasets: dict[str, DatasetInfo]
    pictures: dict[str, PicturesOfDataset]
    views: Views | None
    tampering: Tampering | None
    quality: dict[str, QualitySweep]
    cost: Cost
    security: Security | None
    elapsed_s: float
    load_at_end: tuple[float, float, float] | None
    xray: tuple[XRayMeasurement, ...] | None = None  # None: not measured
    xray_missing: str | None = None  # why not, or which data sets were absent
    gallery: Gallery | None = None
    jitter: JitterComparison | None = None
