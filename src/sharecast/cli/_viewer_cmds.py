"""``sharecast viewer``: the interactive web viewer, the trusted client on this machine.

``sharecast viewer --manifest M --owner-key owner.pub [--key me.key] [--ca ca.pem]`` serves
the page on loopback and opens the browser (``--no-browser``: print the URL only);
``sharecast viewer --demo`` first starts the embedded phantom on 5 local datacenter processes
(as ``sharecast demo`` does). Ctrl-C (or SIGTERM) stops the viewer and every process it
started. The layers are imported when the command runs, not when the parser is built.
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from . import _common

HELP = "interactive web viewer (the trusted client): orbit a shared volume in the browser"
_AXES = ["+x", "-x", "+y", "-y", "+z", "-z"]


def _count(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def _size(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 16 <= v <= 4096:
        raise argparse.ArgumentTypeError(f"must be between 16 and 4096, got {v}")
    return v


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return v


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments and handler of ``sharecast viewer``."""
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--manifest", type=Path, help="the signed manifest of a published volume")
    src.add_argument(
        "--demo",
        action="store_true",
        help="start the embedded phantom (or --volume) on 5 local datacenters and view it",
    )
    p.add_argument("--owner-key", type=Path, help="the owner's public key (.pub) (--manifest)")
    p.add_argument(
        "--key",
        type=Path,
        default=None,
        help="the client's private key file (default: the file $SHARECAST_CLIENT_KEY names)",
    )
    p.add_argument("--ca", type=Path, default=None, help="PEM file of CA certificates to trust")
    p.add_argument("--insecure-http", action="store_true", help="allow http:// off loopback")
    g = p.add_argument_group("demo")
    g.add_argument("--volume", default=None, help="--demo: a volume file instead of the phantom")
    g.add_argument("--phantom-size", type=int, default=128, help="--demo: phantom size (128)")
    g.add_argument("--preset", default=None, help="--demo: transfer function")
    g.add_argument("--scheme", default="mpvr", choices=["mpvr", "msss", "rss"])
    v = p.add_argument_group("view")
    v.add_argument("--size", type=_size, default=512, help="full (verify) image size (512)")
    v.add_argument("--fps", type=_positive, default=12.0, help="target rate while dragging (12)")
    v.add_argument(
        "--latency",
        type=_positive,
        default=None,
        help="also cap the drag's event-to-frame latency at MS (about 1.5 frame times; "
        "off: the largest size that holds --fps)",
    )
    v.add_argument("--min-size", type=_size, default=96, help="smallest interactive size (96)")
    v.add_argument(
        "--correct",
        type=_count,
        default=None,
        metavar="T",
        help="verify frames: correct up to T wrong share images per pixel, an explicit "
        "assumption shown with every frame (default: the coalition-safe radius)",
    )
    v.add_argument(
        "--termination",
        default="vtk",
        choices=["vtk", "exact"],
        help="settled frames' ray termination: vtk (remaining transparency < 255/32768, "
        "VTK's CPU ray caster's threshold for every frame; the default) or exact (the "
        "scheme's exact threshold); the page's 'exact termination' box switches it",
    )
    v.add_argument("--up", default=None, choices=_AXES, help="volume axis shown upwards")
    v.add_argument("--space", default=None, choices=["LPS", "RAS"], help="patient frame")
    v.add_argument("--background", default="black", help="background colour (black)")
    v.add_argument("--azimuth", type=float, default=30.0)
    v.add_argument("--elevation", type=float, default=15.0)
    n = p.add_argument_group("network")
    n.add_argument("--host", default="127.0.0.1", help="listen address (default loopback)")
    n.add_argument("--port", type=int, default=0, help="port (default: a free one)")
    n.add_argument(
        "--allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="another host name the page may be reached by (with --host; repeatable)",
    )
    n.add_argument("--no-browser", action="store_true", help="print the URL, open no browser")
    p.set_defaults(func=cmd_viewer)


def _sigterm(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def cmd_viewer(args: argparse.Namespace) -> int:
    from ..viewer import ViewerServer
    from ..viewer._netclient import Credentials

    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"warning: listening on {args.host}, not loopback: anyone who can reach it and "
            "learns the URL sees the recovered images",
            file=sys.stderr,
        )
    old = signal.signal(signal.SIGTERM, _sigterm)
    # Ctrl-C stops everything even where SIGINT came in ignored (a background job of a
    # non-interactive shell: Python then leaves it ignored)
    old_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        if args.demo:
            return _demo(args)
        if args.owner_key is None:
            print(
                "sharecast viewer: error: --manifest needs --owner-key FILE (the owner's "
                "public key: the manifest's signature is checked with it)",
                file=sys.stderr,
            )
            return 2
        creds = Credentials(args.key, args.owner_key, args.ca, args.insecure_http)
        settings = _settings(args, up=args.up or "+z", space=args.space or "LPS")
        with ViewerServer(
            args.manifest, creds, settings, host=args.host, port=args.port,
            allow_hosts=tuple(args.allow_host),
        ) as v:  # fmt: skip
            return _serve(v, args)
    finally:
        signal.signal(signal.SIGTERM, old)
        signal.signal(signal.SIGINT, old_int)


def _settings(args: argparse.Namespace, *, up: str, space: str) -> Any:
    from ..viewer import Settings

    return Settings(
        width=args.size,
        height=args.size,
        target_fps=args.fps,
        target_latency_ms=args.latency,
        min_size=min(args.min_size, args.size),
        background=args.background,
        up=up,
        space=space,
        azimuth=args.azimuth,
        elevation=args.elevation,
        correct=args.correct,
        termination=args.termination,
    )


def _demo(args: argparse.Namespace) -> int:
    from ..viewer import ViewerServer
    from ..viewer.demo import local_volume

    with tempfile.TemporaryDirectory(prefix="sharecast-viewer-") as tmp:
        print("starting 5 datacenters and publishing the volume ...", flush=True)
        with local_volume(
            tmp,
            volume=args.volume,
            phantom_size=args.phantom_size,
            preset=args.preset,
            scheme=args.scheme,
            up=args.up,
        ) as demo:
            for p in demo.datacenters:
                pid = p.proc.pid if p.proc else "-"
                print(f"  datacenter {p.id} {p.url} (pid {pid})", flush=True)
            settings = _settings(args, up=demo.up, space=args.space or demo.space)
            with ViewerServer(
                demo.manifest, demo.creds, settings, host=args.host, port=args.port,
                title=f"sharecast viewer: {demo.label}", allow_hosts=tuple(args.allow_host),
            ) as v:  # fmt: skip
                return _serve(v, args)


def _serve(v: Any, args: argparse.Namespace) -> int:
    print(f"viewer: {v.url}", flush=True)
    print("(the URL carries the access token: do not share it; Ctrl-C stops)", flush=True)
    if not args.no_browser and not v.open_browser():
        print("no browser could be opened: open the URL above", flush=True)
    try:
        while v._thread is not None and v._thread.is_alive():
            time.sleep(0.25)
    except KeyboardInterrupt:
        print("stopping the viewer and every process it started", flush=True)
    return 0


COMMANDS = (_common.Command("viewer", HELP, configure),)
