"""``sharecast datacenter``, ``publish``, ``view`` and ``volumes``: the networked parties.

Tokens come from options or the environment (``SHARECAST_OWNER_TOKEN``,
``SHARECAST_CLIENT_TOKEN``); prefer the environment, options show up in process lists.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ._common import (
    Command,
    UsageError,
    add_image_args,
    add_view_args,
    add_volume_args,
    camera_from_args,
    check_image_path,
    load_from_args,
    write_image,
)
from ._volume_cmds import add_classify_args

MiB = 1 << 20


def _configure_datacenter(p: argparse.ArgumentParser) -> None:
    p.add_argument("--store", required=True, type=Path, help="folder of the share store")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default loopback)")
    p.add_argument("--port", type=int, default=8700, help="port (default 8700; 0 = any free)")
    p.add_argument(
        "--port-file", type=Path, default=None, help="write the port actually bound to this file"
    )
    _token_args(p, owner=True, client=True)
    g = p.add_argument_group("limits")
    g.add_argument("--max-upload-mb", type=int, default=4096, help="upload cap (default 4096)")
    g.add_argument(
        "--max-image", type=int, default=4096, help="largest image side in pixels (default 4096)"
    )
    g.add_argument(
        "--max-samples", type=int, default=16384, help="most samples per ray (default 16384)"
    )
    g.add_argument(
        "--max-queue",
        type=int,
        default=8,
        help="renders admitted at once, running + waiting (default 8); more get 503",
    )
    g.add_argument(
        "--queue-wait",
        type=float,
        default=30.0,
        help="seconds a render may wait to start before 503 (default 30)",
    )
    g.add_argument(
        "--cache-mb", type=int, default=8192, help="memory for loaded share volumes (default 8192)"
    )
    p.add_argument("--preload", action="store_true", help="load every stored volume at start")
    p.add_argument(
        "--tamper",
        choices=["pixels", "image", "shift"],
        default=None,
        help="TEST/DEMO ADVERSARY: alter the share images this datacenter sends",
    )
    p.add_argument(
        "--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"]
    )
    p.add_argument("--access-log", action="store_true", help="log every request")
    p.set_defaults(func=cmd_datacenter)


def _configure_publish(p: argparse.ArgumentParser) -> None:
    from ..schemes import SCHEMES

    add_volume_args(p)
    add_classify_args(p)
    p.add_argument("--scheme", choices=list(SCHEMES), default="mpvr")
    p.add_argument("-k", type=int, default=None, help="shares needed (default 3; 4 for rss)")
    p.add_argument("-n", type=int, default=None, help="shares (default: one per datacenter)")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=INT",
        help="another public scheme parameter, e.g. d=4, f=6, g=2, precision=64",
    )
    p.add_argument(
        "--datacenter",
        action="append",
        required=True,
        metavar="URL",
        help="datacenter base URL, once per share (share p goes to the p-th)",
    )
    p.add_argument(
        "--volume-id", default=None, help="id on the datacenters (default: from the file name)"
    )
    p.add_argument(
        "--manifest",
        type=Path,
        default=None,
        help="manifest to write (default VOLUME_ID.manifest.json)",
    )
    p.add_argument("--replace", action="store_true", help="replace a volume of the same id")
    p.add_argument(
        "--include-client-token",
        action="store_true",
        help="put the client token (option or env) into the manifest",
    )
    _token_args(p, owner=True, client=True)
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_publish)


def _configure_view(p: argparse.ArgumentParser) -> None:
    p.add_argument("--manifest", required=True, type=Path)
    p.add_argument(
        "--mode",
        choices=["verify", "fast"],
        default="verify",
        help="verify (default): ask all, check, correct, name; fast: ask k",
    )
    p.add_argument("--timeout", type=float, default=30.0, help="per-datacenter seconds")
    add_image_args(p, default="view.png")
    _token_args(p, owner=False, client=True)
    add_view_args(p)
    p.set_defaults(func=cmd_view)


def _configure_volumes(p: argparse.ArgumentParser) -> None:
    p.add_argument("--datacenter", action="append", required=True, metavar="URL")
    p.add_argument("--delete", metavar="VOLUME_ID", default=None, help="delete this volume")
    _token_args(p, owner=True, client=False)
    p.set_defaults(func=cmd_volumes)


COMMANDS = (
    Command("datacenter", "run a datacenter service (FastAPI on uvicorn)", _configure_datacenter),
    Command(
        "publish",
        "pre-classify, share and upload a volume; write a client manifest",
        _configure_publish,
    ),
    Command("view", "render a view through the datacenters and recover it", _configure_view),
    Command("volumes", "list (or delete) the volumes on datacenters (owner)", _configure_volumes),
)


def _token_args(p: argparse.ArgumentParser, *, owner: bool, client: bool) -> None:
    if owner:
        p.add_argument(
            "--owner-token",
            default=None,
            help="owner bearer token (default: $SHARECAST_OWNER_TOKEN)",
        )
    if client:
        p.add_argument(
            "--client-token",
            default=None,
            help="client bearer token (default: $SHARECAST_CLIENT_TOKEN)",
        )


def _owner_token(args: argparse.Namespace) -> str:
    from ..net.auth import OWNER_ENV

    tok = args.owner_token or os.environ.get(OWNER_ENV)
    if not tok:
        raise UsageError(f"give --owner-token or set {OWNER_ENV}")
    return tok


def cmd_datacenter(args: argparse.Namespace) -> int:
    from ..net.auth import Tokens
    from ..net.server import ServerConfig, serve
    from ..net.service import Limits

    limits = Limits(
        max_upload_bytes=args.max_upload_mb * MiB,
        max_image=args.max_image,
        max_samples=args.max_samples,
        max_pending_renders=args.max_queue,
        queue_wait_s=args.queue_wait,
        cache_bytes=args.cache_mb * MiB,
    )
    cfg = ServerConfig(
        store=args.store,
        tokens=Tokens.resolve(args.owner_token, args.client_token),
        host=args.host,
        port=args.port,
        limits=limits,
        tamper=args.tamper,
        preload=args.preload,
        port_file=args.port_file,
        log_level=args.log_level,
        access_log=args.access_log,
    )
    return serve(cfg)


def _int_params(items: list[str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep or not key.isidentifier():
            raise UsageError(f"--param takes KEY=INT, got {item!r}")
        try:
            out[key] = int(val)
        except ValueError:
            raise UsageError(f"--param {key}: {val!r} is not an integer") from None
    return out


def cmd_publish(args: argparse.Namespace) -> int:
    from ..net.auth import CLIENT_ENV
    from ..net.owner import default_volume_id, publish
    from ._volume_cmds import classify_from_args

    vol = load_from_args(args)
    vid = args.volume_id or (default_volume_id(args.volume) if args.volume else "phantom")
    client = None
    if args.include_client_token:
        client = args.client_token or os.environ.get(CLIENT_ENV)
        if not client:
            raise UsageError(f"--include-client-token needs --client-token or {CLIENT_ENV}")
    rgba = classify_from_args(args, vol, quiet=args.quiet)
    res = publish(
        rgba,
        args.datacenter,
        owner_token=_owner_token(args),
        scheme=args.scheme,
        k=args.k,
        n=args.n,
        params=_int_params(args.param),
        volume_id=vid,
        manifest_path=args.manifest or Path(f"{vid}.manifest.json"),
        replace=args.replace,
        client_token=client,
        progress=not args.quiet,
    )
    m = res.manifest
    t = res.timings
    print(
        f"published {m.volume_id!r} as {m.params.describe()} to {len(m.datacenters)} "
        f"datacenters (share {t['share_s']:.1f} s, upload {t['upload_s']:.1f} s, "
        f"{sum(u.nbytes for u in res.uploads) / MiB:.1f} MiB)"
    )
    print(f"manifest: {res.manifest_path}" + (" (contains the client token)" if client else ""))
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from ..net.client import Client

    check_image_path(args)
    with Client(args.manifest, token=args.client_token, timeout=args.timeout) as c:
        cam = camera_from_args(args, c.manifest.geometry)
        res = c.view(cam, mode=args.mode, step=args.step)
    out = write_image(args, res.rgb, res.alpha, camera=cam)
    for r in res.reports:
        extra = f" ({r.detail})" if r.detail else ""
        ms = f"{r.elapsed_ms:.0f} ms" if r.elapsed_ms is not None else "-"
        flag = "  TAMPERING" if r.tampering else ""
        print(f"  share {r.x}  {r.url:<28} {r.status:<10} {ms:>8} {r.nbytes:>10} B{flag}{extra}")
    print(res.summary())
    print(f"wrote {out}")
    if res.tampered and not res.verified:
        print(
            "warning: tampering detected and not corrected; the image is NOT verified",
            file=sys.stderr,
        )
        return 3
    return 0


def cmd_volumes(args: argparse.Namespace) -> int:
    import httpx

    from ..net.auth import bearer
    from ..net.manifest import check_url

    hdr = bearer(_owner_token(args))
    status = 0
    for url in (check_url(u) for u in args.datacenter):
        try:
            if args.delete:
                r = httpx.delete(f"{url}/v1/volumes/{args.delete}", headers=hdr, timeout=30)
            else:
                r = httpx.get(f"{url}/v1/volumes", headers=hdr, timeout=30)
        except httpx.HTTPError as exc:
            print(f"{url}: unreachable ({exc})")
            status = 1
            continue
        try:
            body = r.json()
        except ValueError:  # not JSON: not a sharecast datacenter (a proxy's error page?)
            body = None
        if r.status_code != 200:
            detail = body.get("detail", r.text) if isinstance(body, dict) else r.text[:200]
            print(f"{url}: HTTP {r.status_code}: {detail}")
            status = 1
        elif args.delete:
            print(f"{url}: deleted {args.delete}")
        elif not (isinstance(body, dict) and isinstance(body.get("volumes"), list)):
            print(f"{url}: not a sharecast datacenter answer: {r.text[:200]!r}")
            status = 1
        else:
            vols = body["volumes"]
            print(f"{url}: {len(vols)} volume(s)")
            for v in vols:
                print(
                    f"  {v['volume_id']:<24} share {v['x']} of {v['params']['scheme']} "
                    f"({v['params']['k']}, {v['params']['n']})  {tuple(v['shape'])}  "
                    f"{v['nbytes'] / MiB:.1f} MiB"
                )
    return status
