"""Start and stop real ``sharecast datacenter`` processes on loopback (tests, demo, benchmark).

::

    from sharecast.net import start_datacenters, publish, Client
    with start_datacenters(5, "/tmp/dcs", tamper={2: "pixels"}) as dcs:   # TLS by default
        dcs.urls                     # ['https://127.0.0.1:41233', ...]
        dcs.endpoints                # ['dc1=https://127.0.0.1:41233', ...]
        res = publish(vol, dcs.endpoints, key=dcs.owner_key, ca=dcs.ca, progress=False)
        Client(res.manifest, key=dcs.client_key, owner_key=dcs.owner_public, ca=dcs.ca)
        dcs[0].kill(); dcs[0].restart()
        dcs[2].restart(tamper="pixels")          # the same store and port, now an adversary

Each run makes its own credentials under ``store_root/keys``: an owner and a client Ed25519
key pair (private keys mode 0600); the datacenters get the **public** keys only
(``--owner-key``, ``--client-keys``) and the ids ``dc1`` .. ``dcN``. With ``tls=True`` (the
default) a throwaway CA is made at start (:mod:`.devca`, certificate for ``127.0.0.1`` and
``localhost``) and every datacenter serves HTTPS with it; ``dcs.ca`` is the CA file.

Each datacenter i (1-based) gets its own store ``store_root/dc<i>`` and log
``store_root/dc<i>.log``, listens on a port it picks itself (reported through a port file,
so there is no race for free ports) and is waited for until ``/v1/health`` says ready.
A restart reuses the datacenter's port, so its URL (and the manifest) stays valid.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, overload

import httpx

from .devca import LoopbackTLS, make_loopback_tls
from .errors import ServiceStartError
from .keys import PrivateKey, PublicKey, write_key_pair
from .tamper import check_mode
from .transport import ssl_context

_CLI = "import sys; from sharecast.cli import main; sys.exit(main())"


@dataclass(frozen=True)
class ClusterKeys:
    """The credentials of one loopback run (see the module docstring)."""

    owner: PrivateKey
    client: PrivateKey
    owner_key_file: Path  # private, 0600
    client_key_file: Path  # private, 0600
    owner_pub: Path
    client_keys: Path  # the datacenters' --client-keys file

    @classmethod
    def make(cls, directory: Path) -> ClusterKeys:
        owner, client = PrivateKey.generate("owner"), PrivateKey.generate("client")
        ok = write_key_pair(owner, directory, "owner")
        ck = write_key_pair(client, directory, "client")
        clients = directory / "clients.pub"
        clients.write_text(client.public.line() + "\n")
        return cls(owner, client, ok, ck, directory / "owner.pub", clients)


class DatacenterProcess:
    """One ``sharecast datacenter`` child process."""

    def __init__(
        self,
        index: int,
        store: Path,
        keys: ClusterKeys,
        *,
        datacenter_id: str | None = None,
        tls: LoopbackTLS | None = None,
        host: str = "127.0.0.1",
        tamper: str | None = None,
        extra_args: Sequence[str] = (),
        env: Mapping[str, str] | None = None,
    ) -> None:
        self.index = index
        self.store = Path(store)
        self.keys = keys
        self.id = datacenter_id or f"dc{index}"
        self.tls = tls
        self.host = host
        self.tamper = check_mode(tamper) if tamper else None
        self.extra_args = list(extra_args)
        self.env = dict(env or {})
        self.port: int | None = None
        self.proc: subprocess.Popen[bytes] | None = None
        self.log_path = self.store.with_name(f"{self.store.name}.log")
        self._port_file = self.store.with_name(f"{self.store.name}.port")

    def __repr__(self) -> str:
        state = "running" if self.alive else "stopped"
        return f"DatacenterProcess({self.index}, {self.url or '-'}, {state})"

    @property
    def url(self) -> str:
        scheme = "https" if self.tls else "http"
        return f"{scheme}://{self.host}:{self.port}" if self.port else ""

    @property
    def endpoint(self) -> str:
        """``ID=URL``, the form :func:`~.owner.publish` takes."""
        return f"{self.id}={self.url}"

    def _get_health(self, timeout: float) -> httpx.Response:
        verify = ssl_context(self.tls.ca) if self.tls else True
        return httpx.get(f"{self.url}/v1/health", timeout=timeout, verify=verify)

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def launch(self) -> None:
        """Start the process (does not wait; see :meth:`wait_ready`)."""
        if self.alive:
            raise ServiceStartError(f"datacenter {self.index} is already running")
        self.store.parent.mkdir(parents=True, exist_ok=True)
        self._port_file.unlink(missing_ok=True)
        cmd = [
            sys.executable,
            "-c",
            _CLI,
            "datacenter",
            "--store",
            str(self.store),
            "--host",
            self.host,
            "--port",
            str(self.port or 0),
            "--port-file",
            str(self._port_file),
            "--id",
            self.id,
            "--owner-key",
            str(self.keys.owner_pub),
            "--client-keys",
            str(self.keys.client_keys),
            *self.extra_args,
        ]
        if self.tls:
            cmd += ["--tls-cert", str(self.tls.cert), "--tls-key", str(self.tls.key)]
        if self.tamper:
            cmd += ["--tamper", self.tamper]
        env = {**os.environ, **self.env}
        log = open(self.log_path, "ab")
        try:
            self.proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=log,
                env=env,
                start_new_session=True,
            )
        finally:
            log.close()

    def _log_tail(self, lines: int = 15) -> str:
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(text[-lines:])

    def wait_ready(self, timeout: float = 90.0) -> None:
        """Wait for the port file and a ready ``/v1/health``; raise ServiceStartError."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if not self.alive:
                rc = self.proc.returncode if self.proc else None
                raise ServiceStartError(
                    f"datacenter {self.index} exited with status {rc}; log "
                    f"{self.log_path}:\n{self._log_tail()}"
                )
            if self._port_file.exists():
                try:
                    self.port = int(self._port_file.read_text().strip())
                except ValueError:
                    pass
            if self.port:
                try:
                    r = self._get_health(2.0)
                    if r.status_code == 200 and r.json().get("ready"):
                        return
                except httpx.HTTPError:
                    pass
            time.sleep(0.05)
        self.kill()
        raise ServiceStartError(
            f"datacenter {self.index} not ready after {timeout:g} s; log "
            f"{self.log_path}:\n{self._log_tail()}"
        )

    def start(self, timeout: float = 90.0) -> DatacenterProcess:
        self.launch()
        self.wait_ready(timeout)
        return self

    def stop(self, timeout: float = 10.0) -> None:
        """SIGTERM (graceful), then SIGKILL after ``timeout`` seconds."""
        if self.proc is None:
            return
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(signal.SIGTERM)
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
            except ProcessLookupError:
                pass
        self.proc.wait(timeout)

    def kill(self) -> None:
        """SIGKILL at once (a crash: no cleanup in the process)."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                self.proc.kill()
            except ProcessLookupError:
                pass
            self.proc.wait(10.0)

    def restart(self, timeout: float = 90.0, *, tamper: Any = ...) -> DatacenterProcess:
        """Stop if running, start again on the same port and store.

        ``tamper``: a mode makes the restarted process a TEST/DEMO ADVERSARY, ``None`` an honest
        one again; left out, it stays as it was.
        """
        if tamper is not ...:
            self.tamper = check_mode(tamper) if tamper else None
        self.stop()
        return self.start(timeout)

    def health(self, timeout: float = 5.0) -> dict[str, Any]:
        out: dict[str, Any] = self._get_health(timeout).json()
        return out


class Datacenters(Sequence[DatacenterProcess]):
    """The started datacenters, in share order (datacenter i holds share i), and the run's
    credentials (``owner_key``, ``client_key``, ``owner_public``, ``keys``) and CA (``ca``)."""

    def __init__(
        self, procs: Sequence[DatacenterProcess], keys: ClusterKeys, tls: LoopbackTLS | None
    ) -> None:
        self._procs = list(procs)
        self.keys = keys
        self.tls = tls

    @overload
    def __getitem__(self, i: int) -> DatacenterProcess: ...
    @overload
    def __getitem__(self, i: slice) -> Sequence[DatacenterProcess]: ...
    def __getitem__(self, i: int | slice) -> DatacenterProcess | Sequence[DatacenterProcess]:
        return self._procs[i]

    def __len__(self) -> int:
        return len(self._procs)

    @property
    def urls(self) -> list[str]:
        return [p.url for p in self._procs]

    @property
    def endpoints(self) -> list[str]:
        """``ID=URL`` of every datacenter (what :func:`~.owner.publish` takes)."""
        return [p.endpoint for p in self._procs]

    @property
    def ids(self) -> list[str]:
        return [p.id for p in self._procs]

    @property
    def owner_key(self) -> PrivateKey:
        return self.keys.owner

    @property
    def client_key(self) -> PrivateKey:
        return self.keys.client

    @property
    def owner_public(self) -> PublicKey:
        return self.keys.owner.public

    @property
    def ca(self) -> Path | None:
        return self.tls.ca if self.tls else None

    def stop(self) -> None:
        """Stop every process (SIGTERM, then SIGKILL)."""
        for p in self._procs:
            if p.alive:
                p.proc.send_signal(signal.SIGTERM)  # type: ignore[union-attr]
        for p in self._procs:
            p.stop()

    def __enter__(self) -> Datacenters:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def start_datacenters(
    n: int,
    store_root: str | os.PathLike[str],
    *,
    tls: bool = True,
    certs: LoopbackTLS | None = None,
    tamper: Mapping[int, str] | None = None,
    host: str = "127.0.0.1",
    extra_args: Sequence[str] = (),
    env: Mapping[str, str] | None = None,
    timeout: float = 120.0,
) -> Datacenters:
    """Start ``n`` datacenter processes in parallel and wait until all are ready.

    Args:
        n: how many (datacenter i, 1-based, is meant to hold share i).
        store_root: folder for the stores ``dc<i>/``, logs ``dc<i>.log``, port files, the
            run's keys (``keys/``) and its throwaway CA (``tls/``).
        tls: serve HTTPS with a throwaway CA (default) or plain HTTP on loopback.
        certs: serve HTTPS with these certificate files instead (``ca`` is what clients
            trust).
        tamper: ``{i: mode}`` makes datacenter i a TEST/DEMO ADVERSARY (:mod:`.tamper`).
        extra_args: more ``sharecast datacenter`` options for every process (caps, ...).
        env: extra environment (e.g. ``SHARECAST_THREADS``).

    Raises:
        ServiceStartError: a process exited or was not ready in ``timeout`` seconds (all
            started ones are stopped first).
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    tamper = dict(tamper or {})
    bad = sorted(set(tamper) - set(range(1, n + 1)))
    if bad:
        raise ValueError(f"tamper names datacenter(s) {bad}, outside 1..{n}")
    root = Path(store_root)
    root.mkdir(parents=True, exist_ok=True)
    keys = ClusterKeys.make(root / "keys")
    if certs is None and tls:
        certs = make_loopback_tls(root / "tls")
    procs = [
        DatacenterProcess(
            i,
            root / f"dc{i}",
            keys,
            tls=certs,
            host=host,
            tamper=tamper.get(i),
            extra_args=extra_args,
            env=env,
        )
        for i in range(1, n + 1)
    ]
    dcs = Datacenters(procs, keys, certs)
    try:
        for p in procs:
            p.launch()
        for p in procs:
            p.wait_ready(timeout)
    except BaseException:
        dcs.stop()
        raise
    return dcs
