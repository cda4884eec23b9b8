"""Who may connect: loopback, a random secret, and the Host/Origin check (DNS rebinding).

The viewer serves the recovered image — the secret the datacenters never see — so only the
person who started it may connect:

* it listens on loopback unless told otherwise (``--host``);
* every request needs the **token**, 256 random bits from :mod:`secrets`, given in the URL
  printed at start (``?token=...``); the page passes it on to its assets and its WebSocket.
  It is compared in constant time and never logged (uvicorn's access log is off);
* the ``Host`` header must name the address the viewer listens on (``127.0.0.1:PORT``,
  ``localhost:PORT``): a page on another site whose name was re-bound to 127.0.0.1 sends
  its own name and is refused (DNS rebinding); the WebSocket's ``Origin`` must be the
  viewer's own origin (no cross-site WebSocket hijacking), and any request that carries an
  ``Origin`` must too.

A refused HTTP request gets 403 with a short reason; a refused WebSocket handshake gets 403.
"""

from __future__ import annotations

import secrets
from collections.abc import Awaitable, Callable, MutableMapping
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")


def new_token() -> str:
    """A fresh 256-bit URL-safe secret."""
    return secrets.token_urlsafe(32)


@dataclass(frozen=True)
class Access:
    """The token and the host names the viewer answers to."""

    token: str
    host: str
    port: int
    extra_hosts: tuple[str, ...] = field(default=())

    @property
    def names(self) -> tuple[str, ...]:
        base = LOOPBACK_NAMES if self.host in ("127.0.0.1", "localhost", "::1") else ()
        return tuple(dict.fromkeys((*base, _bracket(self.host), *self.extra_hosts)))

    @property
    def hosts(self) -> frozenset[str]:
        return frozenset(f"{n}:{self.port}" for n in self.names)

    @property
    def origins(self) -> frozenset[str]:
        return frozenset(f"http://{h}" for h in self.hosts)

    def url(self, path: str = "/") -> str:
        """The URL to open (with the token)."""
        return f"http://{_bracket(self.host)}:{self.port}{path}?token={self.token}"

    def token_ok(self, given: str | None) -> bool:
        return given is not None and secrets.compare_digest(given.encode(), self.token.encode())

    def why_refused(self, scope: Scope) -> str:
        """``""`` if the request may go on, else the reason (no secret in it)."""
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        if headers.get("host", "") not in self.hosts:
            return "wrong Host header"
        origin = headers.get("origin")
        if scope["type"] == "websocket" and origin is None:
            return "missing Origin header"
        if origin is not None and origin not in self.origins:
            return "wrong Origin header"
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        if not self.token_ok((query.get("token") or [None])[0]):
            return "missing or wrong token (use the URL the viewer printed)"
        return ""


def _bracket(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


class AccessMiddleware:
    """ASGI middleware that refuses what :meth:`Access.why_refused` refuses."""

    def __init__(self, app: ASGIApp, access: Access) -> None:
        self.app, self.access = app, access

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        why = self.access.why_refused(scope)
        if not why:
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008, "reason": why})
            return
        body = f"refused: {why}\n".encode()
        await send(
            {
                "type": "http.response.start",
                "status": 403,
                "headers": [
                    (b"content-type", b"text/plain; charset=utf-8"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})
