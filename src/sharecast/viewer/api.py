"""The Python API for notebooks and scripts: open a manifest, render views to numpy, orbit,
show the interactive viewer.

::

    from sharecast.viewer import open_volume
    with open_volume("head.manifest.json", key="me.key", owner_key="owner.pub",
                     ca="ca.pem") as vol:
        v = vol.render(azimuth=30, elevation=15, size=512)          # verify mode
        v.image                  # (512, 512, 3) uint8: the recovered colour over the background
        v.guarantee.level        # "verified" | "corrected" | "detected" | "not verified"
        v.status                 # one row per datacenter: answered / slow / down / tampering
        frames = list(vol.orbit(8, elevation=15, size=256, mode="fast"))
        viewer = vol.viewer()    # the web viewer on loopback; viewer.url, viewer.show()
        viewer.show()            # inside Jupyter: an IFrame of the page
        viewer.stop()

This process is the trusted client: it holds the client key and recovers every image;
the datacenters only see share requests.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..net import Client, Manifest, ViewResult
from ..render import Camera, ViewOptions, orbit, over_background
from ._netclient import Credentials
from .server import ViewerServer
from .session import Settings
from .status import Guarantee, StatusBoard, guarantee_of


@dataclass(frozen=True)
class View:
    """One recovered view: ``image`` (over the background), ``rgb``/``alpha`` (as recovered),
    its ``guarantee``, per-datacenter ``status`` and the full ``result``."""

    image: np.ndarray
    guarantee: Guarantee
    status: list[dict[str, Any]]
    result: ViewResult

    rgb = property(lambda self: self.result.rgb)
    alpha = property(lambda self: self.result.alpha)
    camera = property(lambda self: self.result.camera)


class RemoteVolume:
    """A published volume seen through its datacenters (see the module docstring)."""

    def __init__(
        self,
        manifest: Manifest | str | os.PathLike[str],
        creds: Credentials,
        *,
        up: str = "+z",
        space: str = "LPS",
        background: str = "black",
    ) -> None:
        self.creds, self.up, self.space, self.background = creds, up, space, background
        self._source = manifest
        self._client = Client(
            manifest,
            key=creds.key,
            owner_key=creds.owner_key,
            ca=creds.ca,
            insecure_http=creds.insecure_http,
        )
        self.manifest = self._client.manifest
        self._board = StatusBoard(self.manifest)
        self._frames = 0
        self._viewers: list[ViewerServer] = []

    def camera(self, *, size: int | tuple[int, int] = 512, **kw: Any) -> Camera:
        """An orbit camera (arguments of :func:`sharecast.render.orbit`; ``size`` N or (W, H))."""
        w, h = (size, size) if isinstance(size, int) else size
        kw.setdefault("up", self.up)
        m = self.manifest
        return orbit(m.shape, m.spacing, m.origin, width=w, height=h, **kw)

    def patient_options(
        self,
        *,
        crop: Any = None,
        clip: Any = (),
        space: str | None = None,
        base: ViewOptions | None = None,
    ) -> ViewOptions:
        """View options with a crop box (``x0, x1, y0, y1, z0, z1``) and clip planes
        (``(point, normal)``) in patient space, mm (``space`` LPS or RAS; default this
        volume's ``space``), converted through the manifest's direction on this machine
        (:func:`sharecast.render.patient.patient_options`): pass them to :meth:`render`."""
        from ..render.patient import PatientFrame, patient_options

        m = self.manifest
        return patient_options(
            PatientFrame.of(m, direction=m.direction),
            crop=crop,
            clip=clip,
            space=space or self.space,
            base=base,
        )

    def render(
        self,
        camera: Camera | None = None,
        *,
        mode: str = "verify",
        options: ViewOptions | None = None,
        **kw: Any,
    ) -> View:
        """Recover one view (``camera``, or one made from ``azimuth=``, ``elevation=``,
        ``zoom=``, ``size=`` ...). ``mode="fast"`` asks k datacenters: not verified.
        ``options``: the view-time controls (:class:`~sharecast.render.ViewOptions`: crop,
        clip, opacity, jitter, τ — ``ViewOptions(tau=INTERACTIVE_TAU)`` is the web viewer's
        settled frame); default none (the scheme's exact termination)."""
        cam = camera if camera is not None else self.camera(**kw)
        res = self._client.view(cam, mode=mode, options=options)
        self._frames += 1
        self._board.update(res.reports, self._frames)
        return View(
            over_background(res.rgb, res.alpha, self.background),
            guarantee_of(res),
            self._board.to_json(),
            res,
        )

    def orbit(
        self,
        frames: int = 8,
        *,
        start: float = 0.0,
        mode: str = "verify",
        options: ViewOptions | None = None,
        **kw: Any,
    ) -> Iterator[View]:
        """``frames`` views at evenly spaced azimuths from ``start`` degrees."""
        for i in range(frames):
            yield self.render(azimuth=start + 360.0 * i / frames, mode=mode, options=options, **kw)

    def viewer(self, settings: Settings | None = None, **kw: Any) -> ViewerServer:
        """Start the web viewer on this volume (loopback; ``.url``, ``.show()``, ``.stop()``)."""
        s = settings or Settings(up=self.up, space=self.space, background=self.background)
        v = ViewerServer(self.manifest, self.creds, s, **kw).start()
        self._viewers.append(v)
        return v

    def close(self) -> None:
        for v in self._viewers:
            v.stop()
        self._viewers.clear()
        self._client.close()

    def __enter__(self) -> RemoteVolume:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_volume(
    manifest: Manifest | str | os.PathLike[str],
    *,
    key: Any = None,
    owner_key: Any = None,
    ca: str | os.PathLike[str] | None = None,
    insecure_http: bool = False,
    up: str = "+z",
    space: str = "LPS",
    background: str = "black",
) -> RemoteVolume:
    """Open a published volume: the signed ``manifest``, the client's private ``key`` (default
    the file ``$SHARECAST_CLIENT_KEY`` names), the owner's public key, the datacenters' CA."""
    creds = Credentials(key=key, owner_key=owner_key, ca=ca, insecure_http=insecure_http)
    return RemoteVolume(manifest, creds, up=up, space=space, background=background)
