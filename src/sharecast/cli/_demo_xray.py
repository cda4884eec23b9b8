"""The demo's fourth row: the ``xray`` scheme (secret-shared ray sums) through the same
datacenters — what a datacenter sees is uniform noise over the box's projection."""

from __future__ import annotations

import statistics
import sys
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any


def xray_row(
    vol: Any,
    cam: Any,
    out: Path,
    publish_to: Callable[..., Any],
    client: Callable[..., Any],
    figure: Callable[..., Path],
    frames: int,
) -> tuple[dict[str, Any], list[Path], Any, Any]:
    """Publish the μ volume, view it, write its pictures; returns ``(table row, files
    written, manifest, plain (``.rgb``: the plain ray sum's picture))``."""
    import numpy as np

    from ..eval.overhead import overhead
    from ..render import Geometry, save_png
    from ..render.shares import ray_sum
    from ..schemes import get_scheme
    from ..schemes._xray_view import auto_window, picture
    from ..schemes.preview import share_preview
    from ..schemes.xray import attenuation, view_bound

    sch = get_scheme("xray")
    params = sch.params()
    mv = attenuation(vol, d=params.d, mu_max=params.mu_max)
    geom = Geometry(mv.shape, mv.spacing, mv.origin)
    res = publish_to(mv, params, "demo xray")
    s_plain = ray_sum(mv.mu[..., None], geom, cam)[..., 0]
    window, level = auto_window(s_plain, s_plain > 0)
    with client(res.manifest) as cl:
        fast = cl.view(cam, mode="fast")
        views = [cl.view(cam, mode="verify") for _ in range(frames)]
    view = views[-1]
    s_rec = view.recovery.ray_sum
    err = float(np.abs(s_rec - s_plain).max())
    plain_png = picture(s_plain, window, level)
    rec_png = view.recovery.picture(window, level)
    share_png = share_preview(view.images[0])
    written = [
        save_png(out / "xray_plain.png", plain_png),
        save_png(out / f"xray_share_{view.images[0].x}.png", share_png),
        save_png(out / "xray_recovered.png", rec_png),
        save_png(out / "xray_recovered_transmission.png", view.recovery.picture(transmission=True)),
        figure(
            out / "xray_side_by_side.png",
            f"{sch.display_name} {params.k}-of-{params.n}: nothing but the box is public",
            [
                ("plain ray sum ∫μ ds (owner only)", plain_png),
                (f"share image of datacenter {view.images[0].x}", share_png),
                (f"recovered from {len(view.answered)} shares", rec_png),
                (f"|recovered − plain| ∫μ ds, max {err:.1e}", np.abs(s_rec - s_plain)),
            ],
        ),
    ]
    bpp = fast.bits_per_pixel
    row = {
        "scheme": sch.display_name,
        "max": f"{err:.1e} (≤ {view_bound(params, geom):.1e})",
        "exact": "ray sum",
        "psnr": "—",
        "bpp": f"{bpp:.1f}",
        "formula": params.bits_per_pixel,
        "overhead": f"{overhead(bpp):.2f}x",
        "paper": "— (kb)",
        "fast_kb": f"{fast.bytes_received / 1024:.0f}",
        "verify_kb": f"{view.bytes_received / 1024:.0f}",
        "ms": f"{statistics.median(v.elapsed_ms for v in views):.0f}",
        "integrity": view.recovery.summary(),
    }
    print(f"{sch.display_name}: published μ ({mv.mapping})", file=sys.stderr)
    return row, written, res.manifest, SimpleNamespace(rgb=picture(s_plain))
