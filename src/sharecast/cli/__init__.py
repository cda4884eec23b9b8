"""The ``sharecast`` command line: one sub-command per entry of the command modules.

Exit status: 0 on success; 2 and a one-line message (no traceback) for a user error — any
:class:`sharecast.SharecastError` (bad input, options, parameters, a refused request,
share images of different volumes, sharings or views given to ``recover``) or an
``OSError`` (missing file, permissions, network); 3 for an integrity failure — an
:class:`sharecast.IntegrityError` (bytes that fail their checksum) or an image whose
tampering was detected and not corrected (``recover``, ``view``: no image is written);
argparse's usage errors exit 2 as well. Any other exception is a bug in sharecast and
propagates with its traceback. ``--debug`` shows the traceback of the one-line errors too.

``recover`` and ``view`` print the recovery's guarantee (:class:`sharecast.schemes.Guarantee`)
and exit by it against ``--require verified|corrected|unchecked`` (ordered verified >
corrected > unchecked; default ``verified`` when more than k share images are asked for —
``view`` in verify mode, ``recover`` from more than k files — and ``unchecked`` in fast mode,
from exactly k or with ``--no-verify``): 0 at or above the required level (``verified``:
more than k share images, all agree, the coalition it rules out printed; ``corrected``:
wrong shares corrected under the printed assumption that at most t datacenters are faulty,
never called verified; ``unchecked``: printed "NOT verified"); 5 below it, with one stderr
line naming the level obtained and the level required, and no image written unless
``--write-anyway`` (which writes it and still exits 5); 3 ``detected`` (tampering detected
stays 3 whatever ``--require``, and no image is written); 2 failed (too few or incompatible
share images).

Start-up stays light: building the parser imports only the command modules (standard
library and :mod:`sharecast.errors`), and only the chosen command adds its arguments and,
when it runs, imports its layers; ``sharecast --help`` and ``sharecast info`` load neither
the render engine, zarr, FastAPI, uvicorn, httpx nor matplotlib.

Public API: :func:`main` (the ``sharecast`` entry point), :func:`build_parser`,
``COMMANDS`` (every sub-command as a :class:`Command`: name, one-line help and the
function that adds its arguments) and :class:`UsageError` (options that cannot work).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Collection, Sequence

from ..errors import SharecastError
from . import _demo, _evaluate, _exposure, _net_cmds, _share_cmds, _viewer_cmds, _volume_cmds
from ._common import Command, UsageError

__all__ = ["COMMANDS", "Command", "UsageError", "build_parser", "main"]

#: Every sub-command, in the order ``sharecast --help`` lists them.
COMMANDS: tuple[Command, ...] = (
    *_volume_cmds.COMMANDS,
    *_share_cmds.COMMANDS,
    *_net_cmds.COMMANDS,
    *_exposure.COMMANDS,
    *_demo.COMMANDS,
    *_viewer_cmds.COMMANDS,
    *_evaluate.COMMANDS,
)


def build_parser(commands: Collection[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser; ``commands`` names the sub-commands whose arguments are added
    (default all; the others are listed with their help only)."""
    p = argparse.ArgumentParser(
        prog="sharecast",
        description="Secure cloud volume rendering by Shamir secret sharing of "
        "pre-classified volumes (SR-MPVR, SR-MSSS, SR-RSS).",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for cmd in COMMANDS:
        sp = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        if commands is None or cmd.name in commands:
            cmd.configure(sp)
    return p


def _chosen(argv: Sequence[str]) -> str | None:
    """The sub-command in ``argv`` (the global options before it take no values)."""
    names = {c.name for c in COMMANDS}
    return next((a for a in argv if a in names), None)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sharecast`` console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    chosen = _chosen(argv)
    parser = build_parser([chosen] if chosen else [])
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (SharecastError, OSError) as exc:
        if args.debug:
            raise
        print(f"sharecast {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code if isinstance(exc, SharecastError) else 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
