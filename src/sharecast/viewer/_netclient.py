"""The viewer's one door to :mod:`sharecast.net`: open the client, ask for a frame, probe.

Everything the viewer needs from the network client goes through here, so a change of the
client's API touches this file only. What the client does not (yet) offer is added here on
top of its public API:

* a liveness probe (``GET /v1/health``, unauthenticated, with the same CA as the client), so a
  datacenter that dies while the camera is still shows as down without waiting for a frame;
* fast frames that avoid a datacenter the last verify frame named as tampering (or whose
  answers failed a check): it is asked last (the client's ``avoid=``);
* cancelling a stale frame: cancelling the :meth:`AsyncClient.view` task closes its HTTP
  streams; a datacenter withdraws a render still queued for it (one already running
  finishes, its answer unread).
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import httpx

from ..net import (
    AsyncClient,
    DatacenterReport,
    Manifest,
    NotEnoughShares,
    ViewResult,
)
from ..net.transport import ssl_context
from ..render import Camera, ViewOptions


@dataclass(frozen=True)
class Credentials:
    """What the trusted client holds: its private key, the owner's public key, the CA."""

    key: Any = None  # PrivateKey | path | None ($SHARECAST_CLIENT_KEY)
    owner_key: Any = None  # PublicKey | path
    ca: str | os.PathLike[str] | None = None
    insecure_http: bool = False


class FrameClient:
    """An :class:`~sharecast.net.AsyncClient` for one event loop, plus the probe."""

    #: share indices asked last in fast mode (:meth:`avoid`)
    _avoid: frozenset[int] = frozenset()

    def __init__(
        self,
        manifest: Manifest | str | os.PathLike[str],
        creds: Credentials,
        *,
        transport: httpx.AsyncBaseTransport | None = None,
    ) -> None:
        """``transport``: an httpx transport for the datacenter requests (tests)."""
        self._client = AsyncClient(
            manifest,
            key=creds.key,
            owner_key=creds.owner_key,
            ca=creds.ca,
            insecure_http=creds.insecure_http,
            timeout=10.0,
            connect_timeout=2.0,
            transport=transport,
        )
        self.manifest: Manifest = self._client.manifest
        self._probe = httpx.AsyncClient(timeout=httpx.Timeout(1.5), verify=ssl_context(creds.ca))

    def camera(self, **kw: Any) -> Camera:
        return self._client.camera(**kw)

    def avoid(self, xs: set[int]) -> None:
        """Ask these datacenters last in fast mode (named as tampering or sending invalid
        answers in the last verify frame: a fast frame cannot check them)."""
        self._avoid = frozenset(xs)

    async def view(
        self,
        camera: Camera,
        *,
        mode: str,
        hedge_after: float | None = None,
        correct: int | None = None,
        options: ViewOptions | None = None,
        on_report: Callable[[DatacenterReport], None] | None = None,
    ) -> ViewResult:
        """One frame (raises :class:`~sharecast.net.NotEnoughShares` with reports);
        ``correct``: the correction radius, an explicit assumption (None: the safe one);
        ``options``: the view-time controls, sent with the request (default: none);
        ``on_report``: each datacenter's report as its answer arrives."""
        if options is not None and options == ViewOptions():
            options = None  # the defaults: a request as before (any scheme accepts it)
        return await self._client.view(
            camera,
            mode=mode,
            hedge_after=hedge_after,
            correct=correct,
            options=options,
            avoid=self._avoid,
            on_report=on_report,
        )

    async def probe(self) -> dict[int, str]:
        """Share index -> ``""`` if the datacenter's health endpoint answers, else why not."""

        async def one(x: int, url: str) -> tuple[int, str]:
            try:
                r = await self._probe.get(f"{url}/v1/health")
            except httpx.HTTPError as exc:
                return x, f"health check failed: {type(exc).__name__}"
            return x, "" if r.status_code == 200 else f"health check: HTTP {r.status_code}"

        got = await asyncio.gather(*(one(d.x, d.url) for d in self.manifest.datacenters))
        return dict(got)

    async def aclose(self) -> None:
        await self._client.aclose()
        await self._probe.aclose()


def failed_reports(exc: NotEnoughShares) -> list[DatacenterReport]:
    """The per-datacenter reports a failed frame carries."""
    return list(getattr(exc, "reports", None) or [])
