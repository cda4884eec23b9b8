"""Section 4 — quality against overhead (paper Fig. 10) on every data set."""

from __future__ import annotations

from ...schemes import default_params, share_volume
from ..context import Context
from ..datasets import Dataset
from ..paper import DEFAULT_DF
from ..results import MpvrCheck, QualitySweep
from ..sweep import (
    SweepPoint,
    best_per_overhead,
    mpvr_check,
    mpvr_point,
    msss_point,
    rss_point,
)

SMALL_VOXELS = 1 << 20  # below this, also check an off-default (d, f) with real shares
#: SR-MSSS share-image precisions of the sweep (the paper's float32, sharecast's float64)
MSSS_PRECISIONS = (32, 64)


def quality_sweep(ctx: Context, ds: Dataset) -> QualitySweep:
    cfg = ctx.config
    size = cfg.sweep_size
    cam = ds.camera(size)
    plain = ds.plain(cam)
    prep = ds.prepared
    pairs = list(dict.fromkeys(list(cfg.mpvr_sweep) + [DEFAULT_DF]))
    total = len(pairs) + len(cfg.rss_sweep) + len(MSSS_PRECISIONS) + 1
    with ctx.rep.step(
        f"{ds.name}: quality vs overhead at {size}² ({len(pairs)} (d, f), {len(cfg.rss_sweep)} g)",
        total=total,
    ) as tick:
        points: list[SweepPoint] = []
        rgb_at = {}
        for d, f in pairs:
            pt, rgb = mpvr_point(ds.rgba.rgb, prep, cam, plain, d, f)
            points.append(pt)
            rgb_at[(d, f)] = rgb
            tick()
        dd, df = DEFAULT_DF
        checks = [
            MpvrCheck(
                dd,
                df,
                "(3, 5) of this run",
                mpvr_check(ctx.shares["mpvr"], prep, cam, rgb_at[DEFAULT_DF]),
            )
        ]
        if ds.rgba.alpha.size <= SMALL_VOXELS:
            d, f = pairs[0]
            real = share_volume(ds.rgba, default_params("mpvr", d=d, f=f))
            checks.append(
                MpvrCheck(d, f, "fresh (3, 5)", mpvr_check(real, prep, cam, rgb_at[(d, f)]))
            )
            del real
        tick()
        rss = []
        for g in cfg.rss_sweep:
            rss.append(rss_point(ctx.shares["rss"], prep, cam, plain, g))
            tick()
        msss = []
        for prec in MSSS_PRECISIONS:
            msss.append(msss_point(ctx.shares["msss"], prep, cam, plain, prec))
            tick()
    return QualitySweep(
        name=ds.name,
        label=ds.label,
        view=ds.view_text(size),
        mpvr=tuple(points),
        mpvr_best=tuple(best_per_overhead(points)),
        mpvr_checks=tuple(checks),
        rss=tuple(rss),
        msss=tuple(msss),
    )
