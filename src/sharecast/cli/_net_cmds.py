"""``sharecast keys``, ``datacenter``, ``publish``, ``view`` and ``volumes``: the networked parties.

Credentials are Ed25519 key pairs (``sharecast keys new``). A datacenter gets public keys only
(``--owner-key``, ``--client-keys``) and its ``--id``; the owner and clients sign every
request with a private key read from a file (``--key FILE``, or the environment variable
``SHARECAST_OWNER_KEY`` / ``SHARECAST_CLIENT_KEY`` naming the file) — never a secret on the
command line. ``https://`` is verified against ``--ca FILE`` (default: the system's trust
store); plain ``http://`` is only for loopback unless ``--insecure-http``.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import time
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
    options_from_args,
    parse_view_controls,
    random_volume_id,
    warn_if_blank,
    write_image,
)
from ._share_cmds import (
    add_correct_arg,
    add_require_args,
    report_guarantee,
    required_level,
    should_write,
)
from ._volume_cmds import add_classify_args
from ._withhold import add_withhold_args, withhold_from_args

MiB = 1 << 20


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return v


def _transport_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--ca", type=Path, default=None, help="PEM file of CA certificates to trust for https://"
    )
    p.add_argument(
        "--insecure-http",
        action="store_true",
        help="allow plain http:// to non-loopback hosts (prints a warning; do not use with "
        "patient data)",
    )


def _key_arg(p: argparse.ArgumentParser, role: str) -> None:
    env = "SHARECAST_OWNER_KEY" if role == "owner" else "SHARECAST_CLIENT_KEY"
    p.add_argument(
        "--key",
        type=Path,
        default=None,
        help=f"the {role}'s private key file (default: the file ${env} names)",
    )


def _configure_keys(p: argparse.ArgumentParser) -> None:
    ks = p.add_subparsers(dest="keys_command", metavar="ACTION", required=True)
    q = ks.add_parser("new", help="write NAME.key (private, 0600) and NAME.pub")
    role = q.add_mutually_exclusive_group(required=True)
    role.add_argument("--owner", action="store_true", help="the owner's key (publish, volumes)")
    role.add_argument("--client", action="store_true", help="a client's key (view)")
    q.add_argument("-o", "--out", type=Path, required=True, help="folder to write into")
    q.add_argument("--name", default=None, help="file name stem (default owner / client)")
    q.set_defaults(func=cmd_keys_new)


def _configure_datacenter(p: argparse.ArgumentParser) -> None:
    p.add_argument("--store", required=True, type=Path, help="folder of the share store")
    p.add_argument("--id", required=True, help="this datacenter's id (requests name it)")
    p.add_argument(
        "--owner-key", required=True, type=Path, help="the owner's public key file (.pub)"
    )
    p.add_argument(
        "--client-keys",
        required=True,
        type=Path,
        help="client public keys, one per line; re-read when the file changes (remove a "
        "line to revoke)",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default loopback)")
    p.add_argument("--port", type=int, default=8700, help="port (default 8700; 0 = any free)")
    p.add_argument(
        "--port-file", type=Path, default=None, help="write the port actually bound to this file"
    )
    p.add_argument("--tls-cert", type=Path, default=None, help="serve HTTPS: certificate (PEM)")
    p.add_argument("--tls-key", type=Path, default=None, help="serve HTTPS: its private key")
    p.add_argument(
        "--insecure-http",
        action="store_true",
        help="allow plain HTTP on a non-loopback address (not for patient data)",
    )
    g = p.add_argument_group("limits")
    g.add_argument(
        "--max-upload-mb", type=_positive_int, default=4096, help="upload cap (default 4096)"
    )
    g.add_argument(
        "--max-image",
        type=_positive_int,
        default=2048,
        help="largest image side in pixels (default 2048)",
    )
    g.add_argument(
        "--max-samples", type=_positive_int, default=16384, help="most samples per ray (16384)"
    )
    g.add_argument(
        "--max-render-cost",
        type=_positive_int,
        default=2048 * 2048 * 1024,
        help="largest pixels x samples of one render (default 2048² x 1024)",
    )
    g.add_argument(
        "--per-client",
        type=_positive_int,
        default=2,
        help="renders one client key may have admitted at once (default 2); more get 429",
    )
    g.add_argument(
        "--max-queue",
        type=_positive_int,
        default=8,
        help="renders admitted at once, running + waiting (default 8); more get 503",
    )
    g.add_argument(
        "--queue-wait",
        type=_positive_float,
        default=30.0,
        help="seconds a render may wait to start before 503 (default 30)",
    )
    g.add_argument(
        "--cache-mb",
        type=_positive_int,
        default=4096,
        help="memory for loaded bricks of share volumes, least recently used dropped first "
        "(default 4096: the present bricks of a 512x512x2000 CT with 40%% of its bricks "
        "present under SR-MPVR, 25 bytes per voxel); a view needing more is refused (507)",
    )
    p.add_argument("--preload", action="store_true", help="load every stored volume at start")
    p.add_argument(
        "--threads",
        type=_positive_int,
        default=None,
        help="render threads (default: SHARECAST_THREADS, else every core this process may "
        "use; never more than those cores)",
    )
    p.add_argument(
        "--dask",
        metavar="SCHEDULER_ADDRESS",
        default=None,
        help="render on a Dask cluster: a scheduler address (tcp://host:8786) or local:N "
        "(N worker processes here); the workers must see --store under the same path "
        "(needs the [dask] extra)",
    )
    p.add_argument(
        "--tamper",
        choices=["pixels", "image", "shift", "collude"],
        default=None,
        help="TEST/DEMO ADVERSARY: alter the share images this datacenter sends (collude: "
        "act as one coalition with every other datacenter started so, see net/tamper.py)",
    )
    p.add_argument(
        "--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"]
    )
    p.add_argument("--access-log", action="store_true", help="log every request")
    p.set_defaults(func=cmd_datacenter)


def _configure_publish(p: argparse.ArgumentParser) -> None:
    from ..schemes import schemes
    from ._xray_args import add_attenuation_args

    add_volume_args(p)
    add_classify_args(p, several=True)
    add_withhold_args(p)
    add_attenuation_args(p)
    p.add_argument("--scheme", choices=[s.name for s in schemes()], default="mpvr")
    p.add_argument("-k", type=int, default=None, help="shares needed (default 3; 4 for rss)")
    p.add_argument("-n", type=int, default=None, help="shares (default: one per datacenter)")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=INT",
        help="another public scheme parameter, e.g. d=4, f=6, g=2, precision=64, mu_max=10000",
    )
    p.add_argument(
        "--datacenter",
        action="append",
        default=None,
        metavar="ID=URL",
        help="datacenter id and base URL, once per share (share p goes to the p-th)",
    )
    p.add_argument(
        "--spool",
        type=Path,
        default=None,
        metavar="DIR",
        help="folder for the share files until every datacenter stored its share "
        "(default MANIFEST.publish/; removed after success, kept for --resume)",
    )
    p.add_argument(
        "--shares",
        type=Path,
        default=None,
        metavar="DIR",
        help="publish the share files `sharecast share -o DIR` wrote (DIR/share_P/share.bin "
        "to the P-th datacenter) instead of sharing a volume here",
    )
    p.add_argument(
        "--sparse",
        action="store_true",
        help="share brick by brick and send only bricks with opacity (opacity rounded to "
        "8 bits, what the datacenters then render); default: sparse when the opacity "
        "already is 8-bit, else today's dense format",
    )
    again = p.add_mutually_exclusive_group()
    again.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="DIR",
        help="finish an interrupted publish from its folder: each datacenter continues "
        "where its upload stopped (nothing else is read or shared again)",
    )
    again.add_argument(
        "--rollback",
        type=Path,
        default=None,
        metavar="DIR",
        help="undo an interrupted publish: delete its shares and partial uploads on every "
        "datacenter, then its folder",
    )
    p.add_argument(
        "--volume-id",
        default=None,
        help="id on the datacenters: random (128 bits) unless given, and only a random id "
        "(32 hex digits, from an earlier publish's manifest, for --replace) is accepted; "
        "a name goes in --label",
    )
    p.add_argument(
        "--label",
        default=None,
        help="a human name kept only in the signed manifest (never sent to a datacenter)",
    )
    p.add_argument(
        "--manifest",
        type=Path,
        default=None,
        help="manifest to write (default VOLUME_ID.manifest.json)",
    )
    p.add_argument("--replace", action="store_true", help="replace a volume of the same id")
    _key_arg(p, "owner")
    _transport_args(p)
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_publish)


def _configure_view(p: argparse.ArgumentParser) -> None:
    from ._xray_args import add_xray_view_args

    add_xray_view_args(p)
    p.add_argument("--manifest", required=True, type=Path)
    p.add_argument(
        "--owner-key",
        required=True,
        type=Path,
        help="the owner's public key (.pub): the manifest's signature is checked with it",
    )
    p.add_argument(
        "--mode",
        choices=["verify", "fast"],
        default="verify",
        help="verify (default): ask all, check, correct, name; fast: ask k",
    )
    p.add_argument("--timeout", type=_positive_float, default=30.0, help="per-datacenter seconds")
    p.add_argument(
        "--hedge-after",
        type=_positive_float,
        default=1.0,
        help="fast mode: ask one more datacenter when k answers are not in after this many "
        "seconds (default 1)",
    )
    p.add_argument(
        "--preset",
        default="",
        help="which preset of a publication of several (publish --preset A --preset B) to "
        "view; default the first",
    )
    add_image_args(p, default="view.png")
    add_correct_arg(p)
    add_require_args(
        p,
        default_help="verified in verify mode with more than k datacenters, unchecked in fast mode",
    )
    _key_arg(p, "client")
    _transport_args(p)
    add_view_args(p)
    p.set_defaults(func=cmd_view)


def _configure_volumes(p: argparse.ArgumentParser) -> None:
    p.add_argument("--datacenter", action="append", required=True, metavar="ID=URL")
    p.add_argument("--delete", metavar="VOLUME_ID", default=None, help="delete this volume")
    _key_arg(p, "owner")
    _transport_args(p)
    p.set_defaults(func=cmd_volumes)


COMMANDS = (
    Command("keys", "make an Ed25519 key pair for the owner or a client", _configure_keys),
    Command("datacenter", "run a datacenter service (FastAPI on uvicorn)", _configure_datacenter),
    Command(
        "publish",
        "pre-classify, share and upload a volume; write a signed manifest",
        _configure_publish,
    ),
    Command("view", "render a view through the datacenters and recover it", _configure_view),
    Command("volumes", "list (or delete) the volumes on datacenters (owner)", _configure_volumes),
)


def cmd_keys_new(args: argparse.Namespace) -> int:
    from ..net.keys import PrivateKey, write_key_pair

    role = "owner" if args.owner else "client"
    name = args.name or role
    key = PrivateKey.generate(name)
    path = write_key_pair(key, args.out, name)
    print(f"wrote {path} (private, mode 0600) and {path.with_suffix('.pub')}")
    print(f"key id {key.id}")
    if role == "owner":
        print("give the .pub file to every datacenter (--owner-key) and to clients (view)")
    else:
        print("add the .pub line to every datacenter's --client-keys file")
    return 0


def cmd_datacenter(args: argparse.Namespace) -> int:
    from ..net.server import ServerConfig, serve
    from ..net.service import Limits

    limits = Limits(
        max_upload_bytes=args.max_upload_mb * MiB,
        max_image=args.max_image,
        max_samples=args.max_samples,
        max_pending_renders=args.max_queue,
        queue_wait_s=args.queue_wait,
        cache_bytes=args.cache_mb * MiB,
        max_render_cost=args.max_render_cost,
        max_queued_cost=max(args.max_render_cost, 4 * args.max_render_cost),
        per_client_renders=args.per_client,
    )
    cfg = ServerConfig(
        store=args.store,
        datacenter_id=args.id,
        owner_key=args.owner_key,
        client_keys=args.client_keys,
        host=args.host,
        port=args.port,
        limits=limits,
        tamper=args.tamper,
        preload=args.preload,
        port_file=args.port_file,
        log_level=args.log_level,
        access_log=args.access_log,
        tls_cert=args.tls_cert,
        tls_key=args.tls_key,
        insecure_http=args.insecure_http,
        dask=args.dask,
        threads=args.threads,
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


def _preset_volume_id(vid: str, i: int) -> str:
    """The volume id of the i-th preset (i >= 1) of a publish under ``vid``: derived from the
    random id and the position only (no preset or file name reaches a datacenter), so a
    ``--replace`` with the same presets in the same order replaces the same volumes."""
    return hashlib.sha256(f"sharecast-preset-volume/{vid}/{i}".encode()).hexdigest()[:32]


def cmd_publish(args: argparse.Namespace) -> int:
    """Publish one preset, or several (one sharing each, under one signed manifest whose
    ``presets`` list names each sharing's volume id, nonce and upload digests)."""
    import copy

    from ..net.owner import merge_presets, publish
    from ._volume_cmds import classify_from_args

    if args.resume is not None or args.rollback is not None:
        return _publish_again(args)
    vid = random_volume_id(args.volume_id)  # before anything is read or sent
    if not args.datacenter:
        raise UsageError("give --datacenter ID=URL once per share (or --resume/--rollback DIR)")
    if args.shares is not None:
        return _publish_files(args)
    vol = load_from_args(args)
    from ..schemes import get_scheme

    scheme = get_scheme(args.scheme)
    presets: list[str | None] = list(args.preset or [None])
    if len(set(presets)) != len(presets):
        raise UsageError(f"--preset repeats a name: {presets}")
    if not scheme.pre_classified and len(presets) > 1:
        raise UsageError(f"--scheme {scheme.name} has no colours: give at most one --preset")
    path = args.manifest or Path(f"{vid}.manifest.json")
    results = []
    for i, name in enumerate(presets):
        one = copy.copy(args)
        one.preset = name
        if scheme.pre_classified:
            rgba = withhold_from_args(args, vol, classify_from_args(one, vol, quiet=args.quiet))
        else:
            from ._xray_args import owner_input

            rgba = owner_input(args, vol, scheme.params(**_int_params(args.param)))
        res = publish(
            rgba,
            args.datacenter,
            key=args.key,
            scheme=args.scheme,
            k=args.k,
            n=args.n,
            params=_int_params(args.param),
            volume_id=vid if i == 0 else _preset_volume_id(vid, i),
            label=args.label,
            manifest_path=path if len(presets) == 1 else None,
            replace=args.replace,
            ca=args.ca,
            insecure_http=args.insecure_http,
            progress=not args.quiet,
            spool=args.spool if len(presets) == 1 or args.spool is None else args.spool / str(i),
            sparse=True if args.sparse else None,
        )
        results.append(res)
        m = res.manifest
        t = res.timings
        what = f" (preset {name})" if len(presets) > 1 else ""
        print(
            f"published volume {m.volume_id}{what} as {m.params.describe()} to "
            f"{len(m.datacenters)} datacenters (share {t['share_s']:.1f} s, upload "
            f"{t['upload_s']:.1f} s, {sum(u.nbytes for u in res.uploads) / MiB:.1f} MiB)"
        )
    if len(presets) > 1:
        merged = merge_presets(
            [(str(n), r) for n, r in zip(presets, results, strict=True)],
            key=args.key,
            manifest_path=path,
        )
        names = ", ".join(merged.preset_names)
        print(f"signed manifest: {path} (presets: {names}; view --preset NAME)")
    else:
        print(f"signed manifest: {results[0].manifest_path}")
    return 0


def _publish_files(args: argparse.Namespace) -> int:
    """``publish --shares DIR``: the share files of ``sharecast share``, one per datacenter."""
    from ..net.owner import publish_files
    from ._share_cmds import SHARE_FILE

    files = [args.shares / f"share_{p}" / SHARE_FILE for p in range(1, len(args.datacenter) + 1)]
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise UsageError(f"no share file {missing[0]} (one per --datacenter)")
    t0 = time.perf_counter()
    res = publish_files(
        files, args.datacenter, key=args.key, label=args.label,
        manifest_path=args.manifest or Path(f"{args.shares.name}.manifest.json"),
        replace=args.replace, ca=args.ca, insecure_http=args.insecure_http,
        progress=not args.quiet, spool=args.spool,
    )  # fmt: skip
    m = res.manifest
    sent = sum(u.nbytes for u in res.uploads)
    print(
        f"published volume {m.volume_id} as {m.params.describe()} to {len(m.datacenters)} "
        f"datacenters ({sent / MiB:.1f} MiB in {time.perf_counter() - t0:.1f} s)"
    )
    print(f"signed manifest: {res.manifest_path}")
    return 0


def _publish_again(args: argparse.Namespace) -> int:
    """``publish --resume DIR`` / ``--rollback DIR``."""
    from ..net.owner import resume, rollback

    if args.resume is not None:
        res = resume(
            args.resume, key=args.key, ca=args.ca, insecure_http=args.insecure_http,
            progress=not args.quiet,
        )  # fmt: skip
        m = res.manifest
        sent = sum(u.nbytes for u in res.uploads if u.seconds > 0)
        print(
            f"published volume {m.volume_id} as {m.params.describe()} to "
            f"{len(m.datacenters)} datacenters (resumed: {sent / MiB:.1f} MiB sent)"
        )
        print(f"signed manifest: {res.manifest_path}")
        return 0
    done = rollback(args.rollback, key=args.key, ca=args.ca, insecure_http=args.insecure_http)
    for url, what in done.items():
        print(f"{url}: {what}")
    left = [u for u, w in done.items() if w.startswith("unreachable")]
    if left:
        print(f"{len(left)} datacenter(s) unreachable: run --rollback {args.rollback} again")
        return 1
    print(f"rolled back on every datacenter; removed {args.rollback}")
    return 0


def check_view_args(args: argparse.Namespace) -> None:
    """Refuse view options that cannot describe a camera (one line, no traceback)."""
    parse_view_controls(args)  # malformed or empty crop bounds, before any request
    for name in ("azimuth", "elevation"):
        value = getattr(args, name)
        if value is not None and not math.isfinite(value):
            raise UsageError(f"--{name} must be a finite number of degrees")
    if not (math.isfinite(args.fov) and 0.1 <= args.fov <= 170.0):
        raise UsageError(f"--fov must be in 0.1..170 degrees, got {args.fov:g}")
    if not (math.isfinite(args.zoom) and args.zoom > 0):
        raise UsageError(f"--zoom must be > 0, got {args.zoom:g}")
    if args.step is not None and not (math.isfinite(args.step) and args.step > 0):
        raise UsageError(f"--step must be > 0 world units, got {args.step:g}")
    if any(v < 1 for v in args.size):
        raise UsageError(f"--size must be positive, got {' '.join(map(str, args.size))}")


def cmd_view(args: argparse.Namespace) -> int:
    from ..net.client import Client

    check_view_args(args)
    check_image_path(args)
    with Client(
        args.manifest,
        key=args.key,
        owner_key=args.owner_key,
        ca=args.ca,
        insecure_http=args.insecure_http,
        timeout=args.timeout,
    ) as c:
        from ..render.patient import PatientFrame

        direction = c.manifest.direction  # public geometry, signed; None in old manifests
        n_asked = len(c.manifest.datacenters)  # verify mode asks every one
        cam = camera_from_args(args, c.manifest.geometry)
        hedge = args.hedge_after if args.mode == "fast" else None
        opts = options_from_args(
            args,
            preset=args.preset,
            frame=PatientFrame.of(c.manifest.geometry, direction=direction),
        )
        res = c.view(
            cam,
            mode=args.mode,
            step=args.step,
            hedge_after=hedge,
            correct=args.correct,
            options=opts,
        )
    from ..schemes import XRayRecovery

    required = required_level(args, checked=args.mode == "verify" and n_asked > res.guarantee.k)
    write = should_write(res, args, required)
    out = None
    if write:
        rgb = res.rgb
        if isinstance(res.recovery, XRayRecovery):  # the xray scheme: window/level at view time
            from ._xray_args import xray_picture

            rgb = xray_picture(args, res.recovery.ray_sum)
        warn_if_blank(opts, res.alpha)
        out = write_image(args, rgb, res.alpha, camera=cam)
    for r in res.reports:
        extra = f" ({r.detail})" if r.detail else ""
        ms = f"{r.elapsed_ms:.0f} ms" if r.elapsed_ms is not None else "-"
        flag = "  TAMPERING" if r.tampering else ""
        print(f"  share {r.x}  {r.url:<28} {r.status:<12} {ms:>8} {r.nbytes:>10} B{flag}{extra}")
    print(res.summary())
    if out is not None:
        print(f"wrote {out}")
    return report_guarantee(res, required=required, wrote=write)


def cmd_volumes(args: argparse.Namespace) -> int:
    import hashlib

    import httpx

    from ..net.auth import OWNER_KEY_ENV, Signer
    from ..net.client import resolve_private_key
    from ..net.owner import parse_endpoint
    from ..net.transport import check_transport, ssl_context

    signer = Signer(resolve_private_key(args.key, OWNER_KEY_ENV, "owner", "--key"))
    empty = hashlib.sha256(b"").digest()
    status = 0
    eps = [parse_endpoint(d) for d in args.datacenter]
    for _dc, url in eps:
        check_transport(url, insecure_http=args.insecure_http)
    with httpx.Client(timeout=30, verify=ssl_context(args.ca)) as http:
        for dc, url in eps:
            method = "DELETE" if args.delete else "GET"
            target = f"{url}/v1/volumes/{args.delete}" if args.delete else f"{url}/v1/volumes"
            try:
                r = http.request(method, target, headers=signer.headers(method, target, dc, empty))
            except httpx.HTTPError as exc:
                print(f"{dc} {url}: unreachable or TLS refused ({exc})")
                status = 1
                continue
            try:
                body = r.json()
            except ValueError:  # not JSON: not a sharecast datacenter (a proxy's error page?)
                body = None
            if r.status_code != 200:
                detail = body.get("detail", r.text) if isinstance(body, dict) else r.text[:200]
                print(f"{dc} {url}: HTTP {r.status_code}: {detail}")
                status = 1
            elif args.delete:
                print(f"{dc} {url}: deleted {args.delete}")
            elif not (isinstance(body, dict) and isinstance(body.get("volumes"), list)):
                print(f"{dc} {url}: not a sharecast datacenter answer: {r.text[:200]!r}")
                status = 1
            else:
                vols = body["volumes"]
                print(f"{dc} {url}: {len(vols)} volume(s)")
                for v in vols:
                    print(
                        f"  {v['volume_id']:<34} share {v['x']} of {v['params']['scheme']} "
                        f"({v['params']['k']}, {v['params']['n']})  {tuple(v['shape'])}  "
                        f"{v['nbytes'] / MiB:.1f} MiB"
                    )
    return status
