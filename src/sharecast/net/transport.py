"""Transport rules shared by every client (owner uploads, views, listings).

* ``https://`` is verified against ``ca`` (a PEM file of trusted CA certificates) or, when
  none is given, the system's trust store (:func:`ssl.create_default_context`); the host name
  must match the certificate.
* ``http://`` is allowed only to loopback (``127.0.0.0/8``, ``::1``, ``localhost``);
  anything else needs ``insecure_http=True`` (``--insecure-http``) and prints a warning:
  an observer near the owner would see every share volume, near a client every share image.
"""

from __future__ import annotations

import ipaddress
import os
import ssl
import sys
from urllib.parse import urlsplit

from .errors import ConfigError


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback IP addresses."""
    h = host.strip("[]").lower()
    if h == "localhost" or h.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def check_transport(url: str, *, insecure_http: bool = False) -> str:
    """``url`` if its transport is allowed (see the module docstring), else ConfigError."""
    parts = urlsplit(url)
    if parts.scheme == "http" and not is_loopback(parts.hostname or ""):
        if not insecure_http:
            raise ConfigError(
                f"{url}: plain http:// is allowed only to loopback; use https:// (the "
                "datacenter's --tls-cert/--tls-key), or --insecure-http at your own risk"
            )
        print(
            f"warning: {url} is plain HTTP to a non-loopback host (--insecure-http): "
            "anyone on the path sees and can alter the shares",
            file=sys.stderr,
        )
    return url


def ssl_context(ca: str | os.PathLike[str] | None = None) -> ssl.SSLContext:
    """A verifying client TLS context: ``ca`` as the only trust anchors, else the system's."""
    try:
        return ssl.create_default_context(cafile=os.fspath(ca) if ca is not None else None)
    except (OSError, ssl.SSLError) as exc:
        raise ConfigError(f"cannot load CA certificates {ca}: {exc}") from None
