"""Run one datacenter: uvicorn serving :func:`.app.create_app` (``sharecast datacenter``).

The listening socket is bound here (``SO_REUSEADDR``, so a restarted datacenter gets its
port back at once; port 0 picks a free one) and handed to uvicorn; with ``port_file`` the
actual port is written there (atomically) once bound, which is how
:func:`sharecast.net.cluster.start_datacenters` learns it without racing for free ports.
uvicorn stops gracefully on SIGINT / SIGTERM; the store lock is released on exit.
"""

from __future__ import annotations

import logging
import os
import socket
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .auth import Tokens
from .service import Datacenter, Limits
from .tamper import check_mode

log = logging.getLogger("sharecast.datacenter")


@dataclass(frozen=True)
class ServerConfig:
    """Everything ``sharecast datacenter`` is started with."""

    store: Path
    tokens: Tokens
    host: str = "127.0.0.1"
    port: int = 8700
    limits: Limits = field(default_factory=Limits)
    tamper: str | None = None
    preload: bool = False
    port_file: Path | None = None
    log_level: str = "info"
    access_log: bool = False

    def __post_init__(self) -> None:
        if not 0 <= int(self.port) <= 65535:
            raise ValueError(f"port must be in 0..65535, got {self.port}")
        if self.tamper is not None:
            check_mode(self.tamper)

    def __repr__(self) -> str:
        return (
            f"ServerConfig(store={str(self.store)!r}, host={self.host!r}, port={self.port}, "
            f"tamper={self.tamper!r})"
        )


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (IPv6 when ``host`` contains ':')."""
    fam = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(fam, socket.SOCK_STREAM)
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


def serve(config: ServerConfig) -> int:
    """Run the datacenter until SIGINT / SIGTERM; the exit status."""
    import uvicorn

    from .app import create_app

    logging.basicConfig(
        level=config.log_level.upper(), format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
    dc = Datacenter(config.store, limits=config.limits, tamper=config.tamper)
    if config.tamper:
        log.warning(
            "TEST/DEMO ADVERSARY: this datacenter tampers with its share images (mode %r)",
            config.tamper,
        )
    if dc.store.skipped:
        for vid, why in dc.store.skipped.items():
            log.error("not serving %s: %s", vid, why)
    try:
        sock = bind_socket(config.host, config.port)
    except OSError:
        dc.close()
        raise
    port = sock.getsockname()[1]
    app = create_app(dc, config.tokens, preload=config.preload)
    ucfg = uvicorn.Config(
        app,
        log_level=config.log_level,
        access_log=config.access_log,
        limit_concurrency=256,
        timeout_keep_alive=30,
        timeout_graceful_shutdown=5,
    )
    server = uvicorn.Server(ucfg)
    if config.port_file is not None:
        _write_port(Path(config.port_file), port)
    log.info(
        "datacenter serving %s on http://%s:%d (%d volumes)",
        config.store,
        config.host,
        port,
        len(dc.store.ids()),
    )
    print(f"listening on http://{config.host}:{port}", file=sys.stderr, flush=True)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
    return 0
