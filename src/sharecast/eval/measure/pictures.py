"""Section 2 — pictures (paper Figs. 4–8) and the image quality at the default parameters.

Every scheme on every data set, main view: the n share images are rendered by
``render_share`` from the n share volumes, the image is recovered from the first k
(``verify=False``) and from all n (``verify=True``), and both are compared with the plain
render R(V) of the same view (:mod:`sharecast.eval.metrics`).
"""

from __future__ import annotations

from ...render import over_background
from ...schemes import SCHEMES, recover, render_share
from ...schemes.preview import share_preview
from ..context import Context
from ..datasets import Dataset
from ..metrics import compare_images, difference_image
from ..results import PicturesOfDataset, SchemeQuality, Views


def pictures(ctx: Context, ds: Dataset) -> PicturesOfDataset:
    size = ctx.config.size
    cam = ds.camera(size)
    plain = ds.plain(cam)
    ctx.images[f"plain/{ds.name}"] = over_background(plain.rgb, plain.alpha, "black")
    out: dict[str, SchemeQuality] = {}
    with ctx.rep.step(
        f"{ds.name}: share images and recovery at {size}²", total=len(SCHEMES)
    ) as tick:
        for s in SCHEMES:
            shares = ctx.shares[s]
            imgs = [render_share(sv, cam, prepared=ds.prepared) for sv in shares]
            k = imgs[0].params.k
            rk = recover(imgs[:k], verify=False)
            rn = recover(imgs, verify=True)
            out[s] = SchemeQuality(
                scheme=s,
                params=imgs[0].params.describe(),
                k=k,
                n=len(imgs),
                from_k=compare_images(rk.rgb, plain.rgb, plain.alpha),
                from_n=compare_images(rn.rgb, plain.rgb, plain.alpha),
                verified=rn.verified,
                summary=rn.summary(),
            )
            ctx.images[f"share/{ds.name}/{s}"] = share_preview(imgs[0])
            ctx.images[f"recovered/{ds.name}/{s}"] = rk.rgb
            ctx.images[f"diff/{ds.name}/{s}"] = difference_image(rk.rgb, plain.rgb)
            if ds.name == ctx.head:
                ctx.share_images[s] = imgs
            tick()
    return PicturesOfDataset(ds.name, ds.label, ds.view_text(size), out)


def views(ctx: Context, ds: Dataset) -> Views:
    """SR-MPVR share image 1 of the head from several azimuths (paper Fig. 8)."""
    size = ctx.config.view_size
    azimuths = ctx.config.head_views
    sv = ctx.shares["mpvr"][0]
    with ctx.rep.step(
        f"{ds.name}: SR-MPVR share images from {len(azimuths)} views (Fig. 8)",
        total=len(azimuths),
    ) as tick:
        for az in azimuths:
            cam = ds.camera(size, azimuth=az)
            plain = ds.plain(cam)
            ctx.images[f"views/plain/{az:g}"] = over_background(plain.rgb, plain.alpha, "black")
            ctx.images[f"views/share/{az:g}"] = share_preview(
                render_share(sv, cam, prepared=ds.prepared)
            )
            tick()
    return Views(ds.label, tuple(azimuths), ds.view_text(size))
