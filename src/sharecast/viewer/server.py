"""Run the viewer: uvicorn on a background thread, so it serves a CLI, a script or Jupyter.

::

    v = ViewerServer(manifest, Credentials(key=..., owner_key=..., ca=...)).start()
    v.url            # http://127.0.0.1:PORT/?token=...  (the token is the only way in)
    v.open_browser() # through a private redirect file: the token is on no command line
    v.show()         # inside Jupyter: an IFrame
    v.stop()
"""

from __future__ import annotations

import os
import socket
import tempfile
import threading
import time
import webbrowser
from pathlib import Path
from typing import Any

import uvicorn

from ._netclient import Credentials
from .access import Access, new_token
from .app import build_app
from .session import Frame, Settings


class ViewerServer:
    """The viewer of one published volume (see the module docstring)."""

    def __init__(
        self,
        manifest: Any,
        creds: Credentials,
        settings: Settings | None = None,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        title: str = "sharecast viewer",
        allow_hosts: tuple[str, ...] = (),
    ) -> None:
        self.settings = settings or Settings()
        # proto=IPPROTO_TCP: asyncio sets TCP_NODELAY on accepted connections only then
        # (else Nagle holds a frame's last segment until the page's delayed ACK, ~40 ms)
        fam = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._sock = socket.socket(fam, socket.SOCK_STREAM, socket.IPPROTO_TCP)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind((host, port))
        self.access = Access(new_token(), host, self._sock.getsockname()[1], tuple(allow_hosts))
        app, self.hub = build_app(manifest, creds, self.settings, self.access, title=title)
        config = uvicorn.Config(
            app,
            log_level="warning",
            access_log=False,  # the URL carries the token
            ws_max_size=1 << 16,
            lifespan="on",
        )
        self._server = uvicorn.Server(config)
        self._thread: threading.Thread | None = None
        self._redirect: Path | None = None

    @property
    def url(self) -> str:
        return self.access.url()

    @property
    def port(self) -> int:
        return self.access.port

    def start(self, timeout: float = 60.0) -> ViewerServer:
        """Serve on a daemon thread; return once the viewer answers (raise if it failed)."""
        self._thread = threading.Thread(
            target=self._server.run, kwargs={"sockets": [self._sock]}, daemon=True,
            name="sharecast-viewer",
        )  # fmt: skip
        self._thread.start()
        deadline = time.monotonic() + timeout
        while not self._server.started:
            if not self._thread.is_alive():
                raise RuntimeError("the viewer did not start (see the messages above)")
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"the viewer did not start within {timeout:g} s")
            time.sleep(0.02)
        return self

    @property
    def last_frame(self) -> Frame | None:
        s = self.hub.session
        return s.last if s else None

    def send(self, msg: dict[str, Any]) -> None:
        """Apply a camera event from this thread, as a page would."""
        loop, s = self.hub.loop, self.hub.session
        if loop is None or s is None:
            raise RuntimeError("the viewer is not running")
        loop.call_soon_threadsafe(s.event, msg)

    def wait_frame(self, *, kind: str = "verify", after: int = 0, timeout: float = 30.0) -> Frame:
        """The first frame of ``kind`` with ``seq > after`` (polls; for scripts and tests)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            f = self.last_frame
            if f is not None and f.kind == kind and f.seq > after:
                return f
            time.sleep(0.02)
        raise TimeoutError(f"no {kind} frame within {timeout:g} s")

    def open_browser(self) -> bool:
        """Open the page through a private (0600) redirect file, as Jupyter does, so the
        token is never on a command line."""
        fd, name = tempfile.mkstemp(prefix="sharecast-viewer-", suffix=".html")
        with os.fdopen(fd, "w") as fh:
            fh.write(
                '<!doctype html><meta charset="utf-8"><meta name="referrer" content="no-referrer">'
                f'<meta http-equiv="refresh" content="0; url={self.url}">'
                f'<a href="{self.url}">open the sharecast viewer</a>\n'
            )
        self._redirect = Path(name)
        return webbrowser.open(self._redirect.as_uri())

    def show(self, width: int = 900, height: int = 640) -> Any:
        """An IPython IFrame of the viewer (Jupyter on this machine)."""
        from IPython.display import IFrame

        return IFrame(self.url, width=width, height=height)

    def stop(self) -> None:
        """Stop serving (closes the client's connections) and wait for the thread."""
        self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(15.0)
        self._sock.close()
        if self._redirect is not None:
            self._redirect.unlink(missing_ok=True)

    def __enter__(self) -> ViewerServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
