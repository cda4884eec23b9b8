"""Options and helpers shared by the commands: volume input, camera, progress, errors.

Nothing here imports more than the standard library and :mod:`sharecast.errors` at module
level: the command modules are imported to build ``sharecast --help``, and each command
imports the layers it needs (render, schemes, net ...) when it runs.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import SharecastError

if TYPE_CHECKING:
    from ..render import Camera, Geometry, ViewOptions
    from ..volume import Volume

__all__ = [
    "IMAGE_EXTENSIONS",
    "NAMED_VIEWS",
    "Command",
    "Handler",
    "Timer",
    "UsageError",
    "add_image_args",
    "add_view_args",
    "add_volume_args",
    "blame_options",
    "camera_from_args",
    "options_from_args",
    "parse_view_controls",
    "warn_if_blank",
    "check_background",
    "check_image_path",
    "image_size",
    "load_from_args",
    "positive_float",
    "progress_bar",
    "refuse_image_extension",
    "write_image",
]

#: ``--view`` names (``sharecast.render.views.NAMED_VIEWS``; repeated here so that building
#: the parser imports no renderer).
NAMED_VIEWS = ("anterior", "posterior", "left", "right", "superior", "inferior")
#: File extensions Pillow writes as pictures; a share image file must not use one.
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff", ".webp")
_NO_ALPHA = (".jpg", ".jpeg", ".bmp")

#: A command's handler: the parsed arguments in, the exit status out.
Handler = Callable[[argparse.Namespace], int]


class UsageError(SharecastError, ValueError):
    """Command-line options that cannot work (the message names the option)."""


_RANDOM_ID_RE = re.compile(r"[0-9a-f]{32}")


def random_volume_id(given: str | None) -> str:
    """The volume id for ``--volume-id``: random (128 bits) unless one is given, and a given
    one must have the random form (32 lower-case hex digits, as an earlier publish printed,
    for ``--replace``). An owner-chosen name is refused: every datacenter would store and
    log it, and a name is how patient data leaks (``DOE_JOHN_MRN0012345``)."""
    import secrets

    if given is None:
        return secrets.token_hex(16)
    if not _RANDOM_ID_RE.fullmatch(given):
        raise UsageError(
            "--volume-id takes only a random id (32 lower-case hex digits, as a publish "
            "printed or its manifest holds); leave it out for a new random one and put a "
            "human name in --label (kept in the signed manifest only)"
        )
    return given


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
        help="volume file (raw[.gz], .nrrd/.nhdr, .nii[.gz], .mha/.mhd, .vti, .vtk, .npy/.npz) "
        "or DICOM folder; omitted: the embedded Shepp-Logan head phantom",
    )
    g = p.add_argument_group("raw volumes (when neither a JSON sidecar nor the file name says)")
    g.add_argument("--dims", type=int, nargs=3, metavar=("NX", "NY", "NZ"))
    g.add_argument("--dtype", help="e.g. uint8, uint16, int16, float32")
    g.add_argument("--endian", choices=["little", "big"])
    g.add_argument("--spacing", type=float, nargs=3, metavar=("DX", "DY", "DZ"))
    g.add_argument("--header-bytes", type=int, metavar="N", help="bytes to skip before the data")
    g = p.add_argument_group("other formats")
    g.add_argument(
        "--npz-key",
        metavar="NAME",
        help=".npz: the array that holds the volume (not --key: that names a private key file)",
    )
    g.add_argument(
        "--series-uid", metavar="UID", help="DICOM: the series to read from a folder of several"
    )
    g.add_argument(
        "--allow-nonuniform",
        action="store_true",
        help="DICOM: accept uneven slice steps (a missing slice) and resample the stack "
        "linearly to uniform steps, with a warning",
    )
    p.add_argument(
        "--phantom-size", type=int, default=128, help="size of the embedded phantom (default 128)"
    )


#: Reader options of :func:`sharecast.volume.load_volume`, by ``argparse`` destination.
_READER_OPTIONS = {
    "dims": "dims",
    "dtype": "dtype",
    "endian": "endian",
    "spacing": "spacing",
    "header_bytes": "header_bytes",
    "npz_key": "key",
    "series_uid": "series_uid",
}


def load_from_args(
    args: argparse.Namespace, *, for_rendering: bool = True, lazy: bool = False
) -> Volume:
    """The volume named on the command line, or the phantom; ``for_rendering`` makes it
    right-handed (:func:`sharecast.volume.orientation.right_handed`: the same patient
    geometry, index axis x reversed when the file's direction is a reflection) so that
    patient-space views are cameras. A resampled DICOM series prints its warning on
    stderr."""
    import warnings

    from ..volume import load_volume, shepp_logan_phantom
    from ..volume.errors import NonUniformSpacingWarning
    from ..volume.orientation import right_handed

    if args.volume is None:
        return shepp_logan_phantom(args.phantom_size)
    opts: dict[str, Any] = {}
    for dest, key in _READER_OPTIONS.items():
        v = getattr(args, dest, None)
        if v is not None:
            opts[key] = tuple(v) if isinstance(v, list) else v
    if getattr(args, "allow_nonuniform", False):
        opts["allow_nonuniform"] = True
    if lazy:  # memory-mapped where the format allows (``sharecast share``, streamed)
        opts["lazy"] = True
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonUniformSpacingWarning)
        vol = load_volume(args.volume, **opts)
    for w in caught:
        if issubclass(w.category, NonUniformSpacingWarning):
            print(f"warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return right_handed(vol) if for_rendering else vol


def add_view_args(p: argparse.ArgumentParser) -> None:
    """Camera (a named patient view or an orbit), framing and image size."""
    g = p.add_argument_group(
        "view",
        "A volume whose file states its orientation (NIfTI, DICOM, NRRD with a patient "
        "space, MetaImage, VTI with Direction) is seen in patient space: --view names the "
        "side the eye is on (default anterior, the patient's head up and left on the image's "
        "right), --azimuth/--elevation turn it. Other volumes orbit the volume axes (--up).",
    )
    g.add_argument(
        "--view",
        choices=NAMED_VIEWS,
        default=None,
        help="patient side to look from (default: anterior for oriented volumes; for a volume "
        "without orientation its index axes are taken as LPS)",
    )
    g.add_argument(
        "--azimuth",
        type=float,
        default=None,
        help="degrees about the view's up axis (default 0 with a view; 30 for the orbit)",
    )
    g.add_argument(
        "--elevation",
        type=float,
        default=None,
        help="degrees towards the view's up axis (default 0 with a view; 15 for the orbit)",
    )
    g.add_argument(
        "--zoom",
        type=positive_float,
        default=1.0,
        help="1 = what --fit frames fills 90%% of the image (default)",
    )
    g.add_argument(
        "--fit",
        choices=["opaque", "volume"],
        default="opaque",
        help="frame the bounds of the voxels with opacity > 0 (default; public data) or the "
        "whole volume box",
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
        default=None,
        choices=["+x", "-x", "+y", "-y", "+z", "-z"],
        help="orbit about this volume axis, shown upwards, ignoring the file's orientation "
        "(default +z for volumes without orientation; not with --view)",
    )
    g.add_argument(
        "--step",
        type=positive_float,
        default=None,
        help="sampling step in world units (default: the smallest spacing)",
    )
    c = p.add_argument_group(
        "view-time controls",
        "Public, applied identically by the plain and every share renderer: a change needs "
        "no re-sharing and no upload. Crop boxes and clip planes are in patient space, mm "
        "(LPS, or RAS with --space RAS; `sharecast info` prints the patient bounds), "
        "converted through the volume's voxel-to-patient transform.",
    )
    c.add_argument(
        "--view-crop",
        default=None,
        metavar="X0:X1,Y0:Y1,Z0:Z1",
        help="render only inside this patient-space box, mm (unlike the share-time --crop, "
        "nothing is withheld: the datacenters hold the whole volume)",
    )
    c.add_argument(
        "--view-crop-ijk",
        default=None,
        metavar="I0:I1,J0:J1,K0:K1",
        help="render only inside this box of voxel indices (the file's own index axes)",
    )
    c.add_argument(
        "--clip",
        action="append",
        default=[],
        metavar="PX,PY,PZ:NX,NY,NZ",
        help="keep the patient half-space (p - point).normal >= 0 (mm); up to six in all "
        "(an oblique crop box uses one per face it cuts)",
    )
    c.add_argument(
        "--space",
        type=str.upper,
        choices=["LPS", "RAS"],
        default="LPS",
        help="patient frame of --view-crop and --clip: LPS (DICOM, ITK; default) or RAS "
        "(NIfTI, 3D Slicer's coordinates)",
    )
    c.add_argument(
        "--opacity-scale",
        type=float,
        default=1.0,
        metavar="S",
        help="multiply the sample opacity by S (more or less transparent; default 1)",
    )
    c.add_argument(
        "--opacity-curve",
        default=None,
        metavar="A:G,...",
        help="map sample opacity A to G, piecewise linear from 0:0 to 1:G (e.g. 0:0,0.3:0,1:1)",
    )
    c.add_argument(
        "--no-jitter",
        action="store_true",
        help="fixed ray start (the per-pixel start offset that removes rings is on by default)",
    )
    c.add_argument(
        "--interactive",
        action="store_true",
        help="VTK's early termination (remaining transparency < 255/32768): faster frames",
    )


def add_image_args(p: argparse.ArgumentParser, *, default: str | None, marker: bool = True) -> None:
    """``-o`` picture (PNG, JPEG ...), ``--background``, ``--transparent`` and (with
    ``marker``) ``--orientation-marker``: the one image convention of every command that
    writes a picture. ``default=None`` makes ``-o`` required."""
    g = p.add_argument_group("picture")
    g.add_argument(
        "-o",
        "--output",
        default=default,
        required=default is None,
        help="picture to write: .png, .jpg, .tif, .webp ..."
        + (f" (default {default})" if default else ""),
    )
    g.add_argument(
        "--background",
        default="black",
        help="colour under the image: black (default), white, grey or #rrggbb",
    )
    g.add_argument(
        "--transparent",
        action="store_true",
        help="write RGBA with a transparent background instead (PNG, TIFF, WebP)",
    )
    if marker:
        g.add_argument(
            "--orientation-marker",
            action="store_true",
            help="draw the patient letters (L/R, A/P, S/I) at the image edges",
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


def parse_view_controls(
    args: argparse.Namespace,
) -> tuple[Any, Any, tuple[Any, ...]]:
    """``(crop, crop_ijk, clip)`` parsed from ``--view-crop``, ``--view-crop-ijk`` and
    ``--clip`` (syntax and empty bounds only: no volume needed, so a command calls it before
    reading anything). Raises :class:`UsageError`."""
    from ..render import ClipPlane, ViewOptions
    from ..render.options import parse_crop

    flags = "view-time controls (--view-crop, --view-crop-ijk, --clip, --space)"
    crop_text = getattr(args, "view_crop", None)
    ijk_text = getattr(args, "view_crop_ijk", None)
    with blame_options(flags):
        if crop_text and ijk_text:
            raise UsageError("--view-crop (patient mm) and --view-crop-ijk (voxels): give one")
        try:
            crop = parse_crop(crop_text) if crop_text else None
            ijk = parse_crop(ijk_text) if ijk_text else None
            for box, flag in ((crop, "--view-crop"), (ijk, "--view-crop-ijk")):
                if box is not None:
                    try:
                        ViewOptions(crop=box)
                    except ValueError as exc:
                        raise ValueError(f"{flag}: {exc}") from None
            clip = tuple(ClipPlane.parse(t) for t in getattr(args, "clip", []))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    return crop, ijk, clip


def options_from_args(
    args: argparse.Namespace, *, preset: str = "", frame: Any = None, x_reversed: bool = False
) -> ViewOptions:
    """The :class:`~sharecast.render.ViewOptions` the view-time controls describe, in the
    grid frame of ``frame`` (:class:`~sharecast.render.patient.PatientFrame`: the rendered
    volume's public geometry and direction): ``--view-crop`` and ``--clip`` are patient
    space (``--space``), ``--view-crop-ijk`` voxel indices of the file (``x_reversed``: the
    rendered volume's index x was reversed, ``meta["index_x_reversed"]``). ``frame`` None:
    no crop or clip may be given."""
    from ..render import INTERACTIVE_TAU, ViewOptions
    from ..render.options import parse_curve
    from ..render.patient import index_crop_options, kept_region, patient_options

    crop, ijk, clip = parse_view_controls(args)
    flags = "view-time controls (--view-crop, --clip, --opacity-scale, --opacity-curve)"
    with blame_options(flags):
        try:
            base = ViewOptions(
                opacity_scale=args.opacity_scale,
                opacity_curve=parse_curve(args.opacity_curve) if args.opacity_curve else (),
                jitter=not args.no_jitter,
                tau=INTERACTIVE_TAU if args.interactive else None,
                preset=preset,
            )
            if crop is None and ijk is None and not clip:
                return base
            if frame is None:
                raise ValueError("this command cannot place a crop box or clip plane")
            if ijk is not None:
                base = index_crop_options(frame, ijk, base=base, x_reversed=x_reversed)
            if crop is None and not clip:
                return base
            opts = patient_options(
                frame, crop=crop, clip=clip, space=getattr(args, "space", "LPS"), base=base
            )
            if ijk is not None:  # both: the voxel box and the patient planes
                opts = opts.with_(crop=_intersect(base.crop, opts.crop))
                if kept_region(frame, opts) is None:
                    raise ValueError("--view-crop-ijk with --view-crop/--clip keeps nothing")
            return opts
        except ValueError as exc:
            raise UsageError(str(exc)) from None


def _intersect(a: Any, b: Any) -> Any:
    if a is None or b is None:
        return a if b is None else b
    lo = [max(a[i], b[i]) for i in (0, 2, 4)]
    hi = [min(a[i + 1], b[i + 1]) for i in (0, 2, 4)]
    if any(h < lo_ for lo_, h in zip(lo, hi, strict=True)):
        raise ValueError("--view-crop-ijk and --view-crop keep nothing in common")
    return (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])


def warn_if_blank(opts: ViewOptions, alpha: Any) -> None:
    """A warning on stderr when a crop or clip was given and the image is blank (nothing
    opaque inside the kept region): the render is still written."""
    import numpy as np

    if (opts.crop is not None or opts.clip) and not np.any(np.asarray(alpha) > 0):
        print(
            "warning: the image is blank: nothing opaque lies inside the crop box / clip "
            "planes (check them against the patient bounds `sharecast info` prints)",
            file=sys.stderr,
        )


def camera_from_args(
    args: argparse.Namespace,
    geom: Geometry,
    *,
    direction: Any = None,
    alpha: Any = None,
) -> Camera:
    """The camera the view options describe (:mod:`sharecast.render.views`).

    ``direction`` is the volume's ``D`` (``Volume.direction``, None when unknown) and
    ``alpha`` its public opacity (for ``--fit opaque``; the whole box without it). A named
    view is used with ``--view``, or by default when ``direction`` is known and ``--up`` is
    not given; otherwise the orbit of :func:`sharecast.render.orbit` (default azimuth 30,
    elevation 15, up +z), framed the same way.
    """
    from ..render import orbit
    from ..render.views import corners, fit_camera, named_view, opaque_bounds

    w, h = image_size(args)
    if args.view is not None and args.up is not None:
        raise UsageError(
            "--up orbits the volume's own axes and --view names a patient side: give one"
        )
    nz, ny, nx = geom.shape
    bounds = None
    if args.fit == "opaque" and alpha is not None:
        bounds = opaque_bounds(alpha)
    box = bounds or ((0, 0, 0), (nx - 1, ny - 1, nz - 1))
    flags = "view options (--view, --azimuth, --elevation, --zoom, --fov, --up)"
    with blame_options(flags):
        if args.view is not None or (direction is not None and args.up is None):
            return named_view(
                geom.shape,
                geom.spacing,
                geom.origin,
                direction,
                view=args.view or "anterior",
                azimuth=0.0 if args.azimuth is None else args.azimuth,
                elevation=0.0 if args.elevation is None else args.elevation,
                zoom=args.zoom,
                width=w,
                height=h,
                projection=args.projection,
                fov_y=args.fov,
                bounds=box,
            )
        cam = orbit(
            geom.shape,
            geom.spacing,
            geom.origin,
            azimuth=30.0 if args.azimuth is None else args.azimuth,
            elevation=15.0 if args.elevation is None else args.elevation,
            width=w,
            height=h,
            projection=args.projection,
            fov_y=args.fov,
            up=args.up or "+z",
        )
        fwd, _, up = cam.basis()
        return fit_camera(
            corners(box[0], box[1], geom.spacing, geom.origin),
            -fwd,
            up,
            zoom=args.zoom,
            width=w,
            height=h,
            projection=args.projection,
            fov_y=args.fov,
        )


def check_image_path(args: argparse.Namespace) -> None:
    """Fail early (before any rendering) on ``-o``/``--background``/``--transparent`` that
    cannot work: an extension Pillow cannot write, JPEG with ``--transparent``."""
    from pathlib import Path

    ext = Path(args.output).suffix.lower()
    if ext not in IMAGE_EXTENSIONS:
        raise UsageError(
            f"-o {args.output}: not a picture file name; use one of {', '.join(IMAGE_EXTENSIONS)}"
        )
    if args.transparent and ext in _NO_ALPHA:
        raise UsageError(f"--transparent: {ext} has no alpha channel; write .png instead")
    if not args.transparent:
        check_background(args.background)


def refuse_image_extension(path: str, flag: str = "-o") -> None:
    """A share image file named like a picture (``x.png``) is refused: it is not one."""
    from pathlib import Path

    ext = Path(path).suffix.lower()
    if ext in IMAGE_EXTENSIONS:
        raise UsageError(
            f"{flag} {path}: a share image file is not a picture; name it e.g. "
            f"{Path(path).with_suffix('.share').name} and use --png {Path(path).name} for a "
            "picture of it"
        )


def write_image(
    args: argparse.Namespace,
    rgb: Any,
    alpha: Any,
    *,
    camera: Camera | None = None,
    direction: Any = None,
) -> Any:
    """Write the rendered image ``-o`` names: RGB ``C + (1 − A)·background`` (default black)
    or straight RGBA with ``--transparent``; patient letters with ``--orientation-marker``
    (the letters of ``direction``, or of the index axes taken as LPS when it is None)."""
    from pathlib import Path

    import numpy as np
    from PIL import Image

    from ..render import over_background, straight_rgba

    check_image_path(args)
    if args.transparent:
        pixels = straight_rgba(rgb, alpha)
    else:
        pixels = over_background(rgb, alpha, args.background)
    if getattr(args, "orientation_marker", False):
        if camera is None:
            raise UsageError("--orientation-marker needs the camera of the image")
        from ..render.views import draw_orientation_labels, orientation_labels

        pixels = draw_orientation_labels(pixels, orientation_labels(camera, direction))
    path = Path(args.output)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.ascontiguousarray(pixels)).save(path)
    return path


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
