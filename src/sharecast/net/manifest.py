"""The client manifest, signed by the owner: what a client needs to view a published volume.

JSON, written by the owner (``sharecast publish``), read by the client::

    {"format": "sharecast-manifest", "version": 2,
     "manifest": {
        "volume_id": "4f1c...(32 hex, random)",
        "label": "head CT, 2025-01",          # optional, human; never sent to a datacenter
        "sharing_nonce": "9a3e...(32 hex, random per sharing)",
        "params": {"scheme": "mpvr", "k": 3, "n": 5, "d": 4, "f": 6, "q": 2560000000013, ...},
        "geometry": {"shape": [nz, ny, nx], "spacing": [dx, dy, dz], "origin": [x, y, z],
                     "direction": [[...], [...], [...]]},   # optional: D, rows (LPS)
        "datacenters": [{"id": "dc1", "url": "https://10.0.0.1:8700", "x": 1,
                         "volume_sha256": "<hex SHA-256 of the share volume uploaded>"}, ...],
        "created": "2025-01-01T12:00:00Z",
        "owner_key": "<key id of the signing key>"},
     "signature": {"alg": "ed25519", "key": "<key id>", "value": "<base64>"}}

The signature is Ed25519 over ``b"SHARECAST-MANIFEST-V2\\n"`` followed by the canonical JSON
of the ``manifest`` object (keys sorted, separators ``,`` and ``:``, ASCII). A client
verifies it with the owner's **public** key, given out of band (``--owner-key``), before
every view (:meth:`Manifest.verify`) and refuses an unsigned or altered manifest.

The scheme parameters are public (they travel in every share file); the geometry is what the
datacenters know anyway (the opacity volume is public). No coefficients, colours or keys.
``geometry.direction`` (optional, absent in manifests from before it) is the volume's
voxel-to-patient direction matrix ``D`` (public geometry, DESIGN §4): the client converts
patient-space crop boxes and clip planes with it (:mod:`sharecast.render.patient`) before a
request, so a datacenter still receives grid-frame view options only. A manifest without it
keeps its signature (the key is written only when set).
"""

from __future__ import annotations

import base64
import json
import math
import os
import re
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from ..render import Geometry
from ..schemes import ParameterError, SchemeParams, get_scheme
from .auth import check_datacenter_id
from .errors import ConfigError, ManifestError
from .keys import PrivateKey, PublicKey
from .store import check_volume_id

FORMAT = "sharecast-manifest"
VERSION = 2
SIGNING_TAG = b"SHARECAST-MANIFEST-V2\n"
_HEX32 = re.compile(r"[0-9a-f]{32}")
_HEX64 = re.compile(r"[0-9a-f]{64}")


def check_url(url: object) -> str:
    """A datacenter base URL: ``http(s)://host[:port][/prefix]``, without a trailing slash."""
    if not isinstance(url, str):
        raise ConfigError(f"datacenter URL must be a string, got {url!r}")
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise ConfigError(f"datacenter URL must look like https://host:port, got {url!r}")
    if parts.query or parts.fragment or parts.username or parts.password:
        raise ConfigError(
            f"datacenter URL must not carry a query, fragment or credentials: {url!r}"
        )
    try:
        parts.port  # noqa: B018 - validates the port
    except ValueError as exc:
        raise ConfigError(f"datacenter URL {url!r}: {exc}") from None
    return url.rstrip("/")


def canonical_json(obj: object) -> bytes:
    """Keys sorted, no spaces, ASCII: the bytes a manifest signature covers (after the tag)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode()


@dataclass(frozen=True)
class DatacenterEntry:
    """Datacenter ``id`` at ``url`` holds share ``x``, uploaded with SHA-256 ``volume_sha256``."""

    url: str
    x: int
    id: str
    volume_sha256: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "url", check_url(self.url))
        check_datacenter_id(self.id)
        if isinstance(self.x, bool) or not isinstance(self.x, int) or self.x < 1:
            raise ConfigError(f"share index must be a positive integer, got {self.x!r}")
        if self.volume_sha256 and not _HEX64.fullmatch(self.volume_sha256):
            raise ConfigError(f"volume_sha256 must be 64 hex digits, got {self.volume_sha256!r}")


@dataclass(frozen=True)
class PresetSharing:
    """One preset's sharing in a publication of several presets (``publish --preset A
    --preset B``): its volume id on the datacenters, its sharing nonce and the upload digest
    of each datacenter's share, in the manifest's datacenter order."""

    name: str
    volume_id: str
    sharing_nonce: str = ""
    volume_sha256: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not 0 < len(self.name) <= 200:
            raise ManifestError(f"preset name must be a short string, got {self.name!r}")
        try:
            check_volume_id(self.volume_id)
        except ValueError as exc:
            raise ManifestError(str(exc)) from None
        if self.sharing_nonce and not _HEX32.fullmatch(self.sharing_nonce):
            raise ManifestError("preset sharing_nonce must be 32 hex digits")
        digests = tuple(self.volume_sha256)
        if any(d and not _HEX64.fullmatch(d) for d in digests):
            raise ManifestError("preset volume_sha256 must be 64 hex digits each")
        object.__setattr__(self, "volume_sha256", digests)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "volume_id": self.volume_id,
            "sharing_nonce": self.sharing_nonce,
            "volume_sha256": list(self.volume_sha256),
        }


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


@dataclass(frozen=True)
class Manifest:
    """A published volume as the client sees it (``signature`` set once signed)."""

    volume_id: str
    params: SchemeParams
    datacenters: tuple[DatacenterEntry, ...]
    shape: tuple[int, int, int]
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sharing_nonce: str = ""
    label: str | None = None
    created: str = field(default_factory=_now)
    owner_key: str = ""
    signature: bytes | None = None
    #: several presets in one publication (empty: one); the first is this manifest's own
    #: volume (``volume_id``, ``sharing_nonce``, the datacenters' digests)
    presets: tuple[PresetSharing, ...] = ()
    #: the volume's patient orientation ``D`` (rows; ``Volume.direction``), None: unknown
    direction: tuple[tuple[float, float, float], ...] | None = None

    def __post_init__(self) -> None:
        try:
            check_volume_id(self.volume_id)
        except ValueError as exc:
            raise ManifestError(str(exc)) from None
        dcs = tuple(self.datacenters)
        object.__setattr__(self, "datacenters", dcs)
        p = self.params
        xs = [d.x for d in dcs]
        if len(set(xs)) != len(xs):
            raise ManifestError(f"share indices repeat: {sorted(xs)}")
        ids = [d.id for d in dcs]
        if len(set(ids)) != len(ids):
            raise ManifestError(f"datacenter ids repeat: {sorted(ids)}")
        if any(x > p.n for x in xs):
            raise ManifestError(f"share indices {sorted(xs)} must lie in 1..n = {p.n}")
        if len(dcs) < p.k:
            raise ManifestError(f"{len(dcs)} datacenter(s) listed but k = {p.k} are needed")
        if self.sharing_nonce and not _HEX32.fullmatch(self.sharing_nonce):
            raise ManifestError("sharing_nonce must be 32 hex digits")
        presets = tuple(self.presets)
        object.__setattr__(self, "presets", presets)
        names = [ps.name for ps in presets]
        if len(set(names)) != len(names):
            raise ManifestError(f"preset names repeat: {names}")
        if any(len(ps.volume_sha256) not in (0, len(dcs)) for ps in presets):
            raise ManifestError("a preset lists upload digests for another set of datacenters")
        if presets and presets[0].volume_id != self.volume_id:
            raise ManifestError("the first preset must be the manifest's own volume")
        if self.label is not None and (not isinstance(self.label, str) or len(self.label) > 256):
            raise ManifestError("label must be a string of at most 256 characters")
        try:
            Geometry(self.shape, self.spacing, self.origin)
        except ValueError as exc:
            raise ManifestError(f"geometry: {exc}") from None
        object.__setattr__(self, "shape", tuple(int(s) for s in self.shape))
        object.__setattr__(self, "spacing", tuple(float(s) for s in self.spacing))
        object.__setattr__(self, "origin", tuple(float(s) for s in self.origin))
        if self.direction is not None:
            try:
                d = [[float(v) for v in row] for row in self.direction]
                ok = len(d) == 3 and all(len(r) == 3 for r in d)
                ok = ok and all(math.isfinite(v) for r in d for v in r)
                det = (
                    d[0][0] * (d[1][1] * d[2][2] - d[1][2] * d[2][1])
                    - d[0][1] * (d[1][0] * d[2][2] - d[1][2] * d[2][0])
                    + d[0][2] * (d[1][0] * d[2][1] - d[1][1] * d[2][0])
                ) if ok else 0.0  # fmt: skip
            except (TypeError, ValueError):
                ok, det = False, 0.0
            if not ok or abs(det) < 1e-6:
                raise ManifestError("geometry: direction must be a non-singular 3x3 matrix")
            object.__setattr__(self, "direction", tuple(tuple(r) for r in d))

    def __repr__(self) -> str:
        signed = "signed" if self.signature else "UNSIGNED"
        return (
            f"Manifest({self.volume_id!r}, {self.params.describe()}, "
            f"{[d.url for d in self.datacenters]}, {signed})"
        )

    @property
    def geometry(self) -> Geometry:
        return Geometry(self.shape, self.spacing, self.origin)

    @property
    def scheme_name(self) -> str:
        return get_scheme(self.params.scheme).display_name

    @property
    def urls(self) -> list[str]:
        return [d.url for d in self.datacenters]

    # -- signing ------------------------------------------------------------------------

    def body(self) -> dict[str, Any]:
        """The signed part, as JSON data."""
        out: dict[str, Any] = {
            "volume_id": self.volume_id,
            "sharing_nonce": self.sharing_nonce,
            "params": self.params.to_dict(),
            "geometry": {
                "shape": list(self.shape),
                "spacing": list(self.spacing),
                "origin": list(self.origin),
                **(
                    {}
                    if self.direction is None
                    else {"direction": [list(r) for r in self.direction]}
                ),
            },
            "datacenters": [
                {"id": d.id, "url": d.url, "x": d.x, "volume_sha256": d.volume_sha256}
                for d in self.datacenters
            ],
            "created": self.created,
            "owner_key": self.owner_key,
        }
        if self.label is not None:
            out["label"] = self.label
        if self.presets:
            out["presets"] = [ps.to_dict() for ps in self.presets]
        return out

    @property
    def preset_names(self) -> tuple[str, ...]:
        """The publication's presets (empty for a one-preset manifest)."""
        return tuple(ps.name for ps in self.presets)

    def for_preset(self, name: str) -> Manifest:
        """The manifest of preset ``name``'s sharing (``""``: this one), derived from this
        (verified) manifest: its volume id, sharing nonce and upload digests; unsigned."""
        if not name:
            return self
        for ps in self.presets:
            if ps.name == name:
                dcs = tuple(
                    replace(d, volume_sha256=ps.volume_sha256[i] if ps.volume_sha256 else "")
                    for i, d in enumerate(self.datacenters)
                )
                return replace(
                    self,
                    volume_id=ps.volume_id,
                    sharing_nonce=ps.sharing_nonce,
                    datacenters=dcs,
                    presets=(),
                    signature=None,
                )
        have = ", ".join(self.preset_names) or "none (one preset)"
        raise ManifestError(f"this publication has no preset {name!r}; presets: {have}")

    def signed_bytes(self) -> bytes:
        return SIGNING_TAG + canonical_json(self.body())

    def sign(self, key: PrivateKey) -> Manifest:
        """This manifest signed by ``key`` (the owner's)."""
        m = replace(self, owner_key=key.id, signature=None)
        return replace(m, signature=key.sign(m.signed_bytes()))

    def verify(self, owner: PublicKey) -> Manifest:
        """``self`` if signed by ``owner``; raise :class:`ManifestError` otherwise."""
        if self.signature is None:
            raise ManifestError("the manifest is not signed: ask the owner for a signed one")
        if self.owner_key != owner.id:
            raise ManifestError(
                f"the manifest is signed by key {self.owner_key}, not by the owner key "
                f"{owner.id} given with --owner-key"
            )
        if not owner.verify(self.signature, self.signed_bytes()):
            raise ManifestError("the manifest's signature does not verify: it was altered")
        return self

    # -- files --------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"format": FORMAT, "version": VERSION, "manifest": self.body()}
        if self.signature is not None:
            out["signature"] = {
                "alg": "ed25519",
                "key": self.owner_key,
                "value": base64.b64encode(self.signature).decode(),
            }
        return out

    @classmethod
    def from_dict(cls, d: object) -> Manifest:
        if not isinstance(d, dict):
            raise ManifestError("a manifest is a JSON object")
        if d.get("format") != FORMAT:
            raise ManifestError(f"not a sharecast manifest (format {d.get('format')!r})")
        if d.get("version") != VERSION:
            raise ManifestError(
                f"manifest version {d.get('version')!r}; this code reads version {VERSION} "
                "(publish the volume again)"
            )
        try:
            b = d["manifest"]
            geo = b["geometry"]
            sig = d.get("signature")
            value = None
            if sig is not None:
                if sig.get("alg") != "ed25519" or sig.get("key") != b["owner_key"]:
                    raise ManifestError("the signature block names another algorithm or key")
                value = base64.b64decode(sig["value"], validate=True)
            return cls(
                b["volume_id"],
                SchemeParams.from_dict(b["params"]),
                tuple(
                    DatacenterEntry(e["url"], e["x"], e["id"], e.get("volume_sha256", ""))
                    for e in b["datacenters"]
                ),
                tuple(geo["shape"]),
                tuple(geo["spacing"]),
                tuple(geo["origin"]),
                str(b.get("sharing_nonce", "")),
                b.get("label"),
                str(b.get("created", "")),
                str(b.get("owner_key", "")),
                value,
                tuple(
                    PresetSharing(
                        str(ps["name"]),
                        str(ps["volume_id"]),
                        str(ps.get("sharing_nonce", "")),
                        tuple(str(v) for v in ps.get("volume_sha256", ())),
                    )
                    for ps in b.get("presets", ())
                ),
                geo.get("direction"),
            )
        except ManifestError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError, ParameterError) as exc:
            what = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
            raise ManifestError(f"invalid manifest: {what}") from None

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the manifest atomically (mode 0600: the label may be sensitive)."""
        p = Path(path)
        tmp = p.with_name(f".{p.name}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            json.dump(self.to_dict(), f, indent=2)
            f.write("\n")
        os.replace(tmp, p)
        return p

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Manifest:
        try:
            text = Path(path).read_text()
        except (OSError, UnicodeDecodeError) as exc:
            why = exc.strerror if isinstance(exc, OSError) else "not text"
            raise ManifestError(f"cannot read manifest {path}: {why or exc}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ManifestError(f"manifest {path} is not JSON: {exc}") from None
        return cls.from_dict(data)
