"""What the container needs to know about a scheme, and the registry schemes join.

The wire format is a container: it lays out share values at a bit width, an opacity and a
parameter block, and checks sizes and checksums.  Which channels, widths, bounds and
public parameters are valid belongs to the scheme, so each scheme registers a
:class:`SchemeFormat` (``sharecast.schemes`` registers its schemes when imported) and the
header asks it for the :class:`ValueLayout` its parameters imply.  The scheme validates
its parameters once, in its own parameter class; the wire compares the header's fields
with the layout it answers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

from ._errors import BadParameter
from ._params import ParamValue


class Kind(StrEnum):
    VOLUME = "volume"
    IMAGE = "image"


class ValueEncoding(StrEnum):
    UINT = "uint"
    FLOAT = "float"


@dataclass(frozen=True)
class ValueLayout:
    """How one scheme's share values of one kind are laid out for given parameters.

    channels: values per grid point; encoding: packed unsigned integers or IEEE floats;
    bit_width: the width the parameters fix (floats: 32 or 64), or ``None`` when the
    encoder may choose one (default ``bitlen(max_value)``); max_value: the largest valid
    integer value (``None``: the width's ``2^b − 1``); what: that bound's name in messages;
    parsed: what the scheme built from the parameters (its parameter object, opaque to the
    wire), so a caller need not validate them a second time.
    """

    channels: int
    encoding: ValueEncoding
    bit_width: int | None = None
    max_value: int | None = None
    what: str = ""
    parsed: object = field(default=None, compare=False, repr=False)

    def width(self, requested: int | None) -> int | None:
        """The bit width to write: the fixed one, the requested one, or bitlen(max_value)."""
        if requested is not None:
            return requested
        if self.bit_width is not None:
            return self.bit_width
        return None if self.max_value is None else max(1, self.max_value.bit_length())


class SchemeFormat(Protocol):
    """A scheme as the wire sees it (implemented by ``sharecast.schemes.Scheme``)."""

    @property
    def name(self) -> str:
        """Short name written in messages and used by callers, e.g. ``"mpvr"``."""
        ...

    @property
    def wire_code(self) -> int:
        """The header's scheme byte, 1..255, unique among the registered schemes."""
        ...

    def wire_layout(
        self, kind: Kind, k: int, n: int, params: Mapping[str, ParamValue]
    ) -> ValueLayout:
        """The layout these public parameters imply; raises :class:`BadParameter`."""
        ...


_BY_NAME: dict[str, SchemeFormat] = {}
_BY_CODE: dict[int, SchemeFormat] = {}


def register_format(fmt: SchemeFormat) -> SchemeFormat:
    """Make ``fmt`` known to the encoder and decoder (name and code must be new)."""
    name, code = fmt.name, fmt.wire_code
    old = _BY_NAME.get(name)
    if old is fmt:
        return fmt
    if old is not None or code in _BY_CODE or not 1 <= code <= 255:
        raise ValueError(f"scheme {name!r} / wire code {code} is taken or outside 1..255")
    _BY_NAME[name] = fmt
    _BY_CODE[code] = fmt
    return fmt


def unregister_format(name: str) -> None:
    """Forget a scheme (tests that register one of their own)."""
    fmt = _BY_NAME.pop(name, None)
    if fmt is not None:
        _BY_CODE.pop(fmt.wire_code, None)


def format_named(name: object) -> SchemeFormat:
    """The registered scheme called ``name``, else :class:`BadParameter`."""
    fmt = _BY_NAME.get(name) if isinstance(name, str) else None
    if fmt is None:
        raise BadParameter(f"scheme must be one of {sorted(_BY_NAME)}, found {name!r}")
    return fmt


def format_coded(code: int) -> SchemeFormat:
    """The registered scheme with header code ``code``, else :class:`BadParameter`."""
    fmt = _BY_CODE.get(code)
    if fmt is None:
        valid = ", ".join(f"{c}={f.name}" for c, f in sorted(_BY_CODE.items()))
        raise BadParameter(f"unknown scheme code {code} (expected {valid})")
    return fmt
