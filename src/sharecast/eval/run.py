"""``evaluate(out, config)``: every measurement of the report, data set by data set, then
the figures and REPORT.md.

Order per data set (the share volumes of one data set are made once and reused, and
dropped before the next, so peak memory stays one data set's shares): load and classify →
share creation (timed) → share images and recovery at the main view → [head: viewpoints,
tampering, recovery timing and bytes, security] → quality-vs-overhead sweep → [render
timing against the plain renderer and VTK]. Then, on the real files only (not with
``force_phantom``): the X-ray section on ``xray_datasets``, the gallery of every data set
in the data folder and the jitter before/after.
"""

from __future__ import annotations

import gc
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import engine
from ..classify import classify
from ..render import Geometry, orbit
from ..schemes import SCHEMES, default_params, recover, render_share, share_volume
from ..volume import shepp_logan_phantom
from .config import EvalConfig
from .context import Context
from .datasets import DATASETS, load_dataset
from .environment import environment, load_average
from .measure import cost, datasets, gallery, jitter, pictures, quality, security, tampering
from .progress import Reporter
from .report import draw_figures, write_report
from .results import (
    Cost,
    Creation,
    DatasetInfo,
    FrameBytesOfView,
    PicturesOfDataset,
    QualitySweep,
    RecoveryTiming,
    RenderTiming,
    Results,
    Security,
    Tampering,
    Views,
)
from .vtk_reference import vtk_version
from .xray import XRayMeasurement, measure_xray

if TYPE_CHECKING:
    from rich.console import Console


def warm_up() -> None:
    """Compile (or load) every kernel once on a tiny volume, outside all timings."""
    rgba = classify(shepp_logan_phantom(16), "colour-coded")
    g = Geometry.of(rgba)
    cam = orbit(g.shape, g.spacing, g.origin, azimuth=30, elevation=15, width=16, height=16)
    for s in SCHEMES:
        shares = share_volume(rgba, default_params(s))
        imgs = [render_share(sv, cam) for sv in shares]
        recover(imgs, verify=True)
        recover(imgs[: imgs[0].params.k], verify=False)


def head_of(cfg: EvalConfig) -> str:
    return "cthead" if "cthead" in cfg.datasets else cfg.datasets[0]


def plan(cfg: EvalConfig) -> int:
    """Number of progress steps of a run."""
    head = head_of(cfg)
    vtk = cfg.vtk and vtk_version() is not None
    n = 3  # warm-up, figures, report
    for name in cfg.datasets:
        n += 5  # load, creation, share bytes, pictures, sweep
        if name == head:
            n += 3 + security.STEPS  # views, tampering, recovery timing
        if name in cfg.render_timing_datasets:
            n += 1 + (1 if vtk else 0)
    n += len(cfg.xray_datasets) + (1 if cfg.gallery else 0) + 1  # X-ray, gallery, jitter
    return n


def xray_section(
    cfg: EvalConfig, rep: Reporter
) -> tuple[tuple[XRayMeasurement, ...] | None, str | None]:
    """The X-ray measurements of ``cfg.xray_datasets`` whose files are present, and why
    some or all were not measured (None when all were)."""
    if cfg.force_phantom:
        for name in cfg.xray_datasets:
            with rep.step(f"{name}: X-ray (skipped: phantom run)"):
                pass
        return None, "the phantom stands in for every data set in this run (force_phantom)"
    got: list[XRayMeasurement] = []
    absent: list[str] = []
    for name in cfg.xray_datasets:
        with rep.step(f"{name}: X-ray share, render, recover, timing"):
            if not (Path(cfg.data_dir) / DATASETS[name].file).is_file():
                absent.append(name)
                continue
            got.append(measure_xray(name, cfg.data_dir, size=cfg.xray_size, runs=cfg.xray_runs))
            gc.collect()
    why = f"{', '.join(absent)} not found in {cfg.data_dir}" if absent else None
    if not cfg.xray_datasets:
        why = "no data set configured (xray_datasets)"
    return (tuple(got) or None), why


def evaluate(
    out: str | Path,
    config: EvalConfig | None = None,
    *,
    progress: bool = True,
    console: Console | None = None,
) -> Path:
    """Run the evaluation and write ``out/REPORT.md``, its figures and ``results.json``."""
    cfg = config or EvalConfig.full()
    unknown = [d for d in cfg.datasets if d not in DATASETS]
    if unknown:
        raise ValueError(f"unknown data set(s) {unknown}: choose from {', '.join(DATASETS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.threads:
        engine.set_threads(cfg.threads)
    head = head_of(cfg)
    infos: dict[str, DatasetInfo] = {}
    pics: dict[str, PicturesOfDataset] = {}
    sweeps: dict[str, QualitySweep] = {}
    creation: dict[str, Creation] = {}
    render: dict[str, RenderTiming] = {}
    views: Views | None = None
    tamper: Tampering | None = None
    rec: RecoveryTiming | None = None
    frame: FrameBytesOfView | None = None
    sec: Security | None = None
    with Reporter(plan(cfg), enabled=progress, console=console) as rep:
        ctx = Context(cfg, rep, head)
        env = environment()
        with rep.step("warm-up: compile the kernels on a 16³ phantom"):
            warm_up()
        for name in cfg.datasets:
            with rep.step(f"{name}: load and classify"):
                ds = load_dataset(
                    DATASETS[name],
                    cfg.data_dir,
                    force_phantom=cfg.force_phantom,
                    phantom_size=cfg.phantom_size,
                )
            if ds.fallback:
                rep.log(f"{name}: using the phantom — {ds.fallback}")
            infos[name] = datasets.dataset_info(ds)
            creation[name] = cost.creation(ctx, ds)
            pics[name] = pictures.pictures(ctx, ds)
            if name == head:
                views = pictures.views(ctx, ds)
                tamper = tampering.tampering(ctx, ds)
                rec, frame = cost.recovery(ctx, ds)
                sec = security.security(ctx, ds)
            sweeps[name] = quality.quality_sweep(ctx, ds)
            if name in cfg.render_timing_datasets:
                render[name] = cost.render_timing(ctx, ds)
            ctx.release()
            ds.release()
            del ds
            gc.collect()
        xr, xray_missing = xray_section(cfg, rep)
        extra: dict[str, np.ndarray] = {}
        gal = None
        jit = None
        if cfg.gallery:
            with rep.step("gallery: every data set of the data folder, default view"):
                if not cfg.force_phantom:
                    gal, imgs = gallery.gallery(cfg.data_dir, cfg.gallery_size)
                    extra.update(imgs)
        with rep.step("jitter before/after: MR head, CT head"):
            if not cfg.force_phantom:
                jit, imgs = jitter.jitter(cfg.data_dir, cfg.jitter_size)
                extra.update(imgs)
        partial = Results(
            config=cfg,
            environment=env,
            head=head,
            datasets=infos,
            pictures=pics,
            views=views,
            tampering=tamper,
            quality=sweeps,
            cost=Cost(creation, render, rec, frame),
            security=sec,
            elapsed_s=0.0,
            load_at_end=None,
            xray=xr,
            xray_missing=xray_missing,
            gallery=gal,
            jitter=jit,
        )
        with rep.step("figures"):
            figures = draw_figures(partial, {**ctx.images, **extra}, out)
        results = replace(partial, elapsed_s=rep.elapsed_s, load_at_end=load_average())
        with rep.step("REPORT.md"):
            write_report(results, figures, out, rep.lines)
    return out / "REPORT.md"
