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

Coefficient sources (for sharing; ``Randomness``): ``uniform(m, ids, count)`` gives a
``(count, len(ids))`` int64 array exactly uniform on [0, m), row j holding coefficient j of
the elements ``ids`` (their global numbers in the volume).  Production uses
:class:`SystemRandomness`, which ignores ``ids`` and draws from a CSPRNG:

* ``fast=True`` (the default, :func:`system_randomness`): **ChaCha20** from
  ``cryptography`` (OpenSSL) keyed with 32 bytes of ``os.urandom``, a fresh random 16-byte
  counter‖nonce block per key, and a fresh key from ``os.urandom`` every 2^32 keystream
  bytes and in every thread (a ``threading.local`` stream each); the keystream bytes feed
  the same exact rejection sampling as above.  ChaCha20 is a PRF (RFC 8439): its keystream
  is computationally indistinguishable from uniform bytes, which is what
  ``os.urandom``'s own ChaCha20 gives, without a system call per block.
* ``fast=False``: ``os.urandom`` itself.

:class:`SeededRandomness` is a **test hook only** (deterministic, not secret: a
SplitMix64-style hash of (seed, id, j, attempt) fed to the same rejection rule): the value
of coefficient j of element ``id`` depends on nothing else, so a volume shared brick by
brick and the same volume shared whole get the same coefficients.  Production code never
constructs it.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from ..engine.numeric import _numeric, need

__all__ = [
    "uniform_mod_q",
    "uniform_below",
    "uniform_int_range",
    "sampling_plan",
    "Randomness",
    "SystemRandomness",
    "SeededRandomness",
    "ChaCha20Stream",
    "system_randomness",
]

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


def _accept(
    buf: np.ndarray,
    w: int,
    limit_m1: int | np.uint64,
    m: int | np.uint64,
    out: np.ndarray,
    pos: int,
) -> int:
    """Assemble w-byte little-endian words v from buf (uint8, ⌊len/w⌋ whole words) and store
    v % m into out[pos], out[pos + 1], … for each v <= limit_m1, until out (int64) is full;
    returns the new pos (compiled: ``csrc/numeric/field.cpp``, GIL released)."""
    need(buf, np.uint8, 1, "buf")
    need(out, np.int64, 1, "out", writeable=True)
    return _numeric.accept(buf, int(w), int(limit_m1), int(m), out, int(pos))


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


class ChaCha20Stream:
    """A ChaCha20 keystream keyed from ``os.urandom(32)`` (rekeyed every 2^32 bytes):
    ``read(n)`` returns the next ``n`` bytes (module docstring)."""

    REKEY_BYTES = 1 << 32

    def __init__(self) -> None:
        self._enc: Any = None
        self._used = self.REKEY_BYTES

    def _rekey(self) -> None:
        from cryptography.hazmat.primitives.ciphers import Cipher, algorithms

        key, nonce = os.urandom(32), os.urandom(16)
        self._enc = Cipher(algorithms.ChaCha20(key, nonce), mode=None).encryptor()
        self._used = 0

    def read(self, n: int) -> bytes:
        if self._enc is None or self._used + n > self.REKEY_BYTES:
            self._rekey()
        assert self._enc is not None
        self._used += n
        out: bytes = self._enc.update(bytes(n))  # keystream XOR zeros = keystream
        return out


class Randomness(Protocol):
    """Where the random coefficients of a sharing come from (module docstring)."""

    def uniform(self, m: int, ids: np.ndarray, count: int) -> np.ndarray:
        """int64 ``(count, len(ids))``, exactly uniform on [0, m); row j = coefficient j."""
        ...


class SystemRandomness:
    """The production source: a CSPRNG, ``ids`` ignored (``fast``: ChaCha20 keyed from
    ``os.urandom``; else ``os.urandom`` itself)."""

    def __init__(self, *, fast: bool = True) -> None:
        self.fast = fast
        self._local = threading.local()

    def random_bytes(self, n: int) -> bytes:
        """``n`` CSPRNG bytes (one ChaCha20 stream per thread)."""
        if not self.fast:
            return os.urandom(n)
        st = getattr(self._local, "stream", None)
        if st is None:
            st = self._local.stream = ChaCha20Stream()
        return st.read(n)

    def uniform(self, m: int, ids: np.ndarray, count: int) -> np.ndarray:
        return uniform_below((count, len(ids)), m, random_bytes=self.random_bytes)


_SYSTEM = SystemRandomness()


def system_randomness() -> SystemRandomness:
    """The process's production source (ChaCha20 keyed from ``os.urandom``)."""
    return _SYSTEM


_M64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def _mix64(z: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser (uint64, wrapping)."""
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        out: np.ndarray = z ^ (z >> np.uint64(31))
        return out


class SeededRandomness:
    """TEST HOOK ONLY — deterministic coefficients keyed by (seed, element id, j): not
    secret, never used by production code (module docstring)."""

    def __init__(self, seed: int) -> None:
        self.seed = np.uint64(int(seed) & 0xFFFFFFFFFFFFFFFF)

    def uniform(self, m: int, ids: np.ndarray, count: int) -> np.ndarray:
        m = int(m)
        if not 1 <= m <= 2**63:
            raise ValueError(f"modulus must satisfy 1 <= m <= 2^63, got {m}")
        ids64 = np.asarray(ids, dtype=np.int64).astype(np.uint64)
        out = np.empty((count, ids64.size), dtype=np.int64)
        limit = np.uint64(((1 << 64) // m) * m - 1)
        with np.errstate(over="ignore"):
            for j in range(count):
                base = _mix64(ids64 * np.uint64(0x9E3779B97F4A7C15) + self.seed)
                base = _mix64(base ^ np.uint64(j * 0xD1B54A32D192ED03 + 1))
                row = np.empty(ids64.size, dtype=np.uint64)
                todo = np.arange(ids64.size)
                attempt = 0
                while todo.size:
                    v = _mix64(base[todo] + np.uint64(attempt) * np.uint64(0x632BE59BD9B4E019))
                    ok = v <= limit
                    row[todo[ok]] = v[ok] % np.uint64(m)
                    todo = todo[~ok]
                    attempt += 1
                out[j] = row.astype(np.int64)
        return out
