"""sharecast.net — owner, datacenters and client as separate networked services.

::

    from sharecast.net import start_datacenters, publish, Client
    with start_datacenters(5, "/tmp/dcs") as dcs:      # 5 real processes, TLS, fresh keys
        res = publish(volume, dcs.endpoints, key=dcs.owner_key, ca=dcs.ca, scheme="mpvr",
                      k=3, label="head", progress=False)
        with Client(res.manifest, key=dcs.client_key, owner_key=dcs.owner_public,
                    ca=dcs.ca) as client:
            view = client.view(client.camera(azimuth=30, width=512, height=512))
            view.rgb, view.verified, view.tampering, view.summary()

Modules: :mod:`.keys` (Ed25519 key files), :mod:`.auth` (signed requests), :mod:`.transport`
(TLS and the loopback rule), :mod:`.devca` (throwaway loopback CA), :mod:`.store` (Zarr
share store with a chunk index, atomic commits), :mod:`.service` (the datacenter without
HTTP), :mod:`.pool` (bounded render worker, admission), :mod:`.app` (FastAPI),
:mod:`.server` (uvicorn), :mod:`.cluster` (datacenter processes), :mod:`.owner` (publish),
:mod:`.manifest` (signed), :mod:`.client` and :mod:`.results` (frames), :mod:`.wireio`
(share images with nonce), :mod:`.tamper` (TEST/DEMO adversary), :mod:`.models` (request
bodies), :mod:`.errors` (the exception tree).
Nothing outside the CLI imports this package; it imports the math, never the reverse.
"""

from .auth import CLIENT_KEY_ENV, OWNER_KEY_ENV, Signer, Verifier
from .client import MODES, AsyncClient, Client
from .cluster import ClusterKeys, DatacenterProcess, Datacenters, start_datacenters
from .errors import (
    AuthError,
    ConfigError,
    CorruptVolume,
    DatacenterError,
    InvalidVolumeId,
    ManifestError,
    NetError,
    NotEnoughShares,
    Refused,
    ServiceStartError,
    StoreError,
    StoreFull,
    StoreLocked,
    UploadError,
    VolumeExists,
    VolumeNotFound,
)
from .keys import (
    PrivateKey,
    PublicKey,
    load_private_key,
    load_public_key,
    load_public_keys,
    write_key_pair,
)
from .manifest import DatacenterEntry, Manifest
from .owner import (
    PublishResult,
    UploadResult,
    aupload,
    manifest_for,
    new_volume_id,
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
    "CLIENT_KEY_ENV",
    "Client",
    "ClusterKeys",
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
    "OWNER_KEY_ENV",
    "PrivateKey",
    "PublicKey",
    "PublishResult",
    "Refused",
    "ServiceStartError",
    "ShareStore",
    "Signer",
    "StoreError",
    "StoreFull",
    "StoreLocked",
    "TAMPER_MODES",
    "UploadError",
    "UploadResult",
    "Verifier",
    "ViewResult",
    "VolumeExists",
    "VolumeInfo",
    "VolumeNotFound",
    "aupload",
    "load_private_key",
    "load_public_key",
    "load_public_keys",
    "manifest_for",
    "new_volume_id",
    "prepare",
    "publish",
    "start_datacenters",
    "upload_shares",
    "write_key_pair",
]
