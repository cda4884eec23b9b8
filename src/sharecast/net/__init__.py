"""sharecast.net — owner, datacenters and client as separate networked services.

::

    from sharecast.net import Tokens, start_datacenters, publish, Client
    tokens = Tokens.generate()
    with start_datacenters(5, "/tmp/dcs", tokens) as dcs:           # 5 real processes
        res = publish(volume, dcs.urls, owner_token=tokens.owner, scheme="mpvr", k=3,
                      volume_id="head", progress=False)
        with Client(res.manifest, token=tokens.client) as client:
            view = client.view(client.camera(azimuth=30, width=512, height=512))
            view.rgb, view.verified, view.tampering, view.summary()

Modules: :mod:`.auth` (bearer tokens), :mod:`.store` (Zarr share store, atomic commits),
:mod:`.service` (the datacenter without HTTP), :mod:`.pool` (bounded render worker),
:mod:`.app` (FastAPI), :mod:`.server` (uvicorn), :mod:`.cluster` (datacenter processes),
:mod:`.owner` (publish), :mod:`.manifest`, :mod:`.client` and :mod:`.results` (frames),
:mod:`.wireio` (share images with nonce), :mod:`.tamper` (TEST/DEMO adversary),
:mod:`.models` (request bodies), :mod:`.errors` (the exception tree).
Nothing outside the CLI imports this package; it imports the math, never the reverse.
"""

from .auth import CLIENT_ENV, OWNER_ENV, Tokens, new_token
from .client import MODES, AsyncClient, Client
from .cluster import DatacenterProcess, Datacenters, start_datacenters
from .errors import (
    AuthError,
    ConfigError,
    CorruptVolume,
    DatacenterError,
    InvalidVolumeId,
    ManifestError,
    NetError,
    NotEnoughShares,
    ServiceStartError,
    StoreError,
    StoreLocked,
    UploadError,
    VolumeExists,
    VolumeNotFound,
)
from .manifest import DatacenterEntry, Manifest
from .owner import (
    PublishResult,
    UploadResult,
    aupload,
    manifest_for,
    prepare,
    publish,
    upload_shares,
)
from .results import DatacenterReport, ViewResult
from .service import Datacenter, Limits
from .store import ShareStore, VolumeInfo
from .tamper import MODES as TAMPER_MODES

__all__ = [
    "AsyncClient",
    "AuthError",
    "CLIENT_ENV",
    "Client",
    "ConfigError",
    "CorruptVolume",
    "Datacenter",
    "DatacenterEntry",
    "DatacenterError",
    "DatacenterProcess",
    "DatacenterReport",
    "Datacenters",
    "InvalidVolumeId",
    "Limits",
    "MODES",
    "Manifest",
    "ManifestError",
    "NetError",
    "NotEnoughShares",
    "OWNER_ENV",
    "PublishResult",
    "ServiceStartError",
    "ShareStore",
    "StoreError",
    "StoreLocked",
    "TAMPER_MODES",
    "Tokens",
    "UploadError",
    "UploadResult",
    "ViewResult",
    "VolumeExists",
    "VolumeInfo",
    "VolumeNotFound",
    "aupload",
    "manifest_for",
    "new_token",
    "prepare",
    "publish",
    "start_datacenters",
    "upload_shares",
]
