"""sharecast.eval — the paper's evaluation (section 7), measured: ``sharecast evaluate``.

::

    from sharecast.eval import EvalConfig, evaluate
    evaluate("report", EvalConfig.full())           # report/REPORT.md, figures, results.json

Modules: :mod:`.metrics` (PSNR, max error, exact pixels), :mod:`.overhead` (bits and bytes
per frame), :mod:`.timing` (alternating medians), :mod:`.tamper` (tampered share images),
:mod:`.sweep` (quality against overhead), :mod:`.datasets` (the four data sets),
:mod:`.figures` / :mod:`.panels` (matplotlib), :mod:`.vtk_reference` (VTK's CPU ray caster,
optional), :mod:`.sections` (one module per report section), :mod:`.run` (the
orchestration), :mod:`.report` (REPORT.md); the security measurements are in
:mod:`.security` and the modules it gathers.
"""

from __future__ import annotations

__all__ = ["EvalConfig", "evaluate"]


def __getattr__(name: str):
    # lazy: importing one measurement module (e.g. ``sharecast.eval.metrics``) must not
    # import the whole evaluation
    if name == "EvalConfig":
        from .config import EvalConfig

        return EvalConfig
    if name == "evaluate":
        from .run import evaluate

        return evaluate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
