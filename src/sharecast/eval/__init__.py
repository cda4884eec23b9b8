"""sharecast.eval — the paper's evaluation (section 7), measured: ``sharecast evaluate``.

::

    from sharecast.eval import EvalConfig, evaluate
    evaluate("report", EvalConfig.full())           # report/REPORT.md, figures, results.json

Layout: a measurement library and a report application that renders its results.

* Measuring — :mod:`.measure` (one module per report section: functions that measure one
  data set and return typed results), on top of :mod:`.metrics` (PSNR, max error, exact
  pixels), :mod:`.overhead` (bits and bytes per frame), :mod:`.sweep` (quality against
  overhead), :mod:`.tamper` (tampered share images), :mod:`.security` and the modules it
  gathers (leakage, guessing, attacks, statistics), :mod:`.datasets` (the four data sets),
  :mod:`.vtk_reference` (VTK's CPU ray caster, optional); :mod:`.timing` and
  :mod:`.environment` are the timing harness shared with ``benchmarks/``.
* Results — :mod:`.results` (frozen dataclasses; ``results.json`` is written from them),
  :mod:`.paper` (every figure the paper reports that the report compares against).
* Reporting — :mod:`.report` (REPORT.md section by section, :mod:`.report.prose` for the
  paragraphs that depend on the numbers, figures with matplotlib).
* :mod:`.run` — ``evaluate``: the orchestration.
"""

from __future__ import annotations

__all__ = ["EvalConfig", "evaluate"]


def __getattr__(name: str) -> object:
    # lazy: importing one measurement module (e.g. ``sharecast.eval.metrics``) must not
    # import the whole evaluation
    if name == "EvalConfig":
        from .config import EvalConfig

        return EvalConfig
    if name == "evaluate":
        from .run import evaluate

        return evaluate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
