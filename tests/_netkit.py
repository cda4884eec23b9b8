"""Test helpers for the network tests: throwaway credentials, signing, an in-thread server."""

from __future__ import annotations

import hashlib
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import httpx
import uvicorn

from sharecast.net import Datacenter, Limits, PrivateKey, Signer, Verifier, write_key_pair
from sharecast.net.app import create_app
from sharecast.net.server import bind_socket

LIMITS = Limits(
    max_upload_bytes=2 << 20,
    max_image=400,
    max_samples=4000,
    max_pending_renders=2,
    queue_wait_s=20.0,
    per_client_renders=16,
)


@dataclass
class Creds:
    """An owner and a client key pair (files under ``root``), plus a key nobody knows."""

    root: Path
    owner: PrivateKey
    client: PrivateKey
    stranger: PrivateKey
    owner_pub: Path
    clients: Path

    @classmethod
    def make(cls, root: Path) -> Creds:
        owner, client = PrivateKey.generate("owner"), PrivateKey.generate("client")
        write_key_pair(owner, root, "owner")
        write_key_pair(client, root, "client")
        clients = root / "clients.pub"
        clients.write_text(f"# clients of this test\n{client.public.line()}\n")
        return cls(root, owner, client, PrivateKey.generate("x"), root / "owner.pub", clients)

    def verifier(self, dc: str, **kw) -> Verifier:
        return Verifier.from_files(dc, self.owner_pub, self.clients, **kw)


def sign(
    key: PrivateKey, method: str, url: str, dc: str, body: bytes = b"", *, digest=None
) -> dict[str, str]:
    """Signed request headers (``digest`` overrides the body's SHA-256)."""
    d = digest if digest is not None else hashlib.sha256(body).digest()
    return Signer(key).headers(method, url, dc, d)


class ThreadServer:
    """uvicorn serving a Datacenter in a daemon thread, on a free loopback port."""

    def __init__(
        self,
        store,
        creds: Creds,
        dc_id: str = "dc-a",
        limits: Limits = LIMITS,
        *,
        tls=None,
        host: str = "127.0.0.1",
        datacenter: Datacenter | None = None,
    ) -> None:
        self.dc = datacenter or Datacenter(store, limits=limits, fsync=False)
        self.id = dc_id
        self.creds = creds
        self.sock = bind_socket("127.0.0.1", 0)
        port = self.sock.getsockname()[1]
        self.url = f"{'https' if tls else 'http'}://{host}:{port}"
        ssl = {"ssl_certfile": str(tls[0]), "ssl_keyfile": str(tls[1])} if tls else {}
        cfg = uvicorn.Config(
            create_app(self.dc, creds.verifier(dc_id), tls=bool(tls)),
            log_level="warning",
            timeout_graceful_shutdown=2,
            server_header=False,
            **ssl,
        )
        self.server = uvicorn.Server(cfg)
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True
        )
        self.thread.start()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.server.started and self.dc.ready:
                return
            time.sleep(0.05)
        self.stop()
        raise RuntimeError("in-thread datacenter did not become ready")

    def request(
        self, method: str, path: str, key: PrivateKey | None, body: bytes = b"", **kw
    ) -> httpx.Response:
        url = f"{self.url}{path}"
        headers = dict(kw.pop("headers", {}))
        if key is not None:
            headers = {**sign(key, method, url, self.id, body), **headers}
        kw.setdefault("timeout", 30)
        return httpx.request(method, url, content=body, headers=headers, **kw)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(15)
        self.sock.close()
