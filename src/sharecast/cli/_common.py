"""Options and helpers shared by the commands: volume input, camera, progress."""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterator
from contextlib import contextmanager

from ..render import Camera, Geometry, orbit
from ..volume import Volume, load_volume, shepp_logan_phantom


def add_volume_args(p: argparse.ArgumentParser, *, optional: bool = True) -> None:
    """VOLUME (file or DICOM folder; the embedded phantom when omitted) and raw options."""
    p.add_argument(
        "volume",
        nargs="?" if optional else None,
        default=None,
        help="volume file (raw[.gz], .nrrd, .nii[.gz], .npy/.npz, .vtk) or DICOM folder; "
        "omitted: the embedded Shepp-Logan head phantom",
    )
    g = p.add_argument_group("raw volumes (when neither a JSON sidecar nor the file name says)")
    g.add_argument("--dims", type=int, nargs=3, metavar=("NX", "NY", "NZ"))
    g.add_argument("--dtype", help="e.g. uint8, uint16, int16, float32")
    g.add_argument("--endian", choices=["little", "big"])
    g.add_argument("--spacing", type=float, nargs=3, metavar=("DX", "DY", "DZ"))
    p.add_argument(
        "--phantom-size", type=int, default=128, help="size of the embedded phantom (default 128)"
    )


def load_from_args(args: argparse.Namespace) -> Volume:
    """The volume named on the command line, or the phantom."""
    if args.volume is None:
        return shepp_logan_phantom(args.phantom_size)
    opts = {}
    for key in ("dims", "dtype", "endian", "spacing"):
        v = getattr(args, key, None)
        if v is not None:
            opts[key] = tuple(v) if isinstance(v, list) else v
    return load_volume(args.volume, **opts)


def add_view_args(p: argparse.ArgumentParser) -> None:
    """Orbit camera and image size."""
    g = p.add_argument_group("view")
    g.add_argument("--azimuth", type=float, default=30.0, help="degrees about +z (default 30)")
    g.add_argument("--elevation", type=float, default=15.0, help="degrees (default 15)")
    g.add_argument("--zoom", type=float, default=1.0, help="1 = whole volume fits (default)")
    g.add_argument(
        "--size",
        type=int,
        nargs="+",
        default=[512],
        metavar="N",
        help="image size: N (square) or W H (default 512)",
    )
    g.add_argument("--projection", choices=["perspective", "parallel"], default="perspective")
    g.add_argument("--fov", type=float, default=30.0, help="vertical field of view, degrees")
    g.add_argument(
        "--up",
        default="+z",
        choices=["+x", "-x", "+y", "-y", "+z", "-z"],
        help="volume axis shown upwards (default +z; -z for stacks that run "
        "from the top of the head down, like the UNC CT head: write --up=-z)",
    )
    g.add_argument(
        "--step",
        type=float,
        default=None,
        help="sampling step in world units (default: the smallest spacing)",
    )


def image_size(args: argparse.Namespace) -> tuple[int, int]:
    """(width, height) from ``--size``."""
    s = args.size
    if len(s) == 1:
        w = h = s[0]
    elif len(s) == 2:
        w, h = s
    else:
        raise ValueError("--size takes N or W H")
    if not (1 <= w <= 8192 and 1 <= h <= 8192):
        raise ValueError(f"image size must be 1..8192 pixels per side, got {w}x{h}")
    return w, h


def camera_from_args(args: argparse.Namespace, geom: Geometry) -> Camera:
    """The orbit camera the view options describe."""
    w, h = image_size(args)
    return orbit(
        geom.shape,
        geom.spacing,
        geom.origin,
        azimuth=args.azimuth,
        elevation=args.elevation,
        zoom=args.zoom,
        width=w,
        height=h,
        projection=args.projection,
        fov_y=args.fov,
        up=args.up,
    )


@contextmanager
def progress_bar(description: str, *, total: float = 1.0) -> Iterator:
    """A rich progress bar; yields ``update(fraction)``."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        transient=False,
    ) as prog:
        task = prog.add_task(description, total=total)

        def update(fraction: float) -> None:
            prog.update(task, completed=min(max(fraction, 0.0), 1.0) * total)

        yield update
        prog.update(task, completed=total)


class Timer:
    """``with Timer() as t: ...; t.ms``."""

    def __enter__(self) -> Timer:
        self._t = time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        self.ms = (time.perf_counter() - self._t) * 1000.0
