"""``sharecast info`` and ``sharecast render``: volumes and the plain renderer.

``info`` needs only :mod:`sharecast.volume` (numpy); ``render`` imports the classifier and
the renderer (numba, Pillow) when it runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ._common import (
    Command,
    Timer,
    add_view_args,
    add_volume_args,
    camera_from_args,
    check_background,
    load_from_args,
    progress_bar,
)

if TYPE_CHECKING:
    from ..classify import RGBAVolume
    from ..volume import Volume


def _tau(text: str) -> float:
    """``argparse`` type of ``--tau``: a number in [0, 1)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0.0 <= v < 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1), got {text}")
    return v


def _configure_info(p: argparse.ArgumentParser) -> None:
    add_volume_args(p)
    p.set_defaults(func=cmd_info)


def _configure_render(p: argparse.ArgumentParser) -> None:
    from ..render import DEFAULT_TAU

    add_volume_args(p)
    add_classify_args(p)
    add_view_args(p)
    p.add_argument(
        "--tau",
        type=_tau,
        default=DEFAULT_TAU,
        help=f"early ray termination threshold on T (default {DEFAULT_TAU:g})",
    )
    p.add_argument(
        "--background",
        default=None,
        help="composite over this colour (black, white, #rrggbb) instead of RGBA",
    )
    p.add_argument("-o", "--output", default="render.png", help="PNG to write")
    p.set_defaults(func=cmd_render)


COMMANDS = (
    Command("info", "describe a volume: dims, dtype, spacing, value histogram", _configure_info),
    Command("render", "render a volume with the conventional (plain) renderer", _configure_render),
)


def add_classify_args(p: argparse.ArgumentParser) -> None:
    """Transfer function and shading options."""
    from ..classify import list_presets

    g = p.add_argument_group("classification")
    g.add_argument(
        "--preset",
        default=None,
        help="transfer function preset or .json file (default: colour-coded for "
        f"the phantom, ct-bone otherwise); presets: {', '.join(list_presets())}",
    )
    g.add_argument(
        "--lesion-range",
        type=float,
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="colour-coded preset: the value range to paint (default: the phantom's lesion)",
    )
    g.add_argument("--no-shading", action="store_true", help="no Phong shading")


def classify_from_args(
    args: argparse.Namespace, volume: Volume, *, quiet: bool = False
) -> RGBAVolume:
    """Pre-classify ``volume`` as the options say, with a progress bar."""
    from ..classify import classify

    preset = args.preset or ("colour-coded" if "lesion_range" in volume.meta else "ct-bone")
    lesion = None if args.lesion_range is None else tuple(args.lesion_range)
    if quiet:
        return classify(volume, preset, shading=not args.no_shading, lesion_range=lesion)
    with progress_bar(f"classify ({preset})") as update:
        return classify(
            volume, preset, shading=not args.no_shading, lesion_range=lesion, progress=update
        )


def cmd_info(args: argparse.Namespace) -> int:
    from ..volume import format_description

    print(format_description(load_from_args(args)))
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from ..render import Geometry, PreparedOpacity, render, save_png

    check_background(args.background)
    vol = load_from_args(args)
    rgba = classify_from_args(args, vol)
    geom = Geometry.of(rgba)
    cam = camera_from_args(args, geom)
    prep = PreparedOpacity.build(rgba.alpha, geom)
    render(rgba, cam.with_size(8, 8), prepared=prep)  # compile / load the kernel
    with Timer() as t:
        img = render(rgba, cam, step=args.step, tau=args.tau, prepared=prep)
    out = save_png(Path(args.output), img.rgb, img.alpha, background=args.background)
    print(
        f"rendered {cam.width}x{cam.height} in {t.ms:.1f} ms "
        f"({(img.alpha > 0).mean() * 100:.1f}% of pixels covered) -> {out}"
    )
    return 0
