"""The wire format's one exception tree.

Every error the decoder can raise on untrusted bytes is a :class:`WireFormatError`
(itself a :class:`ValueError`), so a server can map the whole family to a 4xx answer::

    WireFormatError(SharecastError, ValueError)
    ├── BadMagic            the buffer does not start with b"SHCAST"
    ├── UnsupportedVersion  a format version this code does not read
    ├── Truncated           fewer bytes than the header says (``needed`` tells how many)
    ├── ChecksumMismatch    header CRC32 or BLAKE2b-128 digest does not match (IntegrityError)
    └── BadParameter        a field, parameter or value that is out of range or inconsistent
        └── TooLarge        a declared size above the caller's limit

Encoders raise :class:`BadParameter` for values that do not fit the declared bit width
(nothing is ever silently truncated) and for invalid identifiers or parameters.
"""

from __future__ import annotations

from ..errors import IntegrityError, SharecastError


class WireFormatError(SharecastError, ValueError):
    """Base class of every wire-format error."""


class BadMagic(WireFormatError):
    """The buffer does not start with the format's magic bytes."""


class UnsupportedVersion(WireFormatError):
    """The header names a format version this code cannot read."""


class Truncated(WireFormatError):
    """The buffer ends before the header or payload does.

    Attributes:
        needed: total number of bytes required (header, or whole file), when known.
        found: number of bytes available.
    """

    def __init__(self, message: str, *, needed: int | None = None, found: int | None = None):
        super().__init__(message)
        self.needed = needed
        self.found = found


class ChecksumMismatch(WireFormatError, IntegrityError):
    """The header CRC32 or the BLAKE2b-128 digest over header + payload does not match."""


class BadParameter(WireFormatError):
    """A header field, public parameter or share value is invalid or inconsistent."""


class TooLarge(BadParameter):
    """The declared total size exceeds the limit the caller set."""
