"""Exactly uniform random integers from the operating system's CSPRNG (``os.urandom``).

Method (rejection sampling, never a bare ``% m`` of a raw word):
draw w-byte little-endian words v, uniform on [0, 2^(8w)); let M = floor(2^(8w) / m);
accept v iff v < M·m and return v mod m.  Given acceptance v is uniform on [0, M·m), and each
residue in [0, m) has exactly M preimages, so the result is exactly uniform on [0, m).
w is the width (from ceil(bitlen(m-1)/8) to 8 bytes) that minimises the expected bytes per
accepted value w / (M·m / 2^(8w)); e.g. m ~ 2.56e12 (42 bits): w = 6, acceptance 0.991.

Throughput is that of ``os.urandom`` (getrandom, ChaCha20 on Linux): 165–250 MB/s on the
2-core development machine, i.e. 27–36 M values/s of 42-bit values (100 M values, the
coefficients of a (3, n) sharing of a 256^3 RGB volume, in 2.8–3.7 s).
numpy's generators are never used here: they are not cryptographic.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

import numba
import numpy as np

__all__ = ["uniform_mod_q", "uniform_below", "uniform_int_range", "sampling_plan"]

_BLOCK_VALUES = 1 << 22  # values drawn per os.urandom call (~24 MB for 6-byte words)


def sampling_plan(m: int) -> tuple[int, int]:
    """(w, limit) for modulus m >= 2: bytes per draw and the acceptance limit M·m (exclusive)."""
    bits = (m - 1).bit_length()
    best: tuple[float, int, int] | None = None
    for w in range(max(1, math.ceil(bits / 8)), 9):
        span = 1 << (8 * w)
        limit = (span // m) * m
        cost = w * span / limit
        if best is None or cost < best[0] - 1e-12:
            best = (cost, w, limit)
    assert best is not None
    return best[1], best[2]


@numba.njit(cache=True)
def _accept(
    buf: np.ndarray, w: int, limit_m1: np.uint64, m: np.uint64, out: np.ndarray, pos: int
) -> int:
    """Assemble w-byte little-endian words from buf; store v % m for v <= limit_m1."""
    nwords = buf.size // w
    um = np.uint64(m)
    n = out.size
    for i in range(nwords):
        if pos >= n:
            break
        v = np.uint64(0)
        base = i * w
        for j in range(w - 1, -1, -1):
            v = (v << np.uint64(8)) | np.uint64(buf[base + j])
        if v <= limit_m1:
            out[pos] = np.int64(v % um)
            pos += 1
    return pos


def _shape_tuple(shape: int | tuple[int, ...]) -> tuple[int, ...]:
    if isinstance(shape, (int, np.integer)):
        shape = (int(shape),)
    shp = tuple(int(s) for s in shape)
    if any(s < 0 for s in shp):
        raise ValueError(f"shape must be non-negative, got {shape}")
    return shp


def uniform_below(
    shape: int | tuple[int, ...], m: int, *, random_bytes: Callable[[int], bytes] = os.urandom
) -> np.ndarray:
    """int64 array of the given shape, exactly uniform on [0, m), 1 <= m <= 2^63.

    ``random_bytes`` must be a CSPRNG (default ``os.urandom``); it is a parameter only so
    that tests can feed known bytes and check the rejection logic.
    """
    m = int(m)
    if not 1 <= m <= 2**63:
        raise ValueError(f"modulus must satisfy 1 <= m <= 2^63, got {m}")
    shp = _shape_tuple(shape)
    out = np.empty(shp, dtype=np.int64)
    flat = out.reshape(-1)
    if m == 1:
        flat[:] = 0
        return out
    w, limit = sampling_plan(m)
    accept_rate = limit / float(1 << (8 * w))
    pos = 0
    n = flat.size
    while pos < n:
        want = min(n - pos, _BLOCK_VALUES)
        draws = int(want / accept_rate * 1.01) + 16
        buf = np.frombuffer(random_bytes(draws * w), dtype=np.uint8)
        pos = _accept(buf, w, np.uint64(limit - 1), np.uint64(m), flat, pos)
    return out


def uniform_mod_q(
    shape: int | tuple[int, ...], q: int, *, random_bytes: Callable[[int], bytes] = os.urandom
) -> np.ndarray:
    """int64 array exactly uniform on [0, q) (random Shamir coefficients, eq. 6)."""
    q = int(q)
    if q < 2:
        raise ValueError(f"q must be >= 2, got {q}")
    return uniform_below(shape, q, random_bytes=random_bytes)


def uniform_int_range(
    shape: int | tuple[int, ...],
    lo: int,
    hi: int,
    *,
    random_bytes: Callable[[int], bytes] = os.urandom,
) -> np.ndarray:
    """int64 array exactly uniform on the inclusive range [lo, hi] (same rejection method)."""
    lo = int(lo)
    hi = int(hi)
    if hi < lo:
        raise ValueError(f"empty range [{lo}, {hi}]")
    if lo < -(2**63) or hi > 2**63 - 1:
        raise ValueError(f"range [{lo}, {hi}] does not fit int64")
    span = hi - lo + 1
    if span > 2**63:
        raise ValueError(f"range [{lo}, {hi}] is wider than 2^63 values")
    r = uniform_below(shape, span, random_bytes=random_bytes)
    if lo != 0:
        r += np.int64(lo)  # r < span, so lo + r <= hi fits int64
    return r
