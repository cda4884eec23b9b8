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

Public API (``__all__``):

* parties — :class:`Client`, :class:`AsyncClient` (the client: views and their recovery),
  :func:`publish`, :func:`upload_shares`, :func:`aupload`, :func:`manifest_for`,
  :func:`new_volume_id` (the owner), :class:`Datacenter` and :class:`Limits` (a datacenter
  without HTTP), :func:`start_datacenters` → :class:`Datacenters` (local processes);
* results — :class:`ViewResult`, :class:`DatacenterReport`, :class:`PublishResult`,
  :class:`UploadResult`, :class:`VolumeInfo`;
* manifests and keys — :class:`Manifest`, :class:`DatacenterEntry`, :class:`PrivateKey`,
  :class:`PublicKey`, :func:`write_key_pair`, :class:`Signer`, :class:`Verifier`,
  ``OWNER_KEY_ENV`` and ``CLIENT_KEY_ENV`` (environment variables naming key files);
* errors — :class:`NetError` and its tree: :class:`ConfigError`, :class:`ManifestError`,
  :class:`StoreError`, :class:`InvalidVolumeId`, :class:`VolumeNotFound`,
  :class:`VolumeExists`, :class:`StoreLocked`, :class:`StoreFull`, :class:`CorruptVolume`,
  :class:`DatacenterError`, :class:`AuthError`, :class:`UploadError`,
  :class:`NotEnoughShares`, :class:`Superseded`, :class:`ServiceStartError`,
  :class:`Refused`.
"""

from .auth import CLIENT_KEY_ENV, OWNER_KEY_ENV, Signer, Verifier
from .client import AsyncClient, Client
from .cluster import Datacenters, start_datacenters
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
    Superseded,
    UploadError,
    VolumeExists,
    VolumeNotFound,
)
from .keys import PrivateKey, PublicKey, write_key_pair
from .manifest import DatacenterEntry, Manifest
from .owner import (
    PublishResult,
    UploadResult,
    aupload,
    manifest_for,
    new_volume_id,
    publish,
    upload_shares,
)
from .results import DatacenterReport, ViewResult
from .service import Datacenter, Limits
from .store import VolumeInfo

__all__ = [
    "AsyncClient",
    "AuthError",
    "CLIENT_KEY_ENV",
    "Client",
    "ConfigError",
    "CorruptVolume",
    "Datacenter",
    "DatacenterEntry",
    "DatacenterError",
    "DatacenterReport",
    "Datacenters",
    "InvalidVolumeId",
    "Limits",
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
    "Signer",
    "StoreError",
    "StoreFull",
    "StoreLocked",
    "Superseded",
    "UploadError",
    "UploadResult",
    "Verifier",
    "ViewResult",
    "VolumeExists",
    "VolumeInfo",
    "VolumeNotFound",
    "aupload",
    "manifest_for",
    "new_volume_id",
    "publish",
    "start_datacenters",
    "upload_shares",
    "write_key_pair",
]
