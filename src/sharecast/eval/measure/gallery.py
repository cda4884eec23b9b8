"""The gallery: every data set of the shared data folder (``shared/data/README.md``),
rendered with the project's default view, each upright.

The raw files carry no patient orientation, so the view is the one ``sharecast render``
takes without ``--view``: the orbit of :func:`sharecast.render.orbit` at azimuth 30°,
elevation 15°, framed by :func:`sharecast.render.views.fit_camera` (the whole box). "Up" is
the data set's own up axis where it is known (the CT head's slices run top to bottom: −z;
the bonsai stands along +y), +z otherwise. Spacing as the README states it; the transfer
function is the evaluation's where the data set is one of its four, else a CT/MR preset
(uint8 data units read as HU by the CT presets, as for Bucky and IronProt; the tooth takes
``ct-aaa``, whose ramp starts above its background of about 75–80).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..results import Gallery, GalleryEntry


class GallerySet(NamedTuple):
    name: str
    file: str  # under the data folder (dims, dtype, endianness in the name)
    spacing: tuple[float, float, float]
    preset: str
    up: str


#: Every readable data set of ``shared/data/README.md``, in its order.
GALLERY: tuple[GallerySet, ...] = (
    GallerySet("bucky", "bucky/bucky_32x32x32_uint8.raw", (1, 1, 1), "ct-cardiac", "+z"),
    GallerySet("ironprot", "ironprot/ironprot_68x68x68_uint8.raw", (1, 1, 1), "ct-cardiac", "+z"),
    GallerySet("cthead", "cthead/cthead_256x256x113_uint16_be.raw.gz", (1, 1, 2), "ct-bone", "-z"),
    GallerySet("bonsai", "bonsai/bonsai_256x256x256_uint8.raw.gz", (1, 1, 1), "bonsai", "+y"),
    GallerySet("engine", "engine/engine_256x256x128_uint8.raw.gz", (1, 1, 1), "ct-cardiac", "+z"),
    GallerySet("tooth", "tooth/tooth_103x94x161_uint8.raw", (1, 1, 1), "ct-aaa", "+z"),
    GallerySet(
        "headsq", "headsq/headsq_quarter_64x64x93_int16_le.raw", (3.2, 3.2, 1.5), "ct-bone", "+z"
    ),
    GallerySet(
        "headmrvolume",
        "headmrvolume/headmrvolume_48x62x42_uint8.raw",
        (4, 4, 4),
        "mr-default",
        "+z",
    ),  # fmt: skip
    GallerySet("neghip", "neghip/neghip_64x64x64_uint8.raw", (1, 1, 1), "ct-cardiac", "+z"),
    GallerySet("nucleon", "nucleon/nucleon_41x41x41_uint8.raw", (1, 1, 1), "ct-cardiac", "+z"),
    GallerySet("fuel", "fuel/fuel_64x64x64_uint8.raw", (1, 1, 1), "ct-cardiac", "+z"),
    GallerySet(
        "hydrogen_atom",
        "hydrogen_atom/hydrogen_atom_128x128x128_uint8.raw",
        (1, 1, 1),
        "ct-cardiac",
        "+z",
    ),  # fmt: skip
)
AZIMUTH, ELEVATION = 30.0, 15.0


def image_key(name: str) -> str:
    return f"gallery/{name}"


def _render(s: GallerySet, data: Path, size: int) -> tuple[GalleryEntry, NDArray[np.uint8]]:
    from ...classify import classify
    from ...render import Geometry, PreparedOpacity, orbit, render
    from ...render.views import corners, fit_camera
    from ...volume import load_volume
    from ..datasets import BONSAI_TF

    t0 = time.perf_counter()
    vol = load_volume(data / s.file, spacing=s.spacing)
    rgba = classify(vol, BONSAI_TF if s.preset == "bonsai" else s.preset)
    g = Geometry.of(rgba)
    nz, ny, nx = g.shape
    orb = orbit(g.shape, g.spacing, g.origin, azimuth=AZIMUTH, elevation=ELEVATION,
                width=size, height=size, up=s.up)  # fmt: skip
    fwd, _, up = orb.basis()
    cam = fit_camera(
        corners((0, 0, 0), (nx - 1, ny - 1, nz - 1), g.spacing, g.origin),
        -fwd,
        up,
        width=size,
        height=size,
    )
    img = render(rgba, cam, prepared=PreparedOpacity.build(rgba.alpha, g))
    entry = GalleryEntry(
        s.name,
        s.file,
        (nx, ny, nz),
        str(vol.data.dtype),
        (float(vol.spacing[0]), float(vol.spacing[1]), float(vol.spacing[2])),
        s.preset,
        s.up,
        float((rgba.alpha > 0).mean()),
        time.perf_counter() - t0,
    )
    return entry, img.rgb


def gallery(data: Path, size: int) -> tuple[Gallery | None, dict[str, NDArray[np.uint8]]]:
    """Render every data set of :data:`GALLERY` found under ``data``; None when none is."""
    entries: list[GalleryEntry] = []
    missing: list[str] = []
    images: dict[str, NDArray[np.uint8]] = {}
    for s in GALLERY:
        if not (Path(data) / s.file).is_file():
            missing.append(s.name)
            continue
        entry, rgb = _render(s, Path(data), size)
        entries.append(entry)
        images[image_key(s.name)] = rgb
    if not entries:
        return None, images
    return Gallery(size, AZIMUTH, ELEVATION, tuple(entries), tuple(missing)), images
