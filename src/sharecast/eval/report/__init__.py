"""The report application: renders :class:`~sharecast.eval.results.Results` into
REPORT.md (:func:`write_report`, one module per section) and its figures
(:func:`draw_figures`); ``results.json`` beside it is the same results as JSON.

Everything here reads typed results; nothing measures. The paragraphs whose wording depends
on the measured numbers are in :mod:`.prose`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..results import Results, to_jsonable
from . import (
    cost,
    datasets,
    gallery,
    header,
    pictures,
    quality,
    security,
    table2,
    tampering,
    xray,
)
from .figures import Figures


def write_results(results: Results, out: Path) -> Path:
    path = out / "results.json"
    path.write_text(json.dumps(to_jsonable(results), indent=1) + "\n")
    return path


def render_report(results: Results, figures: Figures, out: Path, log: Sequence[str]) -> str:
    """The text of REPORT.md."""
    parts = [
        header.header(results, out),
        table2.headline(results),
        datasets.write(results),
        pictures.write(results, figures, out),
        tampering.write(results, figures, out),
        quality.write(results, figures, out),
        cost.write(results, figures, out),
        security.write(results, figures, out),
        table2.write(results),
        xray.write(results, figures, out),
        gallery.write(results, figures, out),
        "## Run log\n\nSteps and their wall times:\n\n```\n" + "\n".join(log) + "\n```\n",
    ]
    return "\n".join(parts)


def write_report(results: Results, figures: Figures, out: Path, log: Sequence[str]) -> Path:
    """Write ``out/REPORT.md`` and ``out/results.json``."""
    path = out / "REPORT.md"
    path.write_text(render_report(results, figures, out, log))
    write_results(results, out)
    return path


def draw_figures(results: Results, images: Mapping[str, np.ndarray], out: Path) -> Figures:
    """Every figure of the report, from the results and the measured images."""
    figs: Figures = {}
    for mod in (pictures, tampering, quality, cost, security, xray, gallery):
        figs.update(mod.figures(results, images, out))
    return figs
