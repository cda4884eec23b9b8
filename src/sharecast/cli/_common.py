"""Options and helpers shared by the commands: volume input, camera, progress, errors.

Nothing here imports more than the standard library and :mod:`sharecast.errors` at module
level: the command modules are imported to build ``sharecast --help``, and each command
imports the layers it needs (render, schemes, net ...) when it runs.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import SharecastError

if TYPE_CHECKING:
    from ..render import Camera, Geometry
    from ..volume import Volume

__all__ = [
    "Command",
    "Handler",
    "Timer",
    "UsageError",
    "add_view_args",
    "add_volume_args",
    "blame_options",
    "camera_from_args",
    "check_background",
    "image_size",
    "load_from_args",
    "positive_float",
    "progress_bar",
]

#: A command's handler: the parsed arguments in, the exit status out.
Handler = Callable[[argparse.Namespace], int]


class UsageError(SharecastError, ValueError):
    """Command-line options that cannot work (the message names the option)."""


@dataclass(frozen=True)
class Command:
    """One sub-command: its name and one-line help (all ``sharecast --help`` needs), and
    ``configure``, which adds its arguments and handler to its parser. ``configure`` runs
    only for the command being run, so it may import what the arguments need (scheme
    names, defaults of the renderer)."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]


@contextmanager
def blame_options(flags: str) -> Iterator[None]:
    """Report a plain ``ValueError`` raised while a library checks values taken from
    ``flags`` as a :class:`UsageError` naming them (errors of sharecast pass unchanged)."""
    try:
        yield
    except SharecastError:
        raise
    except ValueError as exc:
        raise UsageError(f"{flags}: {exc}") from exc


def positive_float(text: str) -> float:
    """``argparse`` type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return v


def add_volume_args(p: argparse.ArgumentParser, *, optional: bool = True) -> None:
    """VOLUME (file or DICOM folder; the embedded phantom when omitted) and reader options."""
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
    g.add_argument("--header-bytes", type=int, metavar="N", help="bytes to skip before the data")
    g = p.add_argument_group("other formats")
    g.add_argument("--key", metavar="NAME", help=".npz: the array that holds the volume")
    g.add_argument(
        "--series-uid", metavar="UID", help="DICOM: the series to read from a folder of several"
    )
    g.add_argument(
        "--allow-nonuniform",
        action="store_true",
        help="DICOM: accept uneven slice steps (uses their mean)",
    )
    p.add_argument(
        "--phantom-size", type=int, default=128, help="size of the embedded phantom (default 128)"
    )


#: Reader options of :func:`sharecast.volume.load_volume`, by ``argparse`` destination.
_READER_OPTIONS = ("dims", "dtype", "endian", "spacing", "header_bytes", "key", "series_uid")


def load_from_args(args: argparse.Namespace) -> Volume:
    """The volume named on the command line, or the phantom."""
    from ..volume import load_volume, shepp_logan_phantom

    if args.volume is None:
        return shepp_logan_phantom(args.phantom_size)
    opts: dict[str, Any] = {}
    for key in _READER_OPTIONS:
        v = getattr(args, key, None)
        if v is not None:
            opts[key] = tuple(v) if isinstance(v, list) else v
    if getattr(args, "allow_nonuniform", False):
        opts["allow_nonuniform"] = True
    return load_volume(args.volume, **opts)


def add_view_args(p: argparse.ArgumentParser) -> None:
    """Orbit camera and image size."""
    g = p.add_argument_group("view")
    g.add_argument("--azimuth", type=float, default=30.0, help="degrees about +z (default 30)")
    g.add_argument("--elevation", type=float, default=15.0, help="degrees (default 15)")
    g.add_argument(
        "--zoom", type=positive_float, default=1.0, help="1 = whole volume fits (default)"
    )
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
        type=positive_float,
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
        raise UsageError("--size takes N or W H")
    if not (1 <= w <= 8192 and 1 <= h <= 8192):
        raise UsageError(f"--size: image size must be 1..8192 pixels per side, got {w}x{h}")
    return int(w), int(h)


def camera_from_args(args: argparse.Namespace, geom: Geometry) -> Camera:
    """The orbit camera the view options describe."""
    from ..render import orbit

    w, h = image_size(args)
    with blame_options("view options (--azimuth, --elevation, --zoom, --fov, --up)"):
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


def check_background(spec: str | None) -> None:
    """Fail early (before any rendering) on a ``--background`` colour that cannot work."""
    if spec is None:
        return
    import numpy as np

    from ..render import over_background

    with blame_options("--background"):
        over_background(np.zeros((1, 1, 3), np.uint8), np.zeros((1, 1), np.float32), spec)


@contextmanager
def progress_bar(description: str, *, total: float = 1.0) -> Iterator[Callable[[float], None]]:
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

    ms: float = 0.0

    def __enter__(self) -> Timer:
        self._t = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.ms = (time.perf_counter() - self._t) * 1000.0
