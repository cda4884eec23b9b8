"""``sharecast info`` and ``sharecast render``: volumes and the plain renderer."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..classify import classify, list_presets
from ..render import DEFAULT_TAU, Geometry, PreparedOpacity, render, save_png
from ..volume import format_description
from ._common import (
    Timer,
    add_view_args,
    add_volume_args,
    camera_from_args,
    load_from_args,
    progress_bar,
)


def register(sub) -> None:
    p = sub.add_parser("info", help="describe a volume: dims, dtype, spacing, value histogram")
    add_volume_args(p)
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("render", help="render a volume with the conventional (plain) renderer")
    add_volume_args(p)
    add_classify_args(p)
    add_view_args(p)
    p.add_argument(
        "--tau",
        type=float,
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


def add_classify_args(p: argparse.ArgumentParser) -> None:
    """Transfer function and shading options."""
    g = p.add_argument_group("classification")
    g.add_argument(
        "--preset",
        default=None,
        help="transfer function preset or .json file (default: colour-coded for "
        f"the phantom, ct-bone otherwise); presets: {', '.join(list_presets())}",
    )
    g.add_argument("--no-shading", action="store_true", help="no Phong shading")


def classify_from_args(args: argparse.Namespace, volume, *, quiet: bool = False):
    """Pre-classify ``volume`` as the options say, with a progress bar."""
    preset = args.preset or ("colour-coded" if "lesion_range" in volume.meta else "ct-bone")
    if quiet:
        return classify(volume, preset, shading=not args.no_shading)
    with progress_bar(f"classify ({preset})") as update:
        return classify(volume, preset, shading=not args.no_shading, progress=update)


def cmd_info(args: argparse.Namespace) -> int:
    print(format_description(load_from_args(args)))
    return 0


def cmd_render(args: argparse.Namespace) -> int:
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
