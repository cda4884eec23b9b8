"""Section 5 — cost (paper 7.2.1, 7.2.2): share creation, datacenter rendering against the
plain renderer and VTK, recovery time and the bytes a client receives per frame."""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

from ... import engine
from ...render import render
from ...schemes import (
    SCHEMES,
    SchemeParams,
    ShareVolume,
    default_params,
    recover,
    render_share,
    share_volume,
)
from ...schemes.files import encode_volume
from ...schemes.stream import rgba_slabs, share_slabs
from ..context import Context
from ..datasets import Dataset
from ..overhead import measure_frame
from ..results import (
    Creation,
    FrameBytesOfView,
    RecoveryTiming,
    RenderTiming,
    SchemeBytes,
    SchemeCreation,
    SchemeRecovery,
    VtkComparison,
    VtkImageCheck,
)
from ..timing import compare, how
from ..vtk_reference import VtkRenderer, vtk_version, window_kind


def creation(ctx: Context, ds: Dataset) -> Creation:
    """Share creation per scheme (alternating); keeps the last shares in ``ctx.shares``."""
    runs = ctx.config.creation_runs
    params = {s: default_params(s) for s in SCHEMES}
    holder: dict[str, list[ShareVolume]] = {}

    def make(s: str) -> Callable[[], object]:
        return lambda: holder.__setitem__(s, share_volume(ds.rgba, params[s], volume_id=ds.name))

    def drop(s: str) -> Callable[[], object]:
        return lambda: holder.pop(s, None)

    with ctx.rep.step(f"{ds.name}: share creation ({runs} alternating runs per scheme)"):
        t = compare(
            {s: make(s) for s in SCHEMES},
            runs=runs,
            warmup=0,
            setup={s: drop(s) for s in SCHEMES},
        )
    ctx.shares.update(holder)
    sizes = {}
    with ctx.rep.step(f"{ds.name}: share volume bytes (wire encoding)", total=len(SCHEMES)) as tick:
        for s in SCHEMES:
            sizes[s] = len(encode_volume(holder[s][0]))
            tick()
    sparse = {}
    with ctx.rep.step(f"{ds.name}: sparse share files (streamed)", total=len(SCHEMES)) as tick:
        for s in SCHEMES:
            sparse[s] = sparse_share_bytes(ds, params[s])
            tick()
    vox = int(ds.rgba.alpha.size)
    return Creation(
        name=ds.name,
        label=ds.label,
        short=ds.short,
        voxels=vox,
        how=how(runs, 0) + " (kernels compiled before)",
        schemes={
            s: SchemeCreation(
                scheme=s,
                timing=t[s],
                params=params[s].describe(),
                share_volume_bytes=sizes[s],
                bytes_per_voxel=sizes[s] / vox,
                n=params[s].n,
                sparse_bytes=sparse[s][0],
                sparse_brick=SPARSE_BRICK,
                nonzero_voxels=sparse[s][1],
            )
            for s in SCHEMES
        },
    )


#: the brick edge ``sharecast share`` uses by default
SPARSE_BRICK = 32


def sparse_share_bytes(ds: Dataset, p: SchemeParams) -> tuple[int, int]:
    """(bytes of share file 1, voxels with opacity > 0) of the data set shared as
    ``sharecast share`` does by default: streamed, sparse (present bricks only, 8-bit
    opacity), :data:`SPARSE_BRICK`³ bricks, written to a temporary folder and removed."""
    with tempfile.TemporaryDirectory(prefix="sharecast-eval-") as tmp:
        paths = [Path(tmp) / f"share_{x}.shc" for x in range(1, p.n + 1)]
        res = share_slabs(
            rgba_slabs(ds.rgba, SPARSE_BRICK), p, shape=ds.rgba.shape, outputs=paths,
            volume_id=ds.name, brick_size=SPARSE_BRICK,
        )  # fmt: skip
        return paths[0].stat().st_size, int(res.nonzero_voxels)


def render_timing(ctx: Context, ds: Dataset) -> RenderTiming:
    """Datacenter render time per scheme against the plain renderer and VTK (alternating)."""
    cfg = ctx.config
    cam = ds.camera(cfg.size)
    prep = ds.prepared
    cands: dict[str, Callable[[], object]] = {"plain": lambda: render(ds.rgba, cam, prepared=prep)}
    for s in SCHEMES:
        sv = ctx.shares[s][0]
        cands[s] = partial(render_share, sv, cam, prepared=prep)
    threads = engine.threads()
    vt = None
    version = vtk_version() if cfg.vtk else None
    if version is not None:
        with ctx.rep.step(f"{ds.name}: VTK set-up (space leaping built single-threaded)"):
            vt = VtkRenderer(ds.rgba, cam, ds.geometry.default_step(), threads)
        cands["vtk"] = vt
    with ctx.rep.step(
        f"{ds.name}: render timing at {cfg.size}² ({', '.join(cands)}; {cfg.runs} runs)"
    ):
        t = compare(cands, runs=cfg.runs, warmup=cfg.warmup)
    vtk = None
    missing = None
    if vt is not None and version is not None:
        plain = ds.plain(cam)
        d = np.abs(vt.image().astype(np.int16) - plain.rgb.astype(np.int16))
        vtk = VtkComparison(
            version=version,
            window=window_kind(),
            mapper="vtkFixedPointVolumeRayCastMapper",
            image_check=VtkImageCheck(
                float(d.mean()), int(d.max()), float((d.max(-1) > 16).mean())
            ),
            ratio={tm.name: tm.median / t["vtk"].median for tm in t.timings},
        )
        del vt
    else:
        missing = (
            "VTK not enabled" if not cfg.vtk else "VTK not installed (pip install -e '.[bench]')"
        )
    return RenderTiming(
        name=ds.name,
        label=ds.label,
        short=ds.short,
        view=ds.view_text(cfg.size),
        threads=threads,
        how=how(cfg.runs, cfg.warmup),
        timings={tm.name: tm for tm in t.timings},
        vtk=vtk,
        vtk_missing=missing,
    )


def recovery(ctx: Context, ds: Dataset) -> tuple[RecoveryTiming, FrameBytesOfView]:
    """Recovery of the main-view image from k shares and, verified, from all n; the bytes."""
    cfg = ctx.config
    cands: dict[str, Callable[[], object]] = {}
    for s in SCHEMES:
        imgs = ctx.share_images[s]
        k = imgs[0].params.k
        cands[f"{s}/k"] = partial(recover, imgs[:k], verify=False)
        cands[f"{s}/n"] = partial(recover, imgs, verify=True)
    runs = cfg.recovery_runs
    with ctx.rep.step(f"{ds.name}: recovery timing at {cfg.size}² ({runs} runs)"):
        t = compare(cands, runs=runs, warmup=cfg.warmup)
    w, h = ctx.share_images[SCHEMES[0]][0].size
    rec = RecoveryTiming(
        label=ds.label,
        view=ds.view_text(cfg.size),
        size=(w, h),
        how=how(runs, cfg.warmup),
        schemes={
            s: SchemeRecovery(
                scheme=s,
                k=ctx.share_images[s][0].params.k,
                n=len(ctx.share_images[s]),
                from_k=t[f"{s}/k"],
                verified_n=t[f"{s}/n"],
            )
            for s in SCHEMES
        },
    )
    per = {}
    for s in SCHEMES:
        imgs = ctx.share_images[s]
        k = imgs[0].params.k
        per[s] = SchemeBytes(
            params=imgs[0].params.describe(),
            fast=measure_frame(imgs[:k], opacity="once"),
            verify=measure_frame(imgs, opacity="all"),
        )
    return rec, FrameBytesOfView(ds.label, (w, h), per)
