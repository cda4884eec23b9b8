"""The one exception tree of :mod:`sharecast.net`.

Everything the network layer raises on purpose is a :class:`NetError` (a ``RuntimeError``,
so the command line prints it as one line); the ones caused by what the caller passed are
also ``ValueError``::

    NetError(SharecastError, RuntimeError)
    ├── ConfigError(ValueError)        bad options: keys, URLs, transport, sizes, tamper mode
    │   └── ManifestError              a manifest that cannot be read or does not validate
    ├── StoreError                     the datacenter's on-disk share store
    │   ├── InvalidVolumeId(ValueError) an id outside [A-Za-z0-9._-] (never touches the disk)
    │   ├── VolumeNotFound             no committed volume of that id
    │   ├── VolumeExists               an upload would replace a volume without ``replace``
    │   ├── StoreLocked                another datacenter process holds the store
    │   ├── StoreFull                  the disk is full (ENOSPC): nothing was written (507)
    │   └── CorruptVolume              a stored chunk is missing, truncated or fails its
    │                                  checksum, or its metadata is unreadable (503; IntegrityError)
    ├── DatacenterError                a datacenter answered an error (``url``, ``status``,
    │   │                              ``detail``) or could not be reached (``status`` None)
    │   └── AuthError                  401 / 403: a request the datacenter did not accept
    │                                  as signed by a key it knows for that role
    ├── UploadError                    publishing failed at one or more datacenters
    │                                  (``failures``: url -> message)
    ├── NotEnoughShares(InsufficientShares)
    │                                  fewer than k valid share images arrived
    │                                  (``reports``: what each datacenter did)
    ├── Superseded                     a view asked on a ``channel`` was cancelled by a
    │                                  newer view on the same channel (latest request wins)
    ├── ServiceStartError              a datacenter process exited or never became healthy
    └── Refused                        the datacenter's one HTTP refusal: ``status`` (4xx, 503,
                                       507), ``detail`` and extra ``headers``

:class:`Refused` is raised inside the datacenter (signature checks, request validation, the
bounded pools) and mapped by :mod:`.app` to ``{"detail": "..."}`` answers with one log line;
it never reaches a client as an exception.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..errors import IntegrityError, SharecastError
from ..schemes import InsufficientShares


class NetError(SharecastError, RuntimeError):
    """Base of every error :mod:`sharecast.net` raises on purpose."""


class ConfigError(NetError, ValueError):
    """An option that cannot work (the message says which and what to do)."""


class ManifestError(ConfigError):
    """A client manifest that cannot be read or does not validate."""


class StoreError(NetError):
    """The datacenter's share store."""


class InvalidVolumeId(StoreError, ValueError):
    """A volume id outside ``[A-Za-z0-9][A-Za-z0-9._-]{0,63}``."""


class VolumeNotFound(StoreError):
    """No committed share volume of that id."""


class VolumeExists(StoreError):
    """A volume of that id is stored and the upload did not ask to replace it."""


class StoreLocked(StoreError):
    """Another datacenter process holds the store's lock."""


class StoreFull(StoreError):
    """The store's disk is full (ENOSPC); the partial write was removed."""


class CorruptVolume(StoreError, IntegrityError):
    """A stored chunk is missing, truncated or fails its checksum, or the metadata is bad."""


class DatacenterError(NetError):
    """A datacenter refused a request or could not be reached."""

    def __init__(
        self, message: str, *, url: str = "", status: int | None = None, detail: str = ""
    ) -> None:
        super().__init__(message)
        self.url = url
        self.status = status
        self.detail = detail


class AuthError(DatacenterError):
    """401 / 403: the request was not signed by a key this datacenter knows for the role."""


class UploadError(NetError):
    """Publishing a volume failed at one or more datacenters."""

    def __init__(
        self,
        message: str,
        *,
        failures: Mapping[str, str] | None = None,
        refused: bool = False,
        resume: str | None = None,
        rolled_back: Mapping[str, str] | None = None,
    ) -> None:
        super().__init__(message)
        self.failures = dict(failures or {})
        #: some datacenter refused the upload for good (retrying cannot help)
        self.refused = refused
        #: the publish folder to resume from (``publish --resume``), when it was kept
        self.resume = resume
        #: what the rollback did at each datacenter, when the publish was rolled back
        self.rolled_back = dict(rolled_back) if rolled_back is not None else None


class NotEnoughShares(NetError, InsufficientShares):
    """Fewer than k valid share images arrived; ``reports`` says what each datacenter did."""

    def __init__(self, message: str, *, reports: Sequence[object] = ()) -> None:
        super().__init__(message)
        self.reports = tuple(reports)


class Superseded(NetError):
    """A view on a ``channel`` was cancelled because a newer view on that channel began
    (latest request wins: a stale frame is dropped, not queued)."""


class ServiceStartError(NetError):
    """A datacenter process exited early or did not become healthy in time."""


class Refused(NetError):
    """A refused HTTP request: ``status``, a ``detail`` saying what was wrong, and ``headers``.

    A plain exception class (not a dataclass: Starlette sets ``__traceback__`` on it).
    """

    def __init__(
        self, status: int, detail: str, *, headers: Mapping[str, str] | None = None
    ) -> None:
        super().__init__(detail)
        self.status = int(status)
        self.detail = detail
        self.headers = dict(headers or {})
