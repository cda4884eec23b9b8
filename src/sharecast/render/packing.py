"""Packed share values: three values below 2^42 in two int64 words (16 bytes, not 24).

An SR-MPVR share value is an element of GF(q), uniform on [0, q); the default
q = 2560000000013 < 2^42, so a voxel's three colour shares fit 126 bits. A datacenter's
brick pool (:mod:`.bricks`) holds them packed, which is what brings its memory while
rendering from 3·8 + 1 = 25 to 2·8 + 1 = 17 bytes per held voxel (issue 12, point 4):

    w0 = c0 | (c1 mod 2^22) << 42
    w1 = ⌊c1 / 2^22⌋ | c2 << 20

so, with int64 shifts (w1 < 2^62 is never negative; the top bit of w0 may be set, which is
why ``(w0 >> 42)`` is masked to 22 bits),

    c0 = w0 & (2^42 − 1),   c1 = ((w0 >> 42) & (2^22 − 1)) | (w1 & (2^20 − 1)) << 22,
    c2 = w1 >> 20.

The ray loop reads packed pools through its own sample arithmetic
(:mod:`._fixed_packed`), which unpacks the 8 corners of each cell and then does exactly
what :mod:`._fixed` does: the share image is the same integer image (tested bit for bit).
A packed pool is a :class:`PackedShares` — an int64 array of words (rows, 2) whose type
tells :func:`sharecast.render.render_mod_q` how to read it.
"""

from __future__ import annotations

import numpy as np

#: bits per packed value: values must lie in [0, 2^BITS)
BITS = 42
#: channels per packed voxel, and int64 words they take
CHANNELS = 3
WORDS = 2
#: the masks and shifts of the layout (module doc), int64 as the engine reads them
M42 = np.int64((1 << 42) - 1)
M22 = np.int64((1 << 22) - 1)
M20 = np.int64((1 << 20) - 1)
S42 = np.int64(42)
S22 = np.int64(22)
S20 = np.int64(20)


class PackedShares(np.ndarray):
    """Packed share values: int64 words (rows, 2), three values per row (module doc).

    A view type only (``words.view(PackedShares)``); its ``dtype`` and ``nbytes`` are the
    words'. :func:`unpack` gives the (rows, 3) values back."""


def packable(q: int, channels: int) -> bool:
    """Whether values in [0, q) with ``channels`` channels can be held packed."""
    return channels == CHANNELS and 2 <= int(q) <= (1 << BITS)


def pack(values: np.ndarray) -> np.ndarray:
    """Words (…, 2) int64 of ``values`` (…, 3), every value in [0, 2^42) (else ValueError)."""
    v = np.asarray(values)
    if v.shape[-1:] != (CHANNELS,):
        raise ValueError(f"packing needs (..., 3) values, got {v.shape}")
    v = v.astype(np.int64, copy=False)
    if v.size and (int(v.min()) < 0 or int(v.max()) > int(M42)):
        raise ValueError("packed values must lie in [0, 2^42)")
    out = np.empty(v.shape[:-1] + (WORDS,), dtype=np.int64)
    c0, c1, c2 = v[..., 0], v[..., 1], v[..., 2]
    np.bitwise_or(c0, (c1 & M22) << S42, out=out[..., 0])
    np.bitwise_or(c1 >> S22, c2 << S20, out=out[..., 1])
    return out


def unpack(words: np.ndarray) -> np.ndarray:
    """Values (…, 3) int64 of packed ``words`` (…, 2)."""
    w = np.asarray(words, dtype=np.int64)
    if w.shape[-1:] != (WORDS,):
        raise ValueError(f"unpacking needs (..., 2) words, got {w.shape}")
    w0, w1 = w[..., 0], w[..., 1]
    out = np.empty(w.shape[:-1] + (CHANNELS,), dtype=np.int64)
    np.bitwise_and(w0, M42, out=out[..., 0])
    np.bitwise_or((w0 >> S42) & M22, (w1 & M20) << S22, out=out[..., 1])
    np.right_shift(w1, S20, out=out[..., 2])
    return out
