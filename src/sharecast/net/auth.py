"""Bearer tokens: one for the owner (upload, list, delete), one for clients (render).

A datacenter is configured with both tokens, from options or from the environment
(``SHARECAST_OWNER_TOKEN``, ``SHARECAST_CLIENT_TOKEN``; options win). Each token grants
exactly one role: the client token cannot upload or delete, the owner token cannot render.
Requests carry ``Authorization: Bearer <token>``.

:func:`authorize` compares the presented token with **both** configured tokens using
:func:`hmac.compare_digest` (time independent of where the strings differ) and always
does both comparisons, so the answer time does not tell which role was close. Outcomes:

* no or malformed ``Authorization`` header → 401 (with ``WWW-Authenticate: Bearer``);
* a token that is neither → 401;
* the other role's token → 403.
"""

from __future__ import annotations

import hmac
import os
import re
import secrets
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

from .errors import ConfigError

OWNER_ENV = "SHARECAST_OWNER_TOKEN"
CLIENT_ENV = "SHARECAST_CLIENT_TOKEN"
#: shortest accepted token (a :func:`new_token` has 43 characters, 256 bits)
MIN_TOKEN_LENGTH = 16
MAX_TOKEN_LENGTH = 512
_TOKEN_RE = re.compile(r"[A-Za-z0-9._~+/=-]+")  # RFC 6750 b64token

Role = Literal["owner", "client"]


def new_token() -> str:
    """A fresh random token (256 bits from the CSPRNG, URL-safe base64)."""
    return secrets.token_urlsafe(32)


def check_token(token: object, what: str) -> str:
    """Validate a token's form: 16..512 characters of the RFC 6750 ``b64token`` set."""
    if not isinstance(token, str) or not _TOKEN_RE.fullmatch(token):
        raise ConfigError(
            f"{what} must be a non-empty string of [A-Za-z0-9._~+/=-] "
            "(e.g. secrets.token_urlsafe(32))"
        )
    if not MIN_TOKEN_LENGTH <= len(token) <= MAX_TOKEN_LENGTH:
        raise ConfigError(
            f"{what} must have {MIN_TOKEN_LENGTH}..{MAX_TOKEN_LENGTH} characters, "
            f"found {len(token)}"
        )
    return token


@dataclass(frozen=True)
class Tokens:
    """The owner and client tokens of a datacenter (never printed by ``repr``)."""

    owner: str
    client: str

    def __post_init__(self) -> None:
        check_token(self.owner, "the owner token")
        check_token(self.client, "the client token")
        if hmac.compare_digest(self.owner.encode(), self.client.encode()):
            raise ConfigError(
                "the owner and client tokens must differ (they grant different rights)"
            )

    def __repr__(self) -> str:
        return "Tokens(owner=<hidden>, client=<hidden>)"

    @classmethod
    def generate(cls) -> Tokens:
        """A fresh random pair."""
        return cls(new_token(), new_token())

    @classmethod
    def resolve(
        cls,
        owner: str | None = None,
        client: str | None = None,
        *,
        env: Mapping[str, str] | None = None,
    ) -> Tokens:
        """Tokens from the options, else from ``SHARECAST_OWNER_TOKEN`` / ``..._CLIENT_TOKEN``."""
        env = os.environ if env is None else env
        owner = owner or env.get(OWNER_ENV) or None
        client = client or env.get(CLIENT_ENV) or None
        missing = [name for name, v in (("owner", owner), ("client", client)) if not v]
        if missing:
            envs = {"owner": OWNER_ENV, "client": CLIENT_ENV}
            hint = ", ".join(f"--{m}-token or {envs[m]}" for m in missing)
            raise ConfigError(f"a datacenter needs both tokens; missing: {hint}")
        return cls(owner, client)  # type: ignore[arg-type]

    def as_env(self) -> dict[str, str]:
        """Environment variables that hand these tokens to a child process."""
        return {OWNER_ENV: self.owner, CLIENT_ENV: self.client}


def bearer(token: str) -> dict[str, str]:
    """The request header that presents ``token``."""
    return {"Authorization": f"Bearer {token}"}


def parse_bearer(header: str | None) -> str | None:
    """The token of an ``Authorization: Bearer <token>`` header, or None if absent/malformed."""
    if not header:
        return None
    scheme, _, value = header.strip().partition(" ")
    value = value.strip()
    if scheme.lower() != "bearer" or not value or len(value) > MAX_TOKEN_LENGTH:
        return None
    if not _TOKEN_RE.fullmatch(value):
        return None
    return value


@dataclass(frozen=True)
class AuthFailure(Exception):
    """Why a request was refused: the HTTP status (401/403) and a message."""

    status: int
    detail: str


def authorize(header: str | None, tokens: Tokens, role: Role) -> None:
    """Check the ``Authorization`` header for ``role``; raise :class:`AuthFailure` if refused."""
    if role not in ("owner", "client"):
        raise ValueError(f"role must be 'owner' or 'client', got {role!r}")
    given = parse_bearer(header)
    if given is None:
        raise AuthFailure(
            401, "missing or malformed bearer token: send 'Authorization: Bearer <token>'"
        )
    g = given.encode()
    is_owner = hmac.compare_digest(g, tokens.owner.encode())
    is_client = hmac.compare_digest(g, tokens.client.encode())
    if (role == "owner" and is_owner) or (role == "client" and is_client):
        return
    if is_owner or is_client:
        other = "owner" if is_owner else "client"
        what = "uploading, listing and deleting volumes" if role == "owner" else "rendering"
        raise AuthFailure(403, f"this is the {other} token; {what} needs the {role} token")
    raise AuthFailure(401, "invalid bearer token")
