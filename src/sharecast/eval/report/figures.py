"""Plots of the report (matplotlib, Agg): quality against overhead, and the costs.

Every axis says its quantity and unit, every series has a legend entry, and an infinite
PSNR (identical images) is drawn on a dashed line at the top labelled "∞ (identical)".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..results import QualitySweep
from ..sweep import SweepPoint

if TYPE_CHECKING:
    from matplotlib.axes import Axes

DPI = 130

#: The figures a run drew: figure key → PNG path (absent keys: not drawn).
Figures = dict[str, Path]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _psnr(p: SweepPoint) -> float:
    return float(p.quality.psnr_db)


def _worst(p: SweepPoint) -> float:
    return float(p.worst.psnr_db)


def _points(d: QualitySweep) -> tuple[SweepPoint, ...]:
    return d.mpvr + d.rss + d.msss


def quality_overhead(path: Path, panels: Mapping[str, QualitySweep], *, dpi: int = DPI) -> Path:
    """One subplot per data set (keyed by its label): PSNR (dB) against data overhead."""
    plt = _plt()
    n = len(panels)
    ncols = 2 if n > 1 else 1
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(6.4 * ncols, 4.6 * nrows), squeeze=False, layout="constrained"
    )
    finite = [
        v
        for d in panels.values()
        for p in _points(d)
        for v in (_psnr(p), _worst(p))
        if math.isfinite(v)
    ]
    top = (max(finite) if finite else 60.0) + 12.0
    bottom = max(0.0, (min(finite) if finite else 0.0) - 5.0)
    inf_y = top - 4.0
    for ax, (label, d) in zip(axes.flat, panels.items(), strict=False):

        def y(v: float) -> float:
            return inf_y if math.isinf(v) else v

        allp = d.mpvr
        if allp:
            ax.scatter(
                [p.overhead for p in allp],
                [y(_psnr(p)) for p in allp],
                s=12,
                color="0.7",
                label="SR-MPVR, every (d, f)",
                zorder=2,
            )
        best = d.mpvr_best
        if best:
            xs = [p.overhead for p in best]
            ax.plot(
                xs,
                [y(_psnr(p)) for p in best],
                "o-",
                color="tab:blue",
                ms=5,
                label="SR-MPVR, best (d, f) at each overhead",
                zorder=3,
            )
            for p in best:
                ax.annotate(
                    f"{p.setting['d']},{p.setting['f']}",
                    (p.overhead, y(_psnr(p))),
                    textcoords="offset points",
                    xytext=(3, -11),
                    fontsize=7,
                    color="tab:blue",
                )
        rss = d.rss
        if rss:
            xs = [p.overhead for p in rss]
            ax.plot(
                xs,
                [y(_psnr(p)) for p in rss],
                "s-",
                color="tab:red",
                ms=5,
                label="SR-RSS over g, shares {1,2,3,4}",
                zorder=3,
            )
            ax.plot(
                xs,
                [y(_worst(p)) for p in rss],
                "s--",
                color="tab:red",
                ms=3,
                alpha=0.6,
                label="SR-RSS over g, worst 4-subset",
                zorder=3,
            )
            for p in rss:
                ax.annotate(
                    f"g={p.setting['g']}",
                    (p.overhead, y(_psnr(p))),
                    textcoords="offset points",
                    xytext=(4, 4),
                    fontsize=7,
                    color="tab:red",
                )
        msss = d.msss
        if msss:
            ax.plot(
                [p.overhead for p in msss],
                [y(_psnr(p)) for p in msss],
                "^",
                color="tab:green",
                ms=7,
                label="SR-MSSS float32 / float64, shares {1,2,3}",
                zorder=4,
            )
            ax.plot(
                [p.overhead for p in msss],
                [y(_worst(p)) for p in msss],
                "v",
                color="tab:green",
                ms=5,
                alpha=0.6,
                label="SR-MSSS, worst 3-subset",
                zorder=4,
            )
            for p in msss:
                ax.annotate(
                    p.label,
                    (p.overhead, y(_psnr(p))),
                    textcoords="offset points",
                    xytext=(-12, -12),
                    fontsize=7,
                    color="tab:green",
                    ha="right",
                )
        defaults = [
            p
            for pts, lab in ((d.mpvr, "d=4, f=6"), (d.rss, "g=2"), (d.msss, "float64"))
            for p in pts
            if p.label == lab
        ]
        if defaults:
            ax.scatter(
                [p.overhead for p in defaults],
                [y(_psnr(p)) for p in defaults],
                s=150,
                facecolors="none",
                edgecolors="black",
                linewidths=1.2,
                label="sharecast's default parameters",
                zorder=5,
            )
        ax.axhline(inf_y, color="0.4", ls=":", lw=1)
        ax.text(
            0.01,
            inf_y,
            " ∞ (identical)",
            transform=ax.get_yaxis_transform(),
            va="bottom",
            fontsize=7.5,
            color="0.3",
        )
        xs_all = [p.overhead for p in _points(d)]
        if xs_all:
            span = max(xs_all) - min(xs_all) or 1.0
            ax.set_xlim(min(xs_all) - 0.05 * span, max(xs_all) + 0.12 * span)
        ax.set_ylim(bottom, top)
        ax.set_xlabel(
            "data overhead: (bits per pixel − 32) / 32, measured bytes of k share images",
            fontsize=8,
        )
        ax.set_ylabel("PSNR against the plain image (dB)", fontsize=8.5)
        ax.set_title(label, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    for ax in list(axes.flat)[n:]:
        ax.set_axis_off()
    fig.suptitle("Image quality against data overhead (paper Fig. 10)", fontsize=11)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, facecolor="white", pil_kwargs={"compress_level": 4})
    plt.close(fig)
    return path


def grouped_bars(
    ax: Axes,
    groups: Sequence[str],
    series: Mapping[str, Sequence[float | None]],
    *,
    ylabel: str,
    title: str,
    log: bool = False,
    fmt: str = "{:.0f}",
) -> None:
    """Bars of several series side by side per group, values written on the bars."""
    names = list(series)
    width = 0.8 / max(len(names), 1)
    x = np.arange(len(groups))
    for i, name in enumerate(names):
        vals = [float("nan") if v is None else float(v) for v in series[name]]
        bars = ax.bar(x + (i - (len(names) - 1) / 2) * width, vals, width, label=name)
        for b, v in zip(bars, vals, strict=True):
            if math.isfinite(v):
                ax.annotate(
                    fmt.format(v),
                    (b.get_x() + b.get_width() / 2, v),
                    textcoords="offset points",
                    xytext=(0, 2),
                    ha="center",
                    fontsize=6.5,
                )
    ax.set_xticks(x, groups, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8.5)
    ax.set_title(title, fontsize=9.5)
    if log:
        from matplotlib.ticker import FuncFormatter, NullFormatter

        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(
        fontsize=7,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=min(3, len(names)),
        frameon=False,
    )


@dataclass(frozen=True)
class BarPanel:
    """One bar chart of :func:`cost_figure`: the :func:`grouped_bars` arguments."""

    groups: Sequence[str]
    series: Mapping[str, Sequence[float | None]]
    ylabel: str
    title: str
    log: bool = False
    fmt: str = "{:.0f}"


def cost_figure(path: Path, panels: Sequence[BarPanel], *, dpi: int = DPI) -> Path:
    """Several bar charts in a row."""
    plt = _plt()
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.4 * len(panels), 4.8), squeeze=False, layout="constrained"
    )
    for ax, bp in zip(axes.flat, panels, strict=True):
        grouped_bars(
            ax, bp.groups, bp.series, ylabel=bp.ylabel, title=bp.title, log=bp.log, fmt=bp.fmt
        )
    fig.suptitle("Cost (paper 7.2.1): medians of alternating runs on this machine", fontsize=11)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, facecolor="white", pil_kwargs={"compress_level": 4})
    plt.close(fig)
    return path
