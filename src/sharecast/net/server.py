"""Run one datacenter: uvicorn serving :func:`.app.create_app` (``sharecast datacenter``).

The listening socket is bound here (``SO_REUSEADDR``, so a restarted datacenter gets its
port back at once; port 0 picks a free one) and handed to uvicorn; with ``port_file`` the
actual port is written there (atomically) once bound, which is how
:func:`sharecast.net.cluster.start_datacenters` learns it without racing for free ports.
uvicorn stops gracefully on SIGINT / SIGTERM; the store lock is released on exit.

A datacenter is started with its id and **public** keys only (:mod:`.auth`); with
``tls_cert`` / ``tls_key`` it serves HTTPS. Listening on a non-loopback address without TLS
is refused unless ``insecure_http`` (then a warning is logged). No ``server`` banner.
"""

from __future__ import annotations

import logging
import math
import os
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .auth import WINDOW_S, Verifier, check_datacenter_id
from .errors import ConfigError
from .keys import shown_path
from .service import Datacenter, Limits
from .tamper import check_mode
from .transport import is_loopback

log = logging.getLogger("sharecast.datacenter")


@dataclass(frozen=True)
class ServerConfig:
    """Everything ``sharecast datacenter`` is started with."""

    store: Path
    datacenter_id: str
    owner_key: Path
    client_keys: Path
    host: str = "127.0.0.1"
    port: int = 8700
    limits: Limits = field(default_factory=Limits)
    tamper: str | None = None
    preload: bool = False
    port_file: Path | None = None
    log_level: str = "info"
    access_log: bool = False
    tls_cert: Path | None = None
    tls_key: Path | None = None
    insecure_http: bool = False
    window_s: float = WINDOW_S
    dask: str | None = None  # scheduler address or local:N (net.dask_backend)
    threads: int | None = None  # render threads (None: SHARECAST_THREADS, else the cores given)

    def __post_init__(self) -> None:
        if not 0 <= int(self.port) <= 65535:
            raise ConfigError(f"port must be in 0..65535, got {self.port}")
        check_datacenter_id(self.datacenter_id)
        if self.tamper is not None:
            check_mode(self.tamper)
        if (self.tls_cert is None) != (self.tls_key is None):
            raise ConfigError("give both --tls-cert and --tls-key (or neither)")
        if self.tls_cert is None and not is_loopback(self.host) and not self.insecure_http:
            raise ConfigError(
                f"refusing to serve plain HTTP on {self.host} (not loopback): give "
                "--tls-cert and --tls-key, or --insecure-http at your own risk"
            )
        if not self.window_s > 0:
            raise ConfigError("the signature window must be positive")
        if self.threads is not None and not 1 <= int(self.threads) <= 4096:
            raise ConfigError(f"--threads must be 1 .. 4096, got {self.threads}")

    @property
    def tls(self) -> bool:
        return self.tls_cert is not None

    def __repr__(self) -> str:
        return (
            f"ServerConfig(store={str(self.store)!r}, host={self.host!r}, port={self.port}, "
            f"tamper={self.tamper!r})"
        )


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (IPv6 when ``host`` contains ':').

    Made with ``proto=IPPROTO_TCP``: asyncio sets ``TCP_NODELAY`` on an accepted connection
    only when its socket says so (``proto 0`` left Nagle on, and an answer written as headers
    then body waited ~40 ms for the client's delayed ACK).
    """
    fam = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(fam, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise OSError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def _write_port(path: Path, port: int) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(f"{port}\n")
    os.replace(tmp, path)


#: the render threads' idle policy a datacenter runs with unless its environment names one
WAIT_POLICY = "PASSIVE"


def passive_render_threads() -> str:
    """Make the render threads of this process sleep, not spin, while they wait for work:
    ``OMP_WAIT_POLICY=PASSIVE`` unless the environment already sets it; returns the policy
    in effect. (:mod:`sharecast.engine` sets the same default when it is imported; this
    makes the datacenter's policy explicit and logged.)

    The engine's OpenMP runtime (GNU libgomp) lets idle worker threads spin before they
    sleep, after every parallel render, unless told to be passive. A datacenter shares its
    cores — with its own event loop and TLS, with other datacenters on one host
    (``sharecast demo``, the viewer's ``--demo``) — and the spinning threads take the
    cores the others need. Measured with ``benchmarks/viewer.py --overhead`` on main
    7015050 (numba's libgomp layer; 5 local datacenters, fast frames of 32²): 28–33 ms per
    frame spinning (``--dc-spin 300000``), 17 ms passive. libgomp reads the variable
    when it is loaded, when the engine is imported, so this runs before the datacenter is
    built.
    """
    return os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)


def cores_given() -> int:
    """The cores this process may run on (its CPU affinity mask; ``os.cpu_count()`` where
    the platform has no affinity)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def render_threads(requested: int | None) -> int:
    """Bound the engine's threads per render: ``requested`` (``--threads``), else
    ``SHARECAST_THREADS``, else the cores given; never more than the cores given, so a
    datacenter does not oversubscribe them (one render runs at a time: ``net/pool.py``).
    Returns the bound in effect."""
    from .. import engine

    n = requested if requested is not None else (engine.env_threads() or 0)
    cores = cores_given()
    n = cores if n <= 0 else min(int(n), cores)
    engine.set_threads(n)
    return n


def serve(config: ServerConfig) -> int:
    """Run the datacenter until SIGINT / SIGTERM; the exit status."""
    policy = passive_render_threads()
    import uvicorn

    from .app import create_app

    logging.basicConfig(
        level=config.log_level.upper(), format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
    for flag, f in (("--tls-cert", config.tls_cert), ("--tls-key", config.tls_key)):
        if f is not None and not Path(f).is_file():  # never echo what may be key text
            raise ConfigError(f"{flag}: no file {shown_path(f)}")
    verifier = Verifier.from_files(
        config.datacenter_id, config.owner_key, config.client_keys, window=config.window_s
    )
    # refuse whatever was signed before this process (its nonce cache is empty): from the
    # next whole second on (timestamps are whole seconds), and listen only from then on
    verifier.not_before = math.ceil(time.time())
    if policy.upper() != WAIT_POLICY:
        log.info("render threads wait with OMP_WAIT_POLICY=%s (from the environment)", policy)
    threads = render_threads(config.threads)
    log.info("render threads: %d (of %d cores given)", threads, cores_given())
    if not config.tls:
        log.warning(
            "serving plain HTTP%s", "" if is_loopback(config.host) else " (--insecure-http)"
        )
    if config.dask:
        from .dask_backend import DaskDatacenter

        dc: Datacenter = DaskDatacenter(
            config.store, dask=config.dask, limits=config.limits, tamper=config.tamper
        )
        log.info("rendering on the Dask cluster at %s", dc.backend.address)  # type: ignore[attr-defined]
    else:
        dc = Datacenter(config.store, limits=config.limits, tamper=config.tamper)
    if config.tamper:
        log.warning(
            "TEST/DEMO ADVERSARY: this datacenter tampers with its share images (mode %r)",
            config.tamper,
        )
    if dc.store.skipped:
        for vid, why in dc.store.skipped.items():
            log.error("not serving %s: %s", vid, why)
    time.sleep(max(0.0, verifier.not_before - time.time()))
    try:
        sock = bind_socket(config.host, config.port)
    except OSError:
        dc.close()
        raise
    port = sock.getsockname()[1]
    app = create_app(dc, verifier, tls=config.tls, preload=config.preload)
    ucfg = uvicorn.Config(
        app,
        log_level=config.log_level,
        access_log=config.access_log,
        limit_concurrency=256,
        timeout_keep_alive=30,
        timeout_graceful_shutdown=5,
        server_header=False,
        ssl_certfile=str(config.tls_cert) if config.tls_cert else None,
        ssl_keyfile=str(config.tls_key) if config.tls_key else None,
    )
    server = uvicorn.Server(ucfg)
    if config.port_file is not None:
        _write_port(Path(config.port_file), port)
    scheme = "https" if config.tls else "http"
    log.info(
        "datacenter %s serving %s on %s://%s:%d (%d volumes)",
        config.datacenter_id,
        config.store,
        scheme,
        config.host,
        port,
        len(dc.store.ids()),
    )
    print(f"listening on {scheme}://{config.host}:{port}", file=sys.stderr, flush=True)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
    return 0
