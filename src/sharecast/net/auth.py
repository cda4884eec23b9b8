"""Signed requests: Ed25519 signatures addressed to one datacenter, with a timestamp and nonce.

No datacenter holds a secret: it is started with **public** keys only (the owner's, and one
per client), and its own id. A request it accepts was signed, for this datacenter only, a
moment ago, once — so nothing it sees or stores (disk, memory, the requests themselves)
works at another datacenter or a second time (DESIGN §4).

Every request but ``GET /v1/health`` carries::

    Authorization: Sharecast-Ed25519 key=<key id>, dc=<datacenter id>, ts=<unix seconds>,
                   nonce=<32 hex digits>, sig=<base64url signature, no padding>
    Content-Digest: sha-256=:<base64 of SHA-256 of the body>:        (RFC 9530; also for an
                                                                      empty body)

and ``sig`` is the Ed25519 signature of the UTF-8 **canonical string** (lines joined by
``\\n``, no trailing newline)::

    SHARECAST-REQUEST-V1
    <METHOD, upper case>
    <path with query, exactly as sent: /v1/volumes/abc?replace=false>
    <datacenter id>
    <ts>
    <nonce>
    <SHA-256 of the body, 64 lower-case hex digits>
    <key id>

The datacenter (:class:`Verifier`) refuses, with 401 and ``WWW-Authenticate:
Sharecast-Ed25519``: a missing or malformed header; a request addressed to another
datacenter id; a timestamp more than ``window`` (60) seconds from its clock; a key it does not
know; a bad signature; a nonce it has already accepted within the window (the nonce cache
holds each accepted nonce until its timestamp leaves the window, at most ``max_nonces``
entries: a full cache answers 503); a timestamp earlier than the datacenter process's start
(the nonce cache lives in memory only, so this is what stops a request captured before a
restart from being accepted again after it; clients sign every request, retries included,
afresh). A client whose clock runs ahead by d seconds signs timestamps that a restart taking
less than d seconds does not refuse: keep the clocks in sync (NTP). A valid signature by a
key of the **other** role is 403.
The body's digest is checked against ``Content-Digest`` once the body is read (400 if it
differs). Key files: :mod:`.keys`; the key files are re-read when their content changes
(its SHA-256 is checked on every request, not the mtime), so removing a client's line
revokes it at once.
"""

from __future__ import annotations

import base64
import hashlib
import heapq
import logging
import math
import os
import re
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import httpx

from .errors import ConfigError, Refused
from .keys import PrivateKey, PublicKey, load_public_keys, shown_path

log = logging.getLogger("sharecast.datacenter")

SCHEME = "Sharecast-Ed25519"
CANONICAL_TAG = "SHARECAST-REQUEST-V1"
#: seconds a signed request stays valid either side of the datacenter's clock
WINDOW_S = 60.0
MAX_NONCES = 200_000
OWNER_KEY_ENV = "SHARECAST_OWNER_KEY"  # names the owner's private key FILE
CLIENT_KEY_ENV = "SHARECAST_CLIENT_KEY"  # names a client's private key FILE
EMPTY_SHA256 = hashlib.sha256(b"").digest()
_DC_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
_PARAM_RE = re.compile(r"\s*([a-z]+)=([A-Za-z0-9._~+/=-]+)\s*")
_FIELDS = ("key", "dc", "ts", "nonce", "sig")

Role = Literal["owner", "client"]


def check_datacenter_id(dc: object) -> str:
    """A datacenter id: 1..64 of ``[A-Za-z0-9._-]`` starting with a letter or digit."""
    if not isinstance(dc, str) or not _DC_RE.fullmatch(dc):
        raise ConfigError(
            f"datacenter id must be 1..64 of [A-Za-z0-9._-] starting alphanumeric, got {dc!r}"
        )
    return dc


def canonical(
    method: str, path: str, datacenter: str, ts: int, nonce: str, body_sha256: bytes, key: str
) -> bytes:
    """The bytes a request signature covers (see the module docstring)."""
    return "\n".join(
        (CANONICAL_TAG, method.upper(), path, datacenter, str(ts), nonce, body_sha256.hex(), key)
    ).encode()


def content_digest(body_sha256: bytes) -> str:
    """The RFC 9530 ``Content-Digest`` value of a SHA-256."""
    return f"sha-256=:{base64.b64encode(body_sha256).decode()}:"


def parse_content_digest(value: str | None) -> bytes | None:
    """The SHA-256 of a ``Content-Digest`` header (None if it has no sha-256 member)."""
    if value is None:
        return None
    for item in value.split(","):
        alg, _, rest = item.strip().partition("=")
        if alg.strip().lower() != "sha-256":
            continue
        rest = rest.strip()
        try:
            if not (rest.startswith(":") and rest.endswith(":")):
                raise ValueError("not an RFC 8941 byte sequence")
            raw = base64.b64decode(rest[1:-1], validate=True)
            if len(raw) != 32:
                raise ValueError(f"{len(raw)} bytes, expected 32")
        except ValueError as exc:
            raise Refused(
                400,
                f"malformed Content-Digest sha-256 ({exc}); send "
                "'Content-Digest: sha-256=:<base64>:'",
            ) from None
        return raw
    return None


def _b64url(data: bytes) -> str:
    return base64.urlsafe_b64encode(data).rstrip(b"=").decode()


def _unb64url(text: str) -> bytes:
    return base64.urlsafe_b64decode(text + "=" * (-len(text) % 4))


class Signer:
    """Signs requests with one private key (the owner's or a client's)."""

    def __init__(self, key: PrivateKey, *, clock: Callable[[], float] = time.time) -> None:
        self.key = key
        self.clock = clock

    def __repr__(self) -> str:
        return f"Signer({self.key!r})"

    def headers(
        self, method: str, url: str | httpx.URL, datacenter: str, body_sha256: bytes
    ) -> dict[str, str]:
        """``Authorization`` and ``Content-Digest`` for one request to ``datacenter``."""
        path = httpx.URL(url).raw_path.decode("ascii")
        ts = int(self.clock())
        nonce = os.urandom(16).hex()
        msg = canonical(method, path, datacenter, ts, nonce, body_sha256, self.key.id)
        sig = _b64url(self.key.sign(msg))
        return {
            "Authorization": (
                f"{SCHEME} key={self.key.id}, dc={datacenter}, ts={ts}, nonce={nonce}, sig={sig}"
            ),
            "Content-Digest": content_digest(body_sha256),
        }


@dataclass(frozen=True)
class Principal:
    """Who signed an accepted request."""

    role: Role
    key_id: str
    name: str
    body_sha256: bytes


def _unauthorized(detail: str) -> Refused:
    return Refused(401, detail, headers={"WWW-Authenticate": SCHEME})


def parse_authorization(header: str | None) -> dict[str, str]:
    """The fields of a ``Sharecast-Ed25519`` header; raise a 401 :class:`Refused` if malformed."""
    if not header:
        raise _unauthorized(
            f"missing signature: send 'Authorization: {SCHEME} key=..., dc=..., ts=..., "
            "nonce=..., sig=...' (sharecast clients do this with a key file)"
        )
    scheme, _, rest = header.strip().partition(" ")
    if scheme != SCHEME or len(header) > 1024:
        raise _unauthorized(f"malformed Authorization header: expected the {SCHEME} scheme")
    fields: dict[str, str] = {}
    for part in rest.split(","):
        m = _PARAM_RE.fullmatch(part)
        if m is None or m.group(1) in fields:
            raise _unauthorized("malformed Authorization header")
        fields[m.group(1)] = m.group(2)
    if set(fields) != set(_FIELDS):
        raise _unauthorized(f"Authorization needs exactly the fields {', '.join(_FIELDS)}")
    if not re.fullmatch(r"[0-9a-f]{32}", fields["nonce"]) or not re.fullmatch(
        r"[0-9]{1,12}", fields["ts"]
    ):
        raise _unauthorized("malformed nonce (32 hex digits) or ts (unix seconds)")
    return fields


class KeyFile:
    """Public keys from a file, re-read whenever its **content** changes (SHA-256 per call).

    The file is read and hashed on every call (it is a few lines), so any edit counts, one
    that keeps the size and the mtime included: removing a client's line revokes it at the
    next request. A file that cannot be read or parsed any more yields **no** keys (fail
    closed) and one error log line, until it is fixed.
    """

    def __init__(self, path: str | os.PathLike[str], role: Role) -> None:
        self.path = Path(path)
        self.role = role
        self._lock = threading.Lock()
        self._sig: bytes | None = None
        self._keys: dict[str, PublicKey] = {}
        keys = load_public_keys(self.path)  # raise at start: a datacenter must have its keys
        if not keys:
            raise ConfigError(f"{shown_path(self.path)} holds no {role} public key")
        self._reload(self._digest())

    def _digest(self) -> bytes | None:
        try:
            return hashlib.sha256(self.path.read_bytes()).digest()
        except OSError:
            return None

    def _reload(self, sig: bytes | None) -> None:
        try:
            keys = {k.id: k for k in load_public_keys(self.path)}
        except ConfigError as exc:
            if self._sig is not None or self._keys:
                log.error(
                    "%s keys: %s; refusing every %s request until fixed", self.role, exc, self.role
                )
            keys = {}
        if sig is None:
            keys = {}
        self._keys, self._sig = keys, sig
        log.info("%s keys: %d from %s", self.role, len(keys), shown_path(self.path))

    def keys(self) -> Mapping[str, PublicKey]:
        with self._lock:
            sig = self._digest()
            if sig != self._sig:
                self._reload(sig)
            return self._keys


class NonceCache:
    """Nonces accepted within the window, each kept until its timestamp leaves the window."""

    def __init__(self, window: float, max_entries: int) -> None:
        self.window = window
        self.max_entries = max_entries
        self._seen: set[tuple[str, str]] = set()
        self._heap: list[tuple[float, tuple[str, str]]] = []
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._seen)

    def add(self, key: str, nonce: str, ts: float, now: float) -> bool:
        """Record ``nonce`` of ``key``; False if it was seen (a replay)."""
        with self._lock:
            while self._heap and self._heap[0][0] < now:
                _, old = heapq.heappop(self._heap)
                self._seen.discard(old)
            item = (key, nonce)
            if item in self._seen:
                return False
            if len(self._seen) >= self.max_entries:
                raise Refused(
                    503,
                    f"{self.max_entries} signed requests within the last {self.window:g} s "
                    "(the replay cache is full); try again shortly",
                    headers={"Retry-After": str(max(1, round(self.window)))},
                )
            self._seen.add(item)
            heapq.heappush(self._heap, (ts + self.window, item))
            return True


class Verifier:
    """The datacenter's check of signed requests (see the module docstring)."""

    def __init__(
        self,
        datacenter: str,
        owner_keys: KeyFile,
        client_keys: KeyFile,
        *,
        window: float = WINDOW_S,
        max_nonces: int = MAX_NONCES,
        clock: Callable[[], float] = time.time,
        not_before: float | None = None,
    ) -> None:
        self.datacenter = check_datacenter_id(datacenter)
        self.owner_keys = owner_keys
        self.client_keys = client_keys
        both = set(owner_keys.keys()) & set(client_keys.keys())
        if both:
            raise ConfigError(
                "a key is both the owner's and a client's (ids "
                f"{', '.join(sorted(both))}): give each party its own key"
            )
        self.window = float(window)
        self.clock = clock
        self.nonces = NonceCache(self.window, max_nonces)
        #: requests signed (``ts``, whole seconds) before this are refused: the nonce cache
        #: holds only what this process accepted, so nothing signed before it started may
        #: pass. Default: the second this verifier was made in; the datacenter server sets
        #: the next whole second and listens only from then on (:func:`.server.serve`), so
        #: every request it can receive was signed at or after it.
        self.not_before = math.floor(clock()) if not_before is None else int(not_before)

    @classmethod
    def from_files(
        cls,
        datacenter: str,
        owner_key: str | os.PathLike[str],
        client_keys: str | os.PathLike[str],
        *,
        window: float = WINDOW_S,
        max_nonces: int = MAX_NONCES,
        clock: Callable[[], float] = time.time,
        not_before: float | None = None,
    ) -> Verifier:
        return cls(
            datacenter,
            KeyFile(owner_key, "owner"),
            KeyFile(client_keys, "client"),
            window=window,
            max_nonces=max_nonces,
            clock=clock,
            not_before=not_before,
        )

    def verify(self, method: str, path: str, headers: Mapping[str, str], role: Role) -> Principal:
        """Check one request for ``role``; raise :class:`Refused` (401 / 403 / 400) if refused."""
        f = parse_authorization(headers.get("authorization"))
        if f["dc"] != self.datacenter:
            raise _unauthorized(
                f"this request is addressed to datacenter {f['dc']!r}; this is {self.datacenter!r}"
            )
        now = self.clock()
        ts = int(f["ts"])
        if abs(now - ts) > self.window:
            raise _unauthorized(
                f"request timestamp is {now - ts:+.0f} s from this datacenter's clock "
                f"(more than {self.window:g} s): check the clocks, or a replayed request"
            )
        if ts < self.not_before:
            raise _unauthorized(
                f"request signed before this datacenter started ({self.not_before - ts} s "
                "before; a request from before a restart may be a replay): sign again"
            )
        digest = parse_content_digest(headers.get("content-digest"))
        if digest is None:
            raise _unauthorized("a signed request needs 'Content-Digest: sha-256=:<base64>:'")
        mine = self.owner_keys if role == "owner" else self.client_keys
        other = self.client_keys if role == "owner" else self.owner_keys
        pub = mine.keys().get(f["key"])
        wrong_role = pub is None and f["key"] in other.keys()
        key = pub or other.keys().get(f["key"])
        if key is None:
            raise _unauthorized(f"unknown key {f['key']} (not configured, or revoked)")
        try:
            sig = _unb64url(f["sig"])
        except ValueError:
            sig = b""
        msg = canonical(method, path, f["dc"], ts, f["nonce"], digest, f["key"])
        if not key.verify(sig, msg):
            raise _unauthorized("bad signature (method, path, body digest, time, nonce or id)")
        if not self.nonces.add(f["key"], f["nonce"], ts, now):
            raise _unauthorized("replayed request (this nonce was already used)")
        if wrong_role:
            theirs = "client" if role == "owner" else "owner"
            what = "uploading, listing and deleting volumes" if role == "owner" else "rendering"
            raise Refused(403, f"signed by a {theirs} key; {what} needs the {role} key")
        return Principal(role, key.id, key.name, digest)
