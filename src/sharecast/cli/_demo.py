"""``sharecast demo``: the whole chain on the embedded phantom (or ``--volume FILE``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..classify import classify
from ..render import Geometry, PreparedOpacity, orbit, render, save_png
from ..volume import load_volume, shepp_logan_phantom

VIEWS = ((30.0, 15.0), (120.0, 30.0), (250.0, -20.0))


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the whole chain on the embedded phantom")
    p.add_argument("--volume", default=None, help="a volume file instead of the phantom")
    p.add_argument("--preset", default=None, help="transfer function (default colour-coded)")
    p.add_argument("--size", type=int, default=384, help="image size (default 384)")
    p.add_argument("--out", default="demo-output", help="output folder (default demo-output)")
    p.set_defaults(func=cmd_demo)


def cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    vol = load_volume(args.volume) if args.volume else shepp_logan_phantom(128)
    preset = args.preset or ("colour-coded" if "lesion_range" in vol.meta else "ct-bone")
    print(f"volume: {vol.source}  dims {vol.dims}  preset {preset}")
    rgba = classify(vol, preset)
    geom = Geometry.of(rgba)
    prep = PreparedOpacity.build(rgba.alpha, geom)
    written = []
    for az, el in VIEWS:
        cam = orbit(geom.shape, geom.spacing, geom.origin, azimuth=az, elevation=el,
                    width=args.size, height=args.size)
        img = render(rgba, cam, prepared=prep)
        written.append(save_png(out / f"plain_az{az:g}_el{el:g}.png", img.rgb, img.alpha,
                                background="black"))
    print("wrote:")
    for p in written:
        print(f"  {p}")
    return 0
