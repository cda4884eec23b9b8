"""Section 5 — cost (paper 7.2.1, 7.2.2): share creation, datacenter rendering against the
plain renderer and VTK, recovery time and the bytes a client receives per frame."""

from __future__ import annotations

import numba
import numpy as np

from ...render import render
from ...schemes import NAMES, SCHEMES, default_params, recover, render_share, share_volume
from ...schemes.files import encode_volume
from ..context import Context
from ..datasets import Dataset
from ..overhead import measure_frame
from ..timing import alternate, how
from ..vtk_reference import VtkRenderer, vtk_version, window_kind

PAPER_RECOVER_MS = {"mpvr": 132.0, "msss": 29.0, "rss": 34.0}  # 512², Core 2 Quad 2.83 GHz


def measure_creation(ctx: Context, ds: Dataset) -> None:
    """Share creation per scheme (alternating); keeps the last shares in ``ctx.shares``."""
    runs = ctx.config.creation_runs
    params = {s: default_params(s) for s in SCHEMES}
    holder: dict = {}
    cands = {
        s: (lambda s=s: holder.__setitem__(s, share_volume(ds.rgba, params[s], volume_id=ds.name)))
        for s in SCHEMES
    }
    setup = {s: (lambda s=s: holder.pop(s, None)) for s in SCHEMES}
    with ctx.rep.step(f"{ds.name}: share creation ({runs} alternating runs per scheme)"):
        t = alternate(cands, runs=runs, warmup=0, setup=setup)
    ctx.shares.update(holder)
    sizes = {}
    with ctx.rep.step(f"{ds.name}: share volume bytes (wire encoding)", total=len(SCHEMES)) as tick:
        for s in SCHEMES:
            sizes[s] = len(encode_volume(holder[s][0]))
            tick()
    vox = int(ds.rgba.alpha.size)
    ctx.section("cost").setdefault("creation", {})[ds.name] = {
        "label": ds.label,
        "short": ds.short,
        "voxels": vox,
        "how": how(runs, 0) + " (kernels compiled before)",
        "schemes": {
            s: {
                "timing": t[s].to_dict(),
                "params": params[s].describe(),
                "share_volume_bytes": sizes[s],
                "bytes_per_voxel": sizes[s] / vox,
                "n": params[s].n,
            }
            for s in SCHEMES
        },
    }


def measure_render(ctx: Context, ds: Dataset) -> None:
    """Datacenter render time per scheme against the plain renderer and VTK (alternating)."""
    cfg = ctx.config
    cam = ds.camera(cfg.size)
    prep = ds.prepared
    cands = {"plain": lambda: render(ds.rgba, cam, prepared=prep)}
    for s in SCHEMES:
        sv = ctx.shares[s][0]
        cands[s] = lambda sv=sv: render_share(sv, cam, prepared=prep)
    threads = numba.get_num_threads()
    res = {
        "label": ds.label,
        "short": ds.short,
        "view": ds.view_text(cfg.size),
        "threads": threads,
        "how": how(cfg.runs, cfg.warmup),
        "vtk": None,
    }
    vt = None
    version = vtk_version() if cfg.vtk else None
    if version is not None:
        with ctx.rep.step(f"{ds.name}: VTK set-up (space leaping built single-threaded)"):
            vt = VtkRenderer(ds.rgba, cam, ds.geometry.default_step(), threads)
        cands["vtk"] = vt
        res["vtk"] = {
            "version": version,
            "window": window_kind(),
            "mapper": "vtkFixedPointVolumeRayCastMapper",
        }
    else:
        res["vtk_missing"] = (
            "VTK not enabled" if not cfg.vtk else "VTK not installed (pip install -e '.[bench]')"
        )
    with ctx.rep.step(
        f"{ds.name}: render timing at {cfg.size}² ({', '.join(cands)}; {cfg.runs} runs)"
    ):
        t = alternate(cands, runs=cfg.runs, warmup=cfg.warmup)
    res["timings"] = {name: t[name].to_dict() for name in t}
    if vt is not None:
        plain = ds.plain(cam)
        d = np.abs(vt.image().astype(np.int16) - plain.rgb.astype(np.int16))
        res["vtk"]["image_check"] = {
            "mean_abs_diff": float(d.mean()),
            "max_abs_diff": int(d.max()),
            "pixels_off_by_more_than_16": float((d.max(-1) > 16).mean()),
        }
        res["vtk"]["ratio"] = {name: t[name].median_ms / t["vtk"].median_ms for name in t}
        del vt
    ctx.section("cost").setdefault("render", {})[ds.name] = res


def measure_recovery(ctx: Context, ds: Dataset) -> None:
    """Recovery of the main-view image from k shares and, verified, from all n; the bytes."""
    cfg = ctx.config
    cands = {}
    for s in SCHEMES:
        imgs = ctx.share_images[s]
        k = imgs[0].params.k
        cands[f"{s}/k"] = lambda imgs=imgs, k=k: recover(imgs[:k], verify=False)
        cands[f"{s}/n"] = lambda imgs=imgs: recover(imgs, verify=True)
    runs = cfg.recovery_runs
    with ctx.rep.step(f"{ds.name}: recovery timing at {cfg.size}² ({runs} runs)"):
        t = alternate(cands, runs=runs, warmup=cfg.warmup)
    cost = ctx.section("cost")
    w, h = ctx.share_images["mpvr"][0].size
    cost["recovery"] = {
        "label": ds.label,
        "view": ds.view_text(cfg.size),
        "size": [w, h],
        "how": how(runs, cfg.warmup),
        "schemes": {
            s: {
                "k": ctx.share_images[s][0].params.k,
                "n": len(ctx.share_images[s]),
                "from_k": t[f"{s}/k"].to_dict(),
                "verified_n": t[f"{s}/n"].to_dict(),
                "paper_ms": PAPER_RECOVER_MS[s],
            }
            for s in SCHEMES
        },
    }
    cost["bytes"] = {"label": ds.label, "size": [w, h], "schemes": {}}
    for s in SCHEMES:
        imgs = ctx.share_images[s]
        k = imgs[0].params.k
        cost["bytes"]["schemes"][s] = {
            "params": imgs[0].params.describe(),
            "fast": measure_frame(imgs[:k], opacity="once").to_dict(),
            "verify": measure_frame(imgs, opacity="all").to_dict(),
        }


def scheme_name(s: str) -> str:
    return NAMES[s]
