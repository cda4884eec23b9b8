"""Ed25519 key pairs of the owner and the clients (PyCA ``cryptography``).

Files (``sharecast keys new --owner|--client -o DIR`` writes ``NAME.key`` and ``NAME.pub``):

``NAME.key``  the private key, PKCS#8 PEM (``-----BEGIN PRIVATE KEY-----``), unencrypted,
    mode 0600. :func:`load_private_key` refuses a file that its group or others may read
    (or write): a private key must be the owner's alone.
``NAME.pub``  the public key, one line ``sharecast-ed25519 <base64 of the 32 raw bytes> NAME``
    (the OpenSSH shape). A datacenter's ``--client-keys`` file holds several such lines, one
    per client (``#`` comments and blank lines are ignored); removing a line revokes that
    client.

A key's **id** is the hex of the first 16 bytes of SHA-256 of its 32 raw public bytes; a
request names the key it is signed with by this id.
"""

from __future__ import annotations

import base64
import hashlib
import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from .errors import ConfigError

PUBLIC_PREFIX = "sharecast-ed25519"
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
#: key material without PEM armour (base64 of a DER key or raw bytes), not a file name
_B64_RE = re.compile(r"[A-Za-z0-9+/]{40,}={0,2}")


def key_id(raw_public: bytes) -> str:
    """The id of a public key: hex of the first 16 bytes of SHA-256 of its raw 32 bytes."""
    return hashlib.sha256(raw_public).digest()[:16].hex()


@dataclass(frozen=True)
class PublicKey:
    """An Ed25519 public key with its id and a name (from its ``.pub`` line)."""

    raw: bytes
    name: str = ""

    def __post_init__(self) -> None:
        if len(self.raw) != 32:
            raise ConfigError(f"an Ed25519 public key has 32 bytes, got {len(self.raw)}")

    @property
    def id(self) -> str:
        return key_id(self.raw)

    def verify(self, signature: bytes, message: bytes) -> bool:
        """True when ``signature`` is this key's Ed25519 signature of ``message``."""
        try:
            Ed25519PublicKey.from_public_bytes(self.raw).verify(signature, message)
        except (InvalidSignature, ValueError):
            return False
        return True

    def line(self) -> str:
        """The ``.pub`` line."""
        name = f" {self.name}" if self.name else ""
        return f"{PUBLIC_PREFIX} {base64.b64encode(self.raw).decode()}{name}"

    @classmethod
    def parse(cls, line: str, *, where: str = "public key") -> PublicKey:
        parts = line.split()
        if len(parts) not in (2, 3) or parts[0] != PUBLIC_PREFIX:
            got = "PEM text (a private key?)" if "-----" in line else "another line"
            raise ConfigError(  # the line itself is never shown: it may be a private key's
                f"{where}: expected '{PUBLIC_PREFIX} <base64> [NAME]', got {got}"
            )
        try:
            raw = base64.b64decode(parts[1], validate=True)
        except ValueError:
            raise ConfigError(f"{where}: the key is not base64") from None
        if len(raw) != 32:
            raise ConfigError(f"{where}: an Ed25519 public key has 32 bytes, got {len(raw)}")
        return cls(raw, parts[2] if len(parts) == 3 else "")


class PrivateKey:
    """An Ed25519 private key (``repr`` never shows it)."""

    def __init__(self, key: Ed25519PrivateKey, name: str = "") -> None:
        self._key = key
        self.name = name
        raw = key.public_key().public_bytes(
            serialization.Encoding.Raw, serialization.PublicFormat.Raw
        )
        self.public = PublicKey(raw, name)

    @classmethod
    def generate(cls, name: str = "") -> PrivateKey:
        return cls(Ed25519PrivateKey.generate(), name)

    @property
    def id(self) -> str:
        return self.public.id

    def sign(self, message: bytes) -> bytes:
        return self._key.sign(message)

    def pem(self) -> bytes:
        return self._key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )

    def __repr__(self) -> str:
        return f"PrivateKey(id={self.id}, name={self.name!r}, <private>)"


def shown_path(path: str | os.PathLike[str]) -> str:
    """``path`` as an error message may show it: never the content of a key.

    A key option or variable (``--key``, ``SHARECAST_CLIENT_KEY``, ...) must name a **file**;
    a value that holds key text instead (PEM armour, a public key line, several lines, bare
    base64 that names no file, or anything too long or unprintable to be a path) is
    described, never echoed.
    """
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    if (
        "-----" in text
        or PUBLIC_PREFIX in text
        or len(text) > 1024
        or not text.isprintable()
        or (_B64_RE.fullmatch(text) is not None and not os.path.exists(text))
    ):
        return (
            "(a value that is not a file path; it looks like key text, which is not shown: "
            "put the key in a file and give the file's path)"
        )
    return text


def check_key_name(name: str) -> str:
    if not _NAME_RE.fullmatch(name):
        raise ConfigError(f"key name must be 1..64 of [A-Za-z0-9._-], got {name!r}")
    return name


def write_key_pair(key: PrivateKey, directory: str | os.PathLike[str], name: str) -> Path:
    """Write ``DIR/NAME.key`` (0600, never overwritten) and ``DIR/NAME.pub``; the key path."""
    check_key_name(name)
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    priv, pub = d / f"{name}.key", d / f"{name}.pub"
    for p in (priv, pub):
        if p.exists():
            raise ConfigError(f"{p} exists; remove it first or choose another --name / -o")
    fd = os.open(priv, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(key.pem())
    os.chmod(priv, 0o600)
    pub.write_text(PublicKey(key.public.raw, name).line() + "\n")
    return priv


def load_private_key(path: str | os.PathLike[str]) -> PrivateKey:
    """An Ed25519 private key from a PKCS#8 PEM file that only its owner may read."""
    p, shown = Path(path), shown_path(path)
    try:
        st = p.stat()
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read private key {shown}: {exc.strerror or 'error'}") from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ConfigError(
            f"private key {shown} is readable or writable by others (mode "
            f"{stat.S_IMODE(st.st_mode):04o}); run: chmod 600 {shown}"
        )
    try:
        key = serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError):  # the library's message may quote the file: not shown
        raise ConfigError(f"{shown} is not an unencrypted PEM private key") from None
    if not isinstance(key, Ed25519PrivateKey):
        raise ConfigError(f"{shown} is not an Ed25519 key")
    return PrivateKey(key, p.stem)


def parse_public_keys(text: str, *, where: str) -> list[PublicKey]:
    """Every public key line of ``text`` (``#`` comments and blank lines skipped)."""
    keys: list[PublicKey] = []
    for i, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        keys.append(PublicKey.parse(line, where=f"{where} line {i}"))
    return keys


def load_public_keys(path: str | os.PathLike[str]) -> list[PublicKey]:
    """The public keys of a ``.pub`` or ``--client-keys`` file."""
    shown = shown_path(path)
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else "not text"
        raise ConfigError(f"cannot read public keys {shown}: {why or 'error'}") from None
    return parse_public_keys(text, where=shown)


def load_public_key(path: str | os.PathLike[str]) -> PublicKey:
    """The one public key of a ``.pub`` file."""
    keys = load_public_keys(path)
    if len(keys) != 1:
        raise ConfigError(f"{shown_path(path)} must hold exactly one public key, found {len(keys)}")
    return keys[0]
