"""The viewer's web application: one page, its assets, one WebSocket (FastAPI, no build step).

Routes (every one behind :class:`~.access.AccessMiddleware`: Host, Origin, token):

``GET /?token=T``             the page (``static/index.html`` with the token filled in)
``GET /static/NAME?token=T``  ``viewer.js`` / ``viewer.css``, served from the installed package
``WS  /ws?token=T``           the protocol below

Protocol. Browser → viewer: JSON text messages ``{"t": TYPE, "eid": N, ...}`` (``eid`` the
browser's event counter), TYPE one of ``orbit`` (``dx``, ``dy``: drag in fractions of the
image height), ``pan`` (the same), ``zoom`` (``f``: factor, > 1 closer), ``roll`` (``deg``),
``end`` (the drag ended: settle now), ``reset``, ``view`` (``name``: anterior … inferior),
``fit``, ``projection`` (``value``), ``camera`` (``camera``: a
:meth:`~sharecast.render.Camera.to_dict`), ``refresh``; ``options`` (view-time controls,
:func:`~.session.options_from_controls`: ``opacity_scale``, ``crop``, ``clip``, ``jitter``,
``preset``; ``live``: a slider still moving — fast frames, verify on ``end``), ``xray``
(``window``, ``level``, ``transmission``, ``colormap``, ``auto``: re-rendered here from the
last ray sum, no datacenter request).
Viewer → browser: a frame is one binary message ``[u32 big-endian n][n bytes of JSON header]
[PNG]`` (header: :meth:`~.session.Frame.header`); status-only updates (liveness probe, a
frame that failed) are JSON text ``{"t": "status", "status": [...], "error": "..."}``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import struct
from collections.abc import AsyncIterator
from importlib.resources import files
from typing import Any

from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, Response

from ..render import INTERACTIVE_TAU
from ._netclient import Credentials, FrameClient
from .access import Access, AccessMiddleware
from .session import Frame, Session, Settings

STATIC = ("viewer.js", "viewer.css")
MAX_MESSAGE = 4096
_TYPES = {"js": "text/javascript; charset=utf-8", "css": "text/css; charset=utf-8"}


def _asset(name: str) -> str:
    return files("sharecast.viewer").joinpath("static", name).read_text(encoding="utf-8")


def pack_frame(frame: Frame) -> bytes:
    head = json.dumps(frame.header()).encode()
    return struct.pack(">I", len(head)) + head + frame.png


class Hub:
    """The connected pages of one viewer: every frame and status update goes to all."""

    def __init__(self) -> None:
        self.sockets: set[WebSocket] = set()
        self.session: Session | None = None
        self.loop: asyncio.AbstractEventLoop | None = None
        self.frames = 0

    async def _send(self, data: bytes | str) -> None:
        for ws in list(self.sockets):
            try:
                if isinstance(data, bytes):
                    await ws.send_bytes(data)
                else:
                    await ws.send_text(data)
            except (RuntimeError, WebSocketDisconnect, OSError):
                self.sockets.discard(ws)

    async def frame(self, frame: Frame) -> None:
        self.frames += 1
        await self._send(pack_frame(frame))

    async def status(self, msg: dict[str, Any]) -> None:
        await self._send(json.dumps(msg))


def _headers(access: Access) -> dict[str, str]:
    ws = " ".join(f"ws://{h}" for h in sorted(access.hosts))
    return {
        "Cache-Control": "no-store",
        "Referrer-Policy": "no-referrer",
        "X-Content-Type-Options": "nosniff",
        "Content-Security-Policy": (
            "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
            f"connect-src {ws}; frame-ancestors 'self' http://localhost:* http://127.0.0.1:*; "
            "base-uri 'none'; form-action 'none'"
        ),
    }


def build_app(
    manifest: Any,
    creds: Credentials,
    settings: Settings,
    access: Access,
    *,
    title: str = "sharecast viewer",
) -> tuple[Any, Hub]:
    """The ASGI application (wrapped in the access check) and its :class:`Hub`."""
    hub = Hub()

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        client = await asyncio.to_thread(FrameClient, manifest, creds)
        hub.loop = asyncio.get_running_loop()
        hub.session = Session(client, settings, hub.frame, hub.status)
        hub.session.start()
        try:
            yield
        finally:
            await hub.session.stop()

    app = FastAPI(lifespan=lifespan, docs_url=None, redoc_url=None, openapi_url=None)
    headers = _headers(access)

    @app.get("/")
    async def page() -> HTMLResponse:
        cfg = {
            "width": settings.width,
            "height": settings.height,
            "label": title,
            "views": ["anterior", "posterior", "left", "right", "superior", "inferior"],
        }
        if hub.session is not None:
            cfg |= {
                "scheme": hub.session.scheme,
                "presets": list(hub.session.presets),
                "box": list(hub.session.box),
                "tau": hub.session.options.tau,  # the settled frames' τ (null: exact)
                "vtk_tau": INTERACTIVE_TAU,
            }
        html = (
            _asset("index.html")
            .replace("{{TOKEN}}", access.token)
            .replace("{{TITLE}}", _escape(title))
            .replace("{{CONFIG}}", _escape(json.dumps(cfg)))
        )
        return HTMLResponse(html, headers=headers)

    @app.get("/static/{name}")
    async def static(name: str) -> Response:
        if name not in STATIC:
            return Response("not found\n", status_code=404, media_type="text/plain")
        return Response(_asset(name), media_type=_TYPES[name.rsplit(".", 1)[1]], headers=headers)

    @app.websocket("/ws")
    async def socket(ws: WebSocket) -> None:
        await ws.accept()
        hub.sockets.add(ws)
        session = hub.session
        assert session is not None
        try:
            if session.last is not None:
                await ws.send_bytes(pack_frame(session.last))
            await ws.send_text(json.dumps(session.status_message()))
            while True:
                text = await ws.receive_text()
                if len(text) > MAX_MESSAGE:
                    await ws.close(1009)
                    return
                try:
                    msg = json.loads(text)
                    if not isinstance(msg, dict):
                        raise ValueError("a message is a JSON object")
                    session.event(msg)
                except (ValueError, KeyError, TypeError) as exc:
                    await ws.send_text(json.dumps({"t": "error", "error": str(exc)[:300]}))
        except WebSocketDisconnect:
            pass
        finally:
            hub.sockets.discard(ws)

    return AccessMiddleware(app, access), hub


def _escape(text: str) -> str:
    return (
        text.replace("&", "&amp;")
        .replace("<", "&lt;")
        .replace(">", "&gt;")
        .replace('"', "&quot;")
        .replace("'", "&#39;")
    )
