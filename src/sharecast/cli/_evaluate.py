"""``sharecast evaluate``: the paper's evaluation (section 7), measured, into a report folder."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._common import Command, UsageError, blame_options

if TYPE_CHECKING:
    from ..eval.config import EvalConfig

_HELP = "reproduce the paper's evaluation: REPORT.md with figures"


def _configure(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Measure the three schemes on the four data sets (paper section 7) and "
        "write OUT/REPORT.md, its PNG figures and results.json. Data sets come from --data "
        "(default ../shared/data); the phantom stands in for any that is absent."
    )
    p.add_argument("--out", default="report", help="output folder (default report)")
    p.add_argument(
        "--data",
        default=None,
        help="folder of the data sets (default $SHARECAST_DATA or ../shared/data)",
    )
    p.add_argument(
        "--datasets",
        nargs="+",
        default=None,
        metavar="NAME",
        help="subset of bucky ironprot cthead bonsai (default all four)",
    )
    p.add_argument(
        "--size",
        type=int,
        default=None,
        help="image size of pictures, recovery, bytes and rendering (default 512)",
    )
    p.add_argument(
        "--sweep-size",
        type=int,
        default=None,
        help="image size of the quality-vs-overhead sweep (default 256)",
    )
    p.add_argument(
        "--runs", type=int, default=None, help="alternating timed runs of rendering (default 7)"
    )
    p.add_argument(
        "--recovery-runs",
        type=int,
        default=None,
        help="alternating timed runs of recovery (default 21)",
    )
    p.add_argument(
        "--creation-runs",
        type=int,
        default=None,
        help="alternating timed runs of share creation (default 3)",
    )
    p.add_argument("--no-vtk", action="store_true", help="skip the VTK comparison")
    p.add_argument("--threads", type=int, default=None, help="render engine threads (default: all)")
    p.add_argument(
        "--tiny",
        action="store_true",
        help="smoke run: phantom 32³, 64² images, two sweep points (seconds)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_evaluate)


COMMANDS = (Command("evaluate", _HELP, _configure),)


def config_from_args(args: argparse.Namespace) -> EvalConfig:
    from ..eval.config import EvalConfig

    cfg = EvalConfig.tiny() if args.tiny else EvalConfig.full()
    kw: dict[str, Any] = {}
    if args.data is not None:
        kw["data_dir"] = Path(args.data)
    if args.datasets is not None:
        kw["datasets"] = tuple(args.datasets)
    for opt, key in (
        ("size", "size"),
        ("sweep_size", "sweep_size"),
        ("runs", "runs"),
        ("recovery_runs", "recovery_runs"),
        ("creation_runs", "creation_runs"),
        ("threads", "threads"),
    ):
        v = getattr(args, opt)
        if v is not None:
            if v < 1:
                raise UsageError(f"--{opt.replace('_', '-')} must be >= 1, got {v}")
            kw[key] = v
    for key in ("size", "sweep_size"):
        if key in kw and not 16 <= kw[key] <= 4096:
            raise UsageError(f"--{key.replace('_', '-')} must be in 16..4096, got {kw[key]}")
    if args.no_vtk:
        kw["vtk"] = False
    with blame_options("evaluate options"):
        return cfg.with_(**kw)


def cmd_evaluate(args: argparse.Namespace) -> int:
    from ..eval.run import evaluate

    cfg = config_from_args(args)
    t0 = time.perf_counter()
    path = evaluate(args.out, cfg, progress=not args.quiet)
    print(
        f"wrote {path} ({len(list(path.parent.glob('*.png')))} figures, results.json) in "
        f"{(time.perf_counter() - t0) / 60:.1f} min"
    )
    return 0
