"""LSB-first bit packing of non-negative integers at a fixed width (1..64 bits).

Bit order (the wire format's payload convention): value ``i`` occupies bits
``[i*b, (i+1)*b)`` of the bit stream, value bit ``j`` at stream bit ``i*b + j``, and stream
bit ``s`` is bit ``s mod 8`` (LSB = 0) of byte ``s // 8``.  The stream is ``ceil(N*b/8)``
bytes; the unused high bits of the last byte are zero (the decoder refuses anything else,
so every value sequence has exactly one encoding).  At b = 8, 16, 32, 64 this is the
little-endian unsigned array of that width.

The kernels work on native 64-bit words (one store per 64 bits packed); they are compiled
at install (``sharecast.engine._numeric``, ``csrc/numeric/bits.cpp``) and release the GIL.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import numpy as np

from ..engine.numeric import _numeric, need
from ._errors import BadParameter, Truncated

if TYPE_CHECKING:
    from typing_extensions import Buffer

_LITTLE = sys.byteorder == "little"
_ALIGNED_DTYPES = {8: "<u1", 16: "<u2", 32: "<u4", 64: "<u8"}


def packed_nbytes(count: int, width: int) -> int:
    """Bytes taken by ``count`` values at ``width`` bits: ``ceil(count * width / 8)``."""
    return (count * width + 7) // 8


def _pack_kernel(vals: np.ndarray, width: int, maxval: int | np.uint64, out: np.ndarray) -> int:
    """Pack ``vals`` (uint64) into ``out`` (uint64 words, at least ⌈N·width/64⌉; every one
    written); return the first index of a value above ``maxval`` (packing stops there), or -1.

    Value i's bits go to stream bits [i·width, (i+1)·width): an accumulator of ``nacc`` bits
    takes ``v << nacc``; at 64 bits it is stored and keeps ``v >> (width − nacc)``."""
    need(vals, np.uint64, 1, "vals")
    need(out, np.uint64, 1, "out", writeable=True)
    return _numeric.pack(vals, int(width), int(maxval), out)


def _unpack_kernel(
    main: np.ndarray,
    tail: np.ndarray,
    width: int,
    count: int,
    maxval: int | np.uint64,
    out: np.ndarray,
) -> int:
    """Unpack ``count`` values from the word stream ``main ++ tail`` (uint64).

    ``main`` may be a zero-copy view of the caller's buffer, ``tail`` holds the last partial
    word, zero-padded.  Returns the first index of a value above ``maxval``, or -1.  Value
    i is ``(w[b // 64] >> b % 64 | w[b // 64 + 1] << (64 − b % 64)) & (2^width − 1)`` with
    b = i·width (the second word only when the value crosses a word boundary)."""
    need(main, np.uint64, 1, "main")
    need(tail, np.uint64, 1, "tail")
    need(out, np.uint64, 1, "out", writeable=True)
    return _numeric.unpack(main, tail, int(width), int(count), int(maxval), out)


def _check_width(width: int) -> int:
    if isinstance(width, bool) or not isinstance(width, int | np.integer):
        raise BadParameter(f"bit width must be an integer 1..64, found {width!r}")
    width = int(width)
    if not 1 <= width <= 64:
        raise BadParameter(f"bit width must be 1..64, found {width}")
    return width


def _as_u64(values: np.ndarray) -> np.ndarray:
    """Flat C-order uint64 view/copy; negative signed values wrap to huge (caught by the check)."""
    if values.dtype.kind not in "iu":
        raise BadParameter(f"values must be an integer array, found dtype {values.dtype}")
    flat = np.ascontiguousarray(values).reshape(-1)
    if flat.dtype.kind == "i":
        flat = flat.astype(np.int64, copy=False).view(np.uint64)
    return flat.astype(np.uint64, copy=False)  # no copy for native uint64 or int64


def _refuse(values: np.ndarray, index: int, width: int, maxval: int, what: str) -> BadParameter:
    found = values.reshape(-1)[index]
    bound = what or f"2^{width} - 1"
    return BadParameter(
        f"value {int(found)} at flat index {index} does not fit: expected 0 <= v <= {maxval} "
        f"({bound}, {width}-bit field)"
    )


def pack_values(
    values: np.ndarray, width: int, *, max_value: int | None = None, what: str = ""
) -> memoryview:
    """Pack integer ``values`` (any shape, C order) at ``width`` bits; see :func:`pack_bits`.

    Returns a memoryview (zero-copy for byte-aligned widths with a matching input dtype).
    ``max_value`` (default ``2^width - 1``, never above it) is the largest value accepted;
    ``what`` names that bound in the error message (e.g. ``"q - 1"``).
    """
    width = _check_width(width)
    values = np.asarray(values)
    full = (1 << width) - 1
    maxval = full if max_value is None else int(max_value)
    if not 0 <= maxval <= full:
        raise BadParameter(f"max_value must be in 0..2^{width}-1, found {maxval}")
    flat = _as_u64(values)
    if width == 64 and values.dtype.kind == "i" and flat.size:
        neg = flat > np.uint64(2**63 - 1)  # negative int64, wrapped
        if neg.any():
            raise _refuse(values, int(np.argmax(neg)), width, maxval, what)
    if width in _ALIGNED_DTYPES and maxval == full:
        dt = np.dtype(_ALIGNED_DTYPES[width])
        src = np.ascontiguousarray(values).reshape(-1)
        if src.dtype.kind == "u" and src.dtype.itemsize <= dt.itemsize:
            return src.astype(dt, copy=False).view(np.uint8).data
        over = flat > np.uint64(maxval)
        if over.any():
            raise _refuse(values, int(np.argmax(over)), width, maxval, what)
        return flat.astype(dt, copy=False).view(np.uint8).data
    nbytes = packed_nbytes(flat.size, width)
    words = np.empty((nbytes + 7) // 8, dtype=np.uint64)  # the kernel writes every word
    bad = _pack_kernel(flat, width, np.uint64(maxval), words)
    if bad >= 0:
        raise _refuse(values, bad, width, maxval, what)
    if not _LITTLE:  # pragma: no cover - big-endian hosts
        words.byteswap(inplace=True)
    return words.view(np.uint8).data[:nbytes]


def pack_bits(values: np.ndarray, width: int) -> bytes:
    """Pack non-negative integers at ``width`` bits (1..64), LSB-first, into bytes.

    Args:
        values: integer array (int64, uint64 or narrower), flattened in C order.
        width: bits per value, 1..64.

    Returns:
        ``ceil(N * width / 8)`` bytes; unused high bits of the last byte are zero.

    Raises:
        BadParameter: a value is negative or >= ``2^width`` (never silently truncated).
    """
    return bytes(pack_values(values, width))


def unpack_values(
    buf: Buffer, width: int, count: int, *, max_value: int | None = None, what: str = ""
) -> np.ndarray:
    """Unpack ``count`` values at ``width`` bits from ``buf`` (bytes-like); see :func:`unpack_bits`.

    Reads exactly the first ``ceil(count*width/8)`` bytes.  Values above ``max_value``
    and non-zero padding bits raise :class:`BadParameter`.
    """
    width = _check_width(width)
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
        raise BadParameter(f"count must be a non-negative integer, found {count!r}")
    count = int(count)
    mv = memoryview(buf).cast("B")
    nbytes = packed_nbytes(count, width)
    if len(mv) < nbytes:  # checked before any allocation
        raise Truncated(
            f"{count} values at {width} bits need {nbytes} bytes, found {len(mv)}",
            needed=nbytes,
            found=len(mv),
        )
    full = (1 << width) - 1
    maxval = full if max_value is None else int(max_value)
    raw = np.frombuffer(mv, dtype=np.uint8, count=nbytes)
    nfull = nbytes // 8
    if _LITTLE and raw.ctypes.data % 8 == 0:
        main = raw[: nfull * 8].view(np.uint64)  # zero-copy
    else:
        main = raw[: nfull * 8].copy().view(np.uint64)
        if not _LITTLE:  # pragma: no cover - big-endian hosts
            main.byteswap(inplace=True)
    tail = np.zeros(2, dtype=np.uint64)
    tail.view(np.uint8)[: nbytes - nfull * 8] = raw[nfull * 8 :]
    if not _LITTLE:  # pragma: no cover - big-endian hosts
        tail.byteswap(inplace=True)
    used = count * width
    if used % 64:
        last = used // 64
        pad = int(main[last] if last < nfull else tail[last - nfull]) >> (used % 64)
        if pad:
            raise BadParameter(
                f"padding bits after {count} values at {width} bits must be zero, found {pad:#x}"
            )
    out = np.empty(count, dtype=np.uint64)
    bad = _unpack_kernel(main, tail, width, count, np.uint64(maxval), out)
    if bad >= 0:
        bound = what or f"2^{width} - 1"
        raise BadParameter(
            f"value {int(out[bad])} at index {bad} is out of range: expected 0 <= v <= "
            f"{maxval} ({bound})"
        )
    return out


def unpack_bits(buf: Buffer, width: int, count: int) -> np.ndarray:
    """Inverse of :func:`pack_bits`: ``count`` values of ``width`` bits from ``buf``.

    Args:
        buf: bytes, bytearray, memoryview or mmap holding at least ``ceil(count*width/8)``
            bytes (further bytes are ignored).
        width: bits per value, 1..64.
        count: number of values.

    Returns:
        ``uint64`` array of shape ``(count,)``.

    Raises:
        Truncated: the buffer is too short (checked before allocating anything).
        BadParameter: the padding bits of the last byte are not zero.
    """
    return unpack_values(buf, width, count)
