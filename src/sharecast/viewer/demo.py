"""A volume published on local datacenter processes: ``sharecast viewer --demo``, the tests
and ``benchmarks/viewer.py``.

::

    with local_volume("/tmp/run") as demo:            # the embedded phantom, 5 datacenters
        demo.manifest, demo.creds, demo.datacenters[1].kill()

The same setup as ``sharecast demo`` (:func:`sharecast.net.start_datacenters`: TLS with a
throwaway CA, fresh owner and client Ed25519 keys, datacenters ``dc1`` .. ``dcN`` holding the
public keys only), with one scheme published (default SR-MPVR (3, 5)).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from ..classify import classify
from ..net import Datacenters, Manifest, publish, start_datacenters
from ..schemes import default_params
from ..volume import Volume, load_volume, shepp_logan_phantom
from ._netclient import Credentials


@dataclass(frozen=True)
class LocalVolume:
    """A published volume and the datacenters serving it."""

    manifest: Manifest
    creds: Credentials
    datacenters: Datacenters
    label: str
    up: str
    space: str


def demo_volume(path: str | os.PathLike[str] | None, phantom_size: int = 128) -> Volume:
    return load_volume(path) if path else shepp_logan_phantom(phantom_size)


@contextlib.contextmanager
def local_volume(
    root: str | os.PathLike[str],
    *,
    volume: Volume | str | os.PathLike[str] | None = None,
    phantom_size: int = 128,
    preset: str | None = None,
    scheme: str = "mpvr",
    n: int = 5,
    up: str | None = None,
    env: Mapping[str, str] | None = None,
) -> Iterator[LocalVolume]:
    """Start ``n`` datacenters under ``root``, publish the volume, yield; stop them all."""
    vol = volume if isinstance(volume, Volume) else demo_volume(volume, phantom_size)
    preset = preset or ("colour-coded" if "lesion_range" in vol.meta else "ct-bone")
    rgba = classify(vol, preset)
    space = str(vol.meta.get("space", "LPS"))
    if up is None:
        up = str(vol.meta.get("up", "+z"))
    with start_datacenters(n, Path(root), tls=True, env=env) as dcs:
        label = f"{Path(str(vol.source)).name or 'volume'} ({preset})"
        res = publish(
            rgba,
            dcs.endpoints,
            key=dcs.owner_key,
            ca=dcs.ca,
            params=default_params(scheme),
            label=label,
            progress=False,
        )
        creds = Credentials(key=dcs.client_key, owner_key=dcs.owner_public, ca=dcs.ca)
        yield LocalVolume(
            res.manifest, creds, dcs, label, up, space if space in ("LPS", "RAS") else "LPS"
        )
