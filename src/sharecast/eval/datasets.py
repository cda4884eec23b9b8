"""The four data sets of the evaluation (paper Table 1), how they are read, classified and
viewed, with the phantom as the fallback where a file is absent.

=========  ==============  ======================================================
paper      here            why
=========  ==============  ======================================================
Head       cthead          UNC CT head 256×256×113 uint16 (the paper's is 256×256×124, 8 bit)
Foot       bonsai          not available; bonsai is 256³ uint8, the Foot's size
Bucky      bucky           the same C60 data set, 32³
IronProt   ironprot        the same iron protein, 68³
=========  ==============  ======================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ..classify import RGBAVolume, TransferFunction, classify
from ..render import Camera, Geometry, PreparedOpacity, RenderedImage, orbit, render
from ..volume import Volume, load_volume, shepp_logan_phantom
from .paper import TABLE1, PaperDataset

#: Bonsai (uint8, data units): leaves green and translucent, trunk brown, pot grey — the
#: transfer function of ``benchmarks/render_vs_vtk.py``.
BONSAI_TF = TransferFunction(
    color=(
        (0.0, 0.10, 0.35, 0.10),
        (50.0, 0.20, 0.60, 0.15),
        (90.0, 0.35, 0.70, 0.20),
        (120.0, 0.55, 0.35, 0.15),
        (200.0, 0.80, 0.60, 0.40),
        (255.0, 0.90, 0.90, 0.85),
    ),
    opacity=((0.0, 0.0), (40.0, 0.0), (60.0, 0.08), (100.0, 0.3), (140.0, 0.7), (255.0, 0.9)),
    units="data",
    name="bonsai",
)


@dataclass(frozen=True)
class DatasetSpec:
    """A shared data set, the paper's counterpart and how to classify and view it."""

    name: str
    file: str  # relative to the data folder
    dims: tuple[int, int, int]  # x, y, z
    dtype: str  # numpy dtype string, byte order included
    spacing: tuple[float, float, float]
    preset: str | TransferFunction
    azimuth: float
    elevation: float
    up: str
    note: str = ""

    @property
    def paper(self) -> PaperDataset:
        """The paper's Table 1 row this data set stands for."""
        return TABLE1[self.name]

    @property
    def paper_name(self) -> str:
        return self.paper.name

    @property
    def preset_name(self) -> str:
        return self.preset if isinstance(self.preset, str) else self.preset.name


DATASETS: dict[str, DatasetSpec] = {
    s.name: s
    for s in (
        DatasetSpec(
            "bucky",
            "bucky/bucky_32x32x32_uint8.raw",
            (32, 32, 32),
            "u1",
            (1.0, 1.0, 1.0),
            "ct-cardiac",
            30.0,
            15.0,
            "+z",
            "the paper's data set",
        ),
        DatasetSpec(
            "ironprot",
            "ironprot/ironprot_68x68x68_uint8.raw",
            (68, 68, 68),
            "u1",
            (1.0, 1.0, 1.0),
            "ct-cardiac",
            30.0,
            15.0,
            "+z",
            "the paper's data set",
        ),
        DatasetSpec(
            "cthead",
            "cthead/cthead_256x256x113_uint16_be.raw.gz",
            (256, 256, 113),
            ">u2",
            (1.0, 1.0, 2.0),
            "ct-bone",
            300.0,
            10.0,
            "-z",
            "UNC CT head for the paper's Head; spacing unknown, 1 1 2 as usually quoted",
        ),
        DatasetSpec(
            "bonsai",
            "bonsai/bonsai_256x256x256_uint8.raw.gz",
            (256, 256, 256),
            "u1",
            (1.0, 1.0, 1.0),
            BONSAI_TF,
            60.0,
            15.0,
            "+y",
            "the Foot is not available: bonsai has its size",
        ),
    )
}


@dataclass
class Dataset:
    """A loaded, pre-classified data set with its view and cached plain renders."""

    spec: DatasetSpec
    volume: Volume
    rgba: RGBAVolume
    path: Path | None  # the file read, None for the phantom
    fallback: str | None  # why the phantom stands in, or None
    _plain: dict[tuple[Camera, float | None], RenderedImage] = field(
        default_factory=dict, init=False, repr=False
    )

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def label(self) -> str:
        """``cthead (Head)`` or ``phantom 32³ (for Head)``."""
        if self.fallback:
            return f"phantom {self.volume.shape[0]}³ (for {self.spec.paper_name})"
        return f"{self.spec.name} ({self.spec.paper_name})"

    @property
    def short(self) -> str:
        """``cthead`` or ``phantom for Head`` (axis labels)."""
        return f"phantom for {self.spec.paper_name}" if self.fallback else self.spec.name

    @property
    def preset_name(self) -> str:
        return "colour-coded" if self.fallback else self.spec.preset_name

    @cached_property
    def geometry(self) -> Geometry:
        return Geometry.of(self.rgba)

    @cached_property
    def prepared(self) -> PreparedOpacity:
        return PreparedOpacity.build(self.rgba.alpha, self.geometry)

    def camera(
        self, size: int, *, azimuth: float | None = None, elevation: float | None = None
    ) -> Camera:
        """The data set's orbit view (its own azimuth, elevation and up axis)."""
        g = self.geometry
        up = "+z" if self.fallback else self.spec.up
        az = (30.0 if self.fallback else self.spec.azimuth) if azimuth is None else azimuth
        el = (15.0 if self.fallback else self.spec.elevation) if elevation is None else elevation
        return orbit(
            g.shape, g.spacing, g.origin, azimuth=az, elevation=el, width=size, height=size, up=up
        )

    def view_text(self, size: int, azimuth: float | None = None) -> str:
        """The view in words, for every measured number."""
        cam = self.camera(size, azimuth=azimuth)
        az = (30.0 if self.fallback else self.spec.azimuth) if azimuth is None else azimuth
        el = 15.0 if self.fallback else self.spec.elevation
        up = "+z" if self.fallback else self.spec.up
        return (
            f"orbit azimuth {az:g}°, elevation {el:g}°, up {up}, perspective "
            f"fov {cam.fov_y:g}°, {size}×{size}, step {self.geometry.default_step():g}"
        )

    def plain(self, camera: Camera, tau: float | None = None) -> RenderedImage:
        """The plain (conventional) render R(V) of a view; cached per camera and τ."""
        key = (camera, tau)
        cache = self._plain
        if key not in cache:
            if tau is None:
                cache[key] = render(self.rgba, camera, prepared=self.prepared)
            else:
                cache[key] = render(self.rgba, camera, prepared=self.prepared, tau=tau)
        return cache[key]

    def release(self) -> None:
        """Forget cached renders (memory)."""
        self._plain.clear()


def load_dataset(
    spec: DatasetSpec, data_dir: Path, *, force_phantom: bool = False, phantom_size: int = 128
) -> Dataset:
    """Read and classify a data set, or the phantom (colour-coded) where it is absent."""
    path = Path(data_dir) / spec.file
    reason = None
    if force_phantom:
        reason = "phantom requested (test configuration)"
    elif not path.exists():
        reason = f"data file not found: {path}"
    if reason is not None:
        vol = shepp_logan_phantom(phantom_size)
        return Dataset(spec, vol, classify(vol, "colour-coded"), None, reason)
    vol = load_volume(path, spacing=spec.spacing)
    want = np.dtype(spec.dtype)
    got = vol.data.dtype
    if vol.dims != spec.dims or (got.kind, got.itemsize) != (want.kind, want.itemsize):
        raise ValueError(
            f"{path}: read as {vol.dims} {got}, expected {spec.dims} {want} "
            f"(see the data folder's README.md)"
        )
    return Dataset(spec, vol, classify(vol, spec.preset), path, None)


def bits_per_voxel(vol: Volume) -> int:
    """Stored bits per voxel (the dtype's size)."""
    return int(vol.data.dtype.itemsize * 8)


def format_bytes(n: float) -> str:
    """Binary-prefixed size: 32.0 KiB, 7.1 MiB."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if abs(n) < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024.0
    return f"{n:.1f} GiB"  # pragma: no cover
