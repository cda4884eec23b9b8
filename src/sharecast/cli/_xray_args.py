"""Options of the ``xray`` scheme and of ``render --mode xray``: the owner's μ map and the
client's view-time controls (window/level, transmission, colour map)."""

from __future__ import annotations

import argparse
from typing import Any


def add_attenuation_args(p: argparse.ArgumentParser) -> None:
    """``--attenuation`` and ``--hu-offset``: how the owner maps values to μ (xray only)."""
    g = p.add_argument_group("X-ray attenuation (--scheme xray, render --mode xray)")
    g.add_argument(
        "--attenuation",
        choices=["auto", "hu", "linear"],
        default="auto",
        help="values → μ: hu = HU→μ at 60 keV (μ_water 0.02059/mm), linear = min→0, "
        "max→μ_water; auto: hu for a CT in HU, else linear",
    )
    g.add_argument(
        "--hu-offset",
        type=float,
        default=0.0,
        help="added to the values before the HU map (e.g. -1024 for unsigned CT numbers)",
    )


def add_xray_view_args(p: argparse.ArgumentParser) -> None:
    """``--window``, ``--level``, ``--transmission``, ``--colormap``, ``--ray-sum``."""
    g = p.add_argument_group("X-ray view (client side, any time after recovery)")
    g.add_argument("--window", type=float, default=None, help="window width (default: auto)")
    g.add_argument("--level", type=float, default=None, help="window centre (default: auto)")
    g.add_argument(
        "--transmission",
        action="store_true",
        help="show the transmission exp(−∫μ ds) instead of the ray sum ∫μ ds",
    )
    g.add_argument("--colormap", choices=["grey", "inverted", "hot"], default="grey")
    g.add_argument(
        "--ray-sum", default=None, metavar="FILE.npy", help="also save the ray sum (float64)"
    )


def owner_input(args: argparse.Namespace, vol: Any, params: Any) -> Any:
    """The X-ray owner's μ^(d) volume of ``vol`` for ``params`` (options above)."""
    from ..schemes.xray import attenuation

    return attenuation(
        vol,
        d=params.d,
        mu_max=params.mu_max,
        mapping=args.attenuation,
        hu_offset=args.hu_offset,
    )


def xray_picture(args: argparse.Namespace, ray_sum: Any) -> Any:
    """uint8 RGB of a ray sum through the view options (and ``--ray-sum`` saved)."""
    import numpy as np

    from ..schemes._xray_view import picture

    if getattr(args, "ray_sum", None):
        np.save(args.ray_sum, np.asarray(ray_sum, dtype=np.float64))
    return picture(
        ray_sum,
        args.window,
        args.level,
        transmission=args.transmission,
        colormap=args.colormap,
    )
