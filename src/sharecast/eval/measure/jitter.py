"""The before/after of the per-pixel ray-start offset (``ViewOptions.jitter``).

A fixed ray start puts sample i of every ray at the same distance i·step from the eye, so
sample shells are concentric spheres: on smooth surfaces seen obliquely they show up as
wood-grain rings and moiré. The default jitter starts the ray of pixel (c, r) at
j(c, r)·step, j a hash of the pixel index (public), so the same points are sampled by the
plain renderer and every share renderer and recovery stays exact.

Per row (MR head and CT head at the default step, the smallest spacing; the CT head again
at step 3, a coarse interactive step): jitter off | jitter on | a 3× zoom of the centre of
each. :func:`jitter` measures it for the report, :func:`..report.gallery.jitter_canvas`
draws the figure
(``benchmarks/jitter_before_after.py`` draws the same figure at a larger size).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..results import JitterComparison, JitterRow

RGB = NDArray[np.uint8]

#: name: (file under the data folder, load options, preset, azimuth, elevation, up)
CASES: dict[str, tuple[str, dict[str, Any], str, float, float, str]] = {
    "headmrvolume": (
        "headmrvolume/headmrvolume_48x62x42_uint8.raw",
        {},
        "mr-default",
        30.0,
        10.0,
        "+z",
    ),
    "cthead": (
        "cthead/cthead_256x256x113_uint16_be.raw.gz",
        {"spacing": (1.0, 1.0, 2.0)},
        "ct-skin",
        35.0,
        20.0,
        "-z",
    ),
}
#: the step of each row (world units; None: the smallest spacing): the CT head also at a
#: coarse step of 3, as a fast interactive frame would use, where the rings are plain
ROWS: tuple[tuple[str, float | None], ...] = (
    ("headmrvolume", None),
    ("cthead", None),
    ("cthead", 3.0),
)


def render_pair(name: str, data: Path, size: int, step: float | None) -> tuple[RGB, RGB]:
    """Data set ``name`` rendered at ``size``² with jitter off and on (the same camera)."""
    from ...classify import classify
    from ...render import Geometry, PreparedOpacity, ViewOptions, orbit, render
    from ...volume import load_volume

    f, opts, preset, az, el, up = CASES[name]
    vol = load_volume(Path(data) / f, **opts)
    rgba = classify(vol, preset)
    g = Geometry.of(rgba)
    cam = orbit(
        g.shape, g.spacing, g.origin, azimuth=az, elevation=el, width=size, height=size, up=up
    )
    prep = PreparedOpacity.build(rgba.alpha, g)
    off = render(rgba, cam, step=step, prepared=prep, options=ViewOptions(jitter=False))
    on = render(rgba, cam, step=step, prepared=prep)
    return off.rgb, on.rgb


def row_label(name: str, step: float | None) -> str:
    return f"{name}, step {step:g}" if step else f"{name}, default step"


def image_key(name: str, step: float | None, which: str) -> str:
    """The key of one rendered image in the evaluation's image mapping."""
    return f"jitter/{name}/{step or 'default'}/{which}"


def jitter(
    data: Path, size: int, names: Sequence[str] = tuple(CASES)
) -> tuple[JitterComparison | None, dict[str, RGB]]:
    """Render every row of :data:`ROWS` whose file is present; None when none is."""
    rows: list[JitterRow] = []
    images: dict[str, RGB] = {}
    missing = [n for n in names if not (Path(data) / CASES[n][0]).is_file()]
    for name, step in ROWS:
        if name not in names or name in missing:
            continue
        off, on = render_pair(name, data, size, step)
        diff = np.abs(off.astype(np.int16) - on.astype(np.int16))
        rows.append(
            JitterRow(
                name,
                step,
                row_label(name, step),
                float(np.any(diff > 0, axis=-1).mean()),
                float(diff.mean()),
                int(diff.max()),
            )
        )
        images[image_key(name, step, "off")] = off
        images[image_key(name, step, "on")] = on
    if not rows:
        return None, images
    return JitterComparison(size, tuple(rows), tuple(missing)), images
