"""The client manifest: what a client needs to view a published volume, nothing secret.

JSON, written by the owner (``sharecast publish``), read by the client::

    {"format": "sharecast-manifest", "version": 1,
     "volume_id": "head",
     "params": {"scheme": "mpvr", "k": 3, "n": 5, "d": 4, "f": 6, "q": 2560000000013, ...},
     "geometry": {"shape": [nz, ny, nx], "spacing": [dx, dy, dz], "origin": [x, y, z]},
     "datacenters": [{"url": "http://10.0.0.1:8700", "x": 1}, ...],
     "created": "2025-01-01T12:00:00Z"}

The scheme parameters are public (they travel in every share file); the geometry is what the
datacenters know anyway (the opacity volume is public) and lets the client place an orbit
camera. No polynomial coefficients, no colours, and no token unless the owner asks for the
client token to be included (``client_token``; the file is then written mode 0600).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from urllib.parse import urlsplit

from ..render import Geometry
from ..schemes import ParameterError, SchemeParams, get_scheme
from .auth import check_token
from .errors import ConfigError, ManifestError
from .store import check_volume_id

FORMAT = "sharecast-manifest"
VERSION = 1


def check_url(url: object) -> str:
    """A datacenter base URL: ``http(s)://host[:port][/prefix]``, without a trailing slash."""
    if not isinstance(url, str):
        raise ConfigError(f"datacenter URL must be a string, got {url!r}")
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise ConfigError(f"datacenter URL must look like http://host:port, got {url!r}")
    if parts.query or parts.fragment or parts.username or parts.password:
        raise ConfigError(
            f"datacenter URL must not carry a query, fragment or credentials: {url!r}"
        )
    try:
        parts.port  # noqa: B018 - validates the port
    except ValueError as exc:
        raise ConfigError(f"datacenter URL {url!r}: {exc}") from None
    return url.rstrip("/")


@dataclass(frozen=True)
class DatacenterEntry:
    """Datacenter ``url`` holds share ``x``."""

    url: str
    x: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "url", check_url(self.url))
        if isinstance(self.x, bool) or not isinstance(self.x, int) or self.x < 1:
            raise ConfigError(f"share index must be a positive integer, got {self.x!r}")


@dataclass(frozen=True)
class Manifest:
    """A published volume as the client sees it."""

    volume_id: str
    params: SchemeParams
    datacenters: tuple[DatacenterEntry, ...]
    shape: tuple[int, int, int]
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    created: str = field(default_factory=lambda: time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
    client_token: str | None = None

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
        if any(x > p.n for x in xs):
            raise ManifestError(f"share indices {sorted(xs)} must lie in 1..n = {p.n}")
        if len(dcs) < p.k:
            raise ManifestError(f"{len(dcs)} datacenter(s) listed but k = {p.k} are needed")
        try:
            Geometry(self.shape, self.spacing, self.origin)
        except ValueError as exc:
            raise ManifestError(f"geometry: {exc}") from None
        object.__setattr__(self, "shape", tuple(int(s) for s in self.shape))
        object.__setattr__(self, "spacing", tuple(float(s) for s in self.spacing))
        object.__setattr__(self, "origin", tuple(float(s) for s in self.origin))
        if self.client_token is not None:
            check_token(self.client_token, "the manifest's client token")

    def __repr__(self) -> str:
        tok = ", client_token=<hidden>" if self.client_token else ""
        return (
            f"Manifest({self.volume_id!r}, {self.params.describe()}, "
            f"{[d.url for d in self.datacenters]}{tok})"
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

    def without_token(self) -> Manifest:
        return replace(self, client_token=None)

    def to_dict(self) -> dict:
        out = {
            "format": FORMAT,
            "version": VERSION,
            "volume_id": self.volume_id,
            "params": self.params.to_dict(),
            "geometry": {
                "shape": list(self.shape),
                "spacing": list(self.spacing),
                "origin": list(self.origin),
            },
            "datacenters": [{"url": d.url, "x": d.x} for d in self.datacenters],
            "created": self.created,
        }
        if self.client_token:
            out["client_token"] = self.client_token
        return out

    @classmethod
    def from_dict(cls, d: object) -> Manifest:
        if not isinstance(d, dict):
            raise ManifestError("a manifest is a JSON object")
        if d.get("format") != FORMAT:
            raise ManifestError(f"not a sharecast manifest (format {d.get('format')!r})")
        if d.get("version") != VERSION:
            raise ManifestError(
                f"manifest version {d.get('version')!r}; this code reads version {VERSION}"
            )
        try:
            geo = d["geometry"]
            return cls(
                d["volume_id"],
                SchemeParams.from_dict(d["params"]),
                tuple(DatacenterEntry(e["url"], e["x"]) for e in d["datacenters"]),
                tuple(geo["shape"]),
                tuple(geo["spacing"]),
                tuple(geo["origin"]),
                str(d.get("created", "")),
                d.get("client_token"),
            )
        except ManifestError:
            raise
        except (KeyError, TypeError, ParameterError, ConfigError) as exc:
            what = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
            raise ManifestError(f"invalid manifest: {what}") from None

    def save(self, path: str | os.PathLike) -> Path:
        """Write the manifest atomically (mode 0600 when it holds a token)."""
        path = Path(path)
        tmp = path.with_name(f".{path.name}.tmp")
        mode = 0o600 if self.client_token else 0o644
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
        with os.fdopen(fd, "w") as f:
            json.dump(self.to_dict(), f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Manifest:
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise ManifestError(f"cannot read manifest {path}: {exc.strerror or exc}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ManifestError(f"manifest {path} is not JSON: {exc}") from None
        return cls.from_dict(data)
