"""Start and stop real ``sharecast datacenter`` processes on loopback (tests, demo, benchmark).

::

    from sharecast.net import Tokens, start_datacenters
    tokens = Tokens.generate()
    with start_datacenters(5, "/tmp/dcs", tokens, tamper={2: "pixels"}) as dcs:
        dcs.urls                     # ['http://127.0.0.1:41233', ...]
        dcs[0].kill(); dcs[0].restart()
        dcs[2].restart(tamper="pixels")          # the same store and port, now an adversary

Each datacenter i (1-based) gets its own store ``store_root/dc<i>`` and log
``store_root/dc<i>.log``, listens on a port it picks itself (reported through a port file,
so there is no race for free ports) and is waited for until ``/v1/health`` says ready.
Tokens reach the children through the environment, never the command line. A restart
reuses the datacenter's port, so its URL (and the manifest) stays valid.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import httpx

from .auth import Tokens
from .errors import ServiceStartError
from .tamper import check_mode

_CLI = "import sys; from sharecast.cli import main; sys.exit(main())"


class DatacenterProcess:
    """One ``sharecast datacenter`` child process."""

    def __init__(
        self,
        index: int,
        store: Path,
        tokens: Tokens,
        *,
        host: str = "127.0.0.1",
        tamper: str | None = None,
        extra_args: Sequence[str] = (),
        env: Mapping[str, str] | None = None,
    ) -> None:
        self.index = index
        self.store = Path(store)
        self.tokens = tokens
        self.host = host
        self.tamper = check_mode(tamper) if tamper else None
        self.extra_args = list(extra_args)
        self.env = dict(env or {})
        self.port: int | None = None
        self.proc: subprocess.Popen | None = None
        self.log_path = self.store.with_name(f"{self.store.name}.log")
        self._port_file = self.store.with_name(f"{self.store.name}.port")

    def __repr__(self) -> str:
        state = "running" if self.alive else "stopped"
        return f"DatacenterProcess({self.index}, {self.url or '-'}, {state})"

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}" if self.port else ""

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
            *self.extra_args,
        ]
        if self.tamper:
            cmd += ["--tamper", self.tamper]
        env = {**os.environ, **self.env, **self.tokens.as_env()}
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
                    r = httpx.get(f"{self.url}/v1/health", timeout=2.0)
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

    def restart(
        self, timeout: float = 90.0, *, tamper: str | None | object = ...
    ) -> DatacenterProcess:
        """Stop if running, start again on the same port and store.

        ``tamper``: a mode makes the restarted process a TEST/DEMO ADVERSARY, ``None`` an honest
        one again; left out, it stays as it was.
        """
        if tamper is not ...:
            self.tamper = check_mode(tamper) if tamper else None  # type: ignore[arg-type]
        self.stop()
        return self.start(timeout)

    def health(self, timeout: float = 5.0) -> dict:
        return httpx.get(f"{self.url}/v1/health", timeout=timeout).json()


class Datacenters(Sequence[DatacenterProcess]):
    """The started datacenters, in share order (datacenter i holds share i)."""

    def __init__(self, procs: Sequence[DatacenterProcess]) -> None:
        self._procs = list(procs)

    def __getitem__(self, i):
        return self._procs[i]

    def __len__(self) -> int:
        return len(self._procs)

    @property
    def urls(self) -> list[str]:
        return [p.url for p in self._procs]

    def stop(self) -> None:
        """Stop every process (SIGTERM, then SIGKILL)."""
        for p in self._procs:
            if p.alive:
                p.proc.send_signal(signal.SIGTERM)  # type: ignore[union-attr]
        for p in self._procs:
            p.stop()

    def __enter__(self) -> Datacenters:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def start_datacenters(
    n: int,
    store_root: str | os.PathLike,
    tokens: Tokens | Sequence[Tokens],
    *,
    tamper: Mapping[int, str] | None = None,
    host: str = "127.0.0.1",
    extra_args: Sequence[str] = (),
    env: Mapping[str, str] | None = None,
    timeout: float = 120.0,
) -> Datacenters:
    """Start ``n`` datacenter processes in parallel and wait until all are ready.

    Args:
        n: how many (datacenter i, 1-based, is meant to hold share i).
        store_root: folder for the stores ``dc<i>/``, logs ``dc<i>.log`` and port files.
        tokens: one :class:`Tokens` pair for all, or one per datacenter.
        tamper: ``{i: mode}`` makes datacenter i a TEST/DEMO ADVERSARY (:mod:`.tamper`).
        extra_args: more ``sharecast datacenter`` options for every process (caps, ...).
        env: extra environment (e.g. ``NUMBA_NUM_THREADS``).

    Raises:
        ServiceStartError: a process exited or was not ready in ``timeout`` seconds (all
            started ones are stopped first).
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    toks = [tokens] * n if isinstance(tokens, Tokens) else list(tokens)
    if len(toks) != n:
        raise ValueError(f"{len(toks)} token pairs for {n} datacenters")
    tamper = dict(tamper or {})
    bad = sorted(set(tamper) - set(range(1, n + 1)))
    if bad:
        raise ValueError(f"tamper names datacenter(s) {bad}, outside 1..{n}")
    root = Path(store_root)
    procs = [
        DatacenterProcess(
            i,
            root / f"dc{i}",
            toks[i - 1],
            host=host,
            tamper=tamper.get(i),
            extra_args=extra_args,
            env=env,
        )
        for i in range(1, n + 1)
    ]
    dcs = Datacenters(procs)
    try:
        for p in procs:
            p.launch()
        for p in procs:
            p.wait_ready(timeout)
    except BaseException:
        dcs.stop()
        raise
    return dcs
