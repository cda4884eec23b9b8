"""The header's typed key/value parameter block (a tiny TLV encoding) and identifier rules.

Each entry, little-endian, back to back::

    key_len u8 (1..32) | key (ASCII, [a-z][a-z0-9_]*) | type u8 | value_len u16 | value

Types: 1 UINT (u64), 2 INT (i64), 3 FLOAT (f64, finite), 4 STR (printable ASCII, <= 255 bytes),
5 BYTES (<= 255 bytes), 6 FLOATS (f64 array, finite, <= 31 values).  The encoder writes keys in
sorted order; the decoder accepts any order but refuses duplicates, unknown types, wrong lengths
and anything past the declared block length.  No JSON, no pickle: nothing in the block can
make the decoder run code or allocate more than the block's own (bounded) size.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Mapping

import numpy as np

from ._errors import BadParameter

ParamValue = int | float | str | bytes | tuple[float, ...]

UINT, INT, FLOAT, STR, BYTES, FLOATS = 1, 2, 3, 4, 5, 6
_TYPE_NAMES = {
    UINT: "uint",
    INT: "int",
    FLOAT: "float",
    STR: "str",
    BYTES: "bytes",
    FLOATS: "floats",
}
_KEY_RE = re.compile(r"[a-z][a-z0-9_]{0,31}")
_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
MAX_VALUE_LEN = 255


def check_id(value: object, what: str) -> str:
    """Validate a volume or view id: 1..64 bytes of ``[A-Za-z0-9._-]``, first one alphanumeric.

    The first-character rule keeps ids usable as file names (no ``.``/``..``, no hidden files,
    no leading ``-`` read as an option).
    """
    if not isinstance(value, str) or not _ID_RE.fullmatch(value):
        raise BadParameter(
            f"{what} must be 1..64 characters of [A-Za-z0-9._-] starting with a letter or "
            f"digit, found {value!r}"
        )
    return value


def _pack_value(key: str, value: object) -> tuple[int, bytes]:
    if isinstance(value, np.integer):
        value = int(value)
    elif isinstance(value, np.floating):
        value = float(value)
    if isinstance(value, bool):
        raise BadParameter(f"parameter {key!r}: booleans are not a wire type, use 0/1")
    if isinstance(value, int):
        if 0 <= value < 2**64:
            return UINT, struct.pack("<Q", value)
        if -(2**63) <= value < 0:
            return INT, struct.pack("<q", value)
        raise BadParameter(f"parameter {key!r}: integer {value} does not fit 64 bits")
    if isinstance(value, float):
        if not math.isfinite(value):
            raise BadParameter(f"parameter {key!r}: float must be finite, found {value}")
        return FLOAT, struct.pack("<d", value)
    if isinstance(value, str):
        if not value.isascii() or not value.isprintable() or len(value) > MAX_VALUE_LEN:
            raise BadParameter(
                f"parameter {key!r}: strings must be printable ASCII of <= 255 bytes, "
                f"found {value!r}"
            )
        return STR, value.encode("ascii")
    if isinstance(value, bytes | bytearray):
        if len(value) > MAX_VALUE_LEN:
            raise BadParameter(f"parameter {key!r}: at most 255 bytes, found {len(value)}")
        return BYTES, bytes(value)
    if isinstance(value, tuple | list):
        vals = tuple(float(v) for v in value)
        if len(vals) > MAX_VALUE_LEN // 8 or not all(math.isfinite(v) for v in vals):
            raise BadParameter(
                f"parameter {key!r}: float arrays must hold <= 31 finite values, found {value!r}"
            )
        return FLOATS, struct.pack(f"<{len(vals)}d", *vals)
    raise BadParameter(
        f"parameter {key!r}: unsupported type {type(value).__name__} "
        "(int, float, str, bytes or a tuple of floats)"
    )


def normalise(params: Mapping[str, object] | None) -> dict[str, ParamValue]:
    """The values as the decoder will see them (numpy scalars to ``int``/``float``, lists
    to tuples of floats); refuses names and values the block cannot carry."""
    return decode_params(encode_params(params or {}))


def encode_params(params: Mapping[str, object]) -> bytes:
    """Encode ``params`` as TLV entries in sorted key order."""
    out = bytearray()
    for key in sorted(params):
        if not isinstance(key, str) or not _KEY_RE.fullmatch(key):
            raise BadParameter(f"parameter name must match [a-z][a-z0-9_]{{0,31}}, found {key!r}")
        typ, raw = _pack_value(key, params[key])
        out += bytes([len(key)]) + key.encode("ascii") + struct.pack("<BH", typ, len(raw)) + raw
    return bytes(out)


def _unpack_value(key: str, typ: int, raw: bytes) -> ParamValue:
    n = len(raw)
    if typ in (UINT, INT, FLOAT) and n != 8:
        raise BadParameter(f"parameter {key!r}: {_TYPE_NAMES[typ]} needs 8 bytes, found {n}")
    if typ == UINT:
        return int(struct.unpack("<Q", raw)[0])
    if typ == INT:
        return int(struct.unpack("<q", raw)[0])
    if typ == FLOAT:
        val = float(struct.unpack("<d", raw)[0])
        if not math.isfinite(val):
            raise BadParameter(f"parameter {key!r}: float must be finite, found {val}")
        return val
    if typ == STR:
        if not raw.isascii() or not raw.decode("ascii").isprintable():
            raise BadParameter(f"parameter {key!r}: string is not printable ASCII: {raw!r}")
        return raw.decode("ascii")
    if typ == BYTES:
        return raw
    if typ == FLOATS:
        if n % 8:
            raise BadParameter(f"parameter {key!r}: float array length {n} is not a multiple of 8")
        vals = tuple(float(v) for v in struct.unpack(f"<{n // 8}d", raw))
        if not all(math.isfinite(v) for v in vals):
            raise BadParameter(f"parameter {key!r}: float array must be finite, found {vals}")
        return vals
    raise BadParameter(f"parameter {key!r}: unknown value type {typ} (expected 1..6)")


def decode_params(block: bytes) -> dict[str, ParamValue]:
    """Decode a TLV block produced by :func:`encode_params` (strictly bounded by its length)."""
    out: dict[str, ParamValue] = {}
    pos, end = 0, len(block)
    while pos < end:
        klen = block[pos]
        if not 1 <= klen <= 32 or pos + 1 + klen + 3 > end:
            raise BadParameter(f"parameter entry at byte {pos}: bad key length {klen} or overrun")
        key_raw = block[pos + 1 : pos + 1 + klen]
        key = key_raw.decode("ascii", errors="replace")
        if not _KEY_RE.fullmatch(key):
            raise BadParameter(f"parameter entry at byte {pos}: invalid name {key_raw!r}")
        if key in out:
            raise BadParameter(f"parameter {key!r} appears twice")
        typ, vlen = struct.unpack_from("<BH", block, pos + 1 + klen)
        vstart = pos + 1 + klen + 3
        if vlen > MAX_VALUE_LEN or vstart + vlen > end:
            raise BadParameter(
                f"parameter {key!r}: value length {vlen} overruns the block ({end - vstart} left)"
            )
        out[key] = _unpack_value(key, typ, bytes(block[vstart : vstart + vlen]))
        pos = vstart + vlen
    return out


def need(params: Mapping[str, ParamValue], key: str, typ: type, context: str) -> ParamValue:
    """Return ``params[key]`` checked to be of Python type ``typ``, or raise BadParameter."""
    if key not in params:
        raise BadParameter(f"{context} needs parameter {key!r}; found only {sorted(params)}")
    val = params[key]
    if isinstance(val, bool) or not isinstance(val, typ):
        raise BadParameter(
            f"{context}: parameter {key!r} must be {typ.__name__}, found {type(val).__name__}"
        )
    return val
