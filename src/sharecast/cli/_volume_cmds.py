"""``sharecast info``, ``render`` and ``preset``: volumes, the plain renderer, presets.

``info`` needs only :mod:`sharecast.volume` and :mod:`sharecast.classify` (numpy);
``render`` imports the renderer (the engine, Pillow) when it runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ._common import (
    Command,
    Timer,
    add_image_args,
    add_view_args,
    add_volume_args,
    blame_options,
    camera_from_args,
    check_image_path,
    load_from_args,
    options_from_args,
    parse_view_controls,
    progress_bar,
    warn_if_blank,
    write_image,
)
from ._withhold import add_withhold_args, withhold_from_args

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
    _add_mapping_arg(p)
    p.set_defaults(func=cmd_info)


def _configure_preset(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="preset_action", metavar="ACTION", required=True)
    sub.add_parser("list", help="the preset names").set_defaults(func=cmd_preset)
    show = sub.add_parser(
        "show",
        help="print a preset as transfer-function JSON (docs/transfer-functions.md); "
        "save it, edit it, pass it back as --preset FILE.json",
    )
    show.add_argument("name", help="preset name (or a .json file)")
    show.set_defaults(func=cmd_preset)


def _configure_render(p: argparse.ArgumentParser) -> None:
    from ..render import DEFAULT_TAU

    add_volume_args(p)
    add_classify_args(p)
    add_withhold_args(p)
    add_view_args(p)
    p.add_argument(
        "--tau",
        type=_tau,
        default=DEFAULT_TAU,
        help=f"early ray termination threshold on T (default {DEFAULT_TAU:g})",
    )
    p.add_argument(
        "--mode",
        choices=["composite", "xray"],
        default="composite",
        help="composite (pre-classified, default) or xray: the plain ray sum ∫μ ds of the "
        "volume's attenuation (the xray scheme's reference; --window/--level/--transmission)",
    )
    from ._xray_args import add_attenuation_args, add_xray_view_args

    add_attenuation_args(p)
    add_xray_view_args(p)
    add_image_args(p, default="render.png")
    p.set_defaults(func=cmd_render)


COMMANDS = (
    Command("info", "describe a volume: dims, dtype, spacing, value histogram", _configure_info),
    Command("render", "render a volume with the conventional (plain) renderer", _configure_render),
    Command("preset", "list the transfer-function presets or show one as JSON", _configure_preset),
)


def _add_mapping_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--mapping",
        choices=["auto", "identity", "offset", "linear"],
        default="auto",
        help="how a HU/MR preset is mapped onto the volume's values (default auto: "
        "`sharecast info` prints the choice and why)",
    )


def add_classify_args(p: argparse.ArgumentParser, *, several: bool = False) -> None:
    """Transfer function and shading options (``several``: ``--preset`` repeatable, a list)."""
    from ..classify import list_presets

    g = p.add_argument_group("classification")
    g.add_argument(
        "--preset",
        default=None,
        action="append" if several else "store",
        help="transfer function preset or .json file (default: colour-coded for "
        f"the phantom, ct-bone otherwise); presets: {', '.join(list_presets())}"
        + (
            "; repeat it to publish several presets, one sharing each, switched per view "
            "(view --preset NAME)"
            if several
            else ""
        ),
    )
    g.add_argument(
        "--highlight",
        action="append",
        default=[],
        metavar="LO:HI[:COLOUR]",
        help="draw the values LO..HI (the volume's own values) in a distinct colour "
        "(magenta, red, green, blue, yellow, cyan, orange, white or #rrggbb; default "
        "magenta) over the preset; repeatable; negative LO: --highlight=-100:50:red",
    )
    g.add_argument(
        "--mapping",
        choices=["auto", "identity", "offset", "linear"],
        default="auto",
        help="how a HU/MR preset is mapped onto the volume's values (default auto; "
        "`sharecast info` prints the choice)",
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
    from ..classify import Highlight, classify

    preset = args.preset or ("colour-coded" if "lesion_range" in volume.meta else "ct-bone")
    lesion = None if args.lesion_range is None else tuple(args.lesion_range)
    highlight = [Highlight.parse(h) for h in getattr(args, "highlight", [])]
    kw = dict(
        shading=not args.no_shading,
        lesion_range=lesion,
        highlight=highlight,
        mapping=getattr(args, "mapping", "auto"),
    )
    if quiet:
        return classify(volume, preset, **kw)  # type: ignore[arg-type]
    with progress_bar(f"classify ({preset})") as update:
        return classify(volume, preset, progress=update, **kw)  # type: ignore[arg-type]


def cmd_info(args: argparse.Namespace) -> int:
    from ..classify import value_mapping
    from ..volume import format_description

    if args.volume is not None and Path(args.volume).is_dir() and args.series_uid is None:
        from ..volume import DicomSeriesError
        from ..volume.dicom_io import list_series

        series = list_series(args.volume)
        if len(series) > 1:  # list them (stdout), then the usual error: which one?
            print(f"{args.volume}: {len(series)} DICOM series")
            for s in series:
                print("  " + s.line())
            raise DicomSeriesError(
                args.volume,
                f"folder holds {len(series)} series; choose one with --series-uid UID",
            )
    vol = load_from_args(args, for_rendering=False)  # the file's own index frame
    print(format_description(vol))
    for units, what in (("HU", "HU presets"), ("MR", "MR presets")):
        with blame_options("--mapping"):
            m = value_mapping(vol, units, args.mapping)
        print(
            f"{'value map':<12}: {what}: v = {m.scale:.6g} * preset + {m.offset:.6g}  "
            f"({m.mode}: {m.reason}; override with --mapping)"
        )
    return 0


def cmd_preset(args: argparse.Namespace) -> int:
    from ..classify import get_preset, list_presets

    if args.preset_action == "list":
        for name in list_presets():
            print(name)
        return 0
    print(get_preset(args.name).to_json())
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from ..render import Geometry, PreparedOpacity, render
    from ..render.patient import PatientFrame

    check_image_path(args)
    parse_view_controls(args)  # malformed or empty bounds: refused before reading anything
    vol = load_from_args(args)
    if args.mode == "xray":
        return _render_xray(args, vol)
    # a crop or clip that keeps nothing of the volume is refused before classifying
    frame = PatientFrame.of(vol)
    x_rev = bool(vol.meta.get("index_x_reversed", False))
    options_from_args(args, frame=frame, x_reversed=x_rev)
    rgba = withhold_from_args(args, vol, classify_from_args(args, vol))
    geom = Geometry.of(rgba)
    cam = camera_from_args(args, geom, direction=vol.direction, alpha=rgba.alpha)
    frame = PatientFrame.of(rgba, direction=vol.direction)  # after a share-time --crop
    opts = options_from_args(args, frame=frame, x_reversed=x_rev)
    prep = PreparedOpacity.build(rgba.alpha, geom)
    render(rgba, cam.with_size(8, 8), prepared=prep)  # compile / load the kernel
    with Timer() as t:
        img = render(rgba, cam, step=args.step, tau=args.tau, prepared=prep, options=opts)
    warn_if_blank(opts, img.alpha)
    out = write_image(args, img.rgb, img.alpha, camera=cam, direction=vol.direction)
    print(
        f"rendered {cam.width}x{cam.height} in {t.ms:.1f} ms "
        f"({(img.alpha > 0).mean() * 100:.1f}% of pixels covered) -> {out}"
    )
    return 0


def _render_xray(args: argparse.Namespace, vol: Volume) -> int:
    """``render --mode xray``: the plain float ray sum of the owner's μ (no sharing)."""
    import numpy as np

    from ..render import Geometry
    from ..render.shares import ray_sum
    from ..schemes import get_scheme
    from ._xray_args import owner_input, xray_picture

    mv = owner_input(args, vol, get_scheme("xray").params())
    geom = Geometry(mv.shape, mv.spacing, mv.origin)
    cam = camera_from_args(args, geom, direction=vol.direction)
    mu = np.ascontiguousarray(mv.mu[..., None], dtype=np.float32)
    ray_sum(mu, geom, cam.with_size(8, 8))  # compile / load the kernel
    with Timer() as t:
        s = ray_sum(mu, geom, cam, step=args.step)[..., 0]
    rgb = xray_picture(args, s)
    out = write_image(args, rgb, np.ones(s.shape), camera=cam, direction=vol.direction)
    print(
        f"ray sum {cam.width}x{cam.height} in {t.ms:.1f} ms ({mv.mapping}; "
        f"max ∫μ ds = {float(s.max()):.3f}) -> {out}"
    )
    return 0
