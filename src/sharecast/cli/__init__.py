"""The ``sharecast`` command line: one sub-command per module in this package.

Every command validates its arguments and exits with status 2 and a one-line
message (no traceback) on bad input; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import sys

from . import _volume_cmds

_MODULES = [_volume_cmds]


def _optional_modules() -> list:
    """Command modules of the later layers (schemes, network, evaluation)."""
    mods = []
    for name in ("_share_cmds", "_net_cmds", "_demo", "_viewer_cmds", "_evaluate"):
        try:
            mods.append(__import__(f"{__name__}.{name}", fromlist=[name]))
        except ModuleNotFoundError as exc:  # a layer that is not installed in this build
            if exc.name != f"{__name__}.{name}":
                raise
    return mods


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    p = argparse.ArgumentParser(
        prog="sharecast",
        description="Secure cloud volume rendering by Shamir secret sharing of "
        "pre-classified volumes (SR-MPVR, SR-MSSS, SR-RSS).",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _MODULES + _optional_modules():
        mod.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sharecast`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, KeyError, RuntimeError) as exc:
        if args.debug:
            raise
        print(f"sharecast {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
