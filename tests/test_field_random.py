"""CSPRNG sampling: exact rejection logic on known bytes, then chi-square uniformity.

The chi-square threshold is the upper 1e-6 quantile of the chi-square distribution (Wilson–
Hilferty approximation), so a correct sampler fails a test with probability about 1e-6; the
same statistic is shown to reject the classic biased sampler (raw byte mod m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sharecast.field import choose_q, uniform_below, uniform_int_range, uniform_mod_q
from sharecast.field._random import sampling_plan

Z_1E6 = 4.753424  # standard normal upper 1e-6 quantile


def chi2_threshold(dof: int, z: float = Z_1E6) -> float:
    """Wilson–Hilferty: chi2_p ~ dof·(1 - 2/(9 dof) + z·sqrt(2/(9 dof)))^3."""
    h = 2.0 / (9.0 * dof)
    return dof * (1.0 - h + z * math.sqrt(h)) ** 3


def chi2(counts: np.ndarray, expected: np.ndarray) -> float:
    return float(((counts - expected) ** 2 / expected).sum())


def bin_probabilities(m: int, nbins: int) -> np.ndarray:
    """Exact P(v·nbins // m == b) for v uniform on [0, m)."""
    edges = [-(-(b * m) // nbins) for b in range(nbins + 1)]  # smallest v with v·nbins >= b·m
    return np.diff(np.array(edges, dtype=np.float64)) / m


def test_chi2_threshold_known_value() -> None:
    # printed tables: chi2 0.95 quantile, 10 dof = 18.307; 0.99 quantile, 20 dof = 37.566
    assert chi2_threshold(10, z=1.644854) == pytest.approx(18.307, abs=0.05)
    assert chi2_threshold(20, z=2.326348) == pytest.approx(37.566, abs=0.05)


def fake_source(prefix: bytes):
    def source(n: int) -> bytes:
        out = prefix[:n] + bytes(max(0, n - len(prefix)))
        source.calls.append(n)
        return out

    source.calls = []
    return source


def test_rejection_on_known_bytes() -> None:
    # m = 3: one byte per draw, accept v < 255 = 85·3, return v mod 3
    assert sampling_plan(3) == (1, 255)
    src = fake_source(bytes([0, 1, 2, 254, 255, 3, 200]))
    out = uniform_below(6, 3, random_bytes=src)
    np.testing.assert_array_equal(out, [0, 1, 2, 254 % 3, 3 % 3, 200 % 3])  # 255 rejected
    # little-endian multi-byte words: m = 1000 uses 2 bytes, limit 65000
    w, limit = sampling_plan(1000)
    assert (w, limit) == (2, 65000)
    words = [65000, 64999, 1234, 65535]
    src = fake_source(b"".join(v.to_bytes(2, "little") for v in words))
    np.testing.assert_array_equal(uniform_below(2, 1000, random_bytes=src), [999, 234])


@pytest.mark.parametrize(
    "m", [2, 3, 255, 256, 257, 1000, 2**31 - 1, 2**40, choose_q(), 2**62 - 57, 2**63]
)
def test_sampling_plan_is_exact(m: int) -> None:
    w, limit = sampling_plan(m)
    span = 1 << (8 * w)
    assert 1 <= w <= 8 and limit % m == 0 and limit <= span < limit + m
    assert limit / span > 0.5


def test_default_q_plan_wastes_little() -> None:
    w, limit = sampling_plan(choose_q())
    assert w == 6 and limit / 2**48 > 0.99


def test_shape_dtype_range() -> None:
    q = choose_q()
    a = uniform_mod_q((7, 5, 3), q)
    assert a.shape == (7, 5, 3) and a.dtype == np.int64
    assert a.min() >= 0 and a.max() < q
    assert uniform_mod_q(0, q).shape == (0,)
    np.testing.assert_array_equal(uniform_below(4, 1), 0)
    big = uniform_below(1000, 2**63)
    assert big.min() >= 0  # all of int64's non-negative range
    with pytest.raises(ValueError):
        uniform_mod_q(3, 1)
    with pytest.raises(ValueError):
        uniform_below(3, 2**63 + 1)


def test_large_q_has_high_bits() -> None:
    """Values near the top of [0, q) occur: the mask/width is not truncating the range."""
    q = choose_q()
    a = uniform_mod_q(20000, q)
    assert a.max() > q * 0.999 and a.min() < q * 0.001


@pytest.mark.parametrize("m", [7, 170, 257, choose_q(), 2**62 - 57])
def test_uniform_mod_q_chi_square(m: int) -> None:
    nbins = min(m, 64)
    n = 200_000
    a = uniform_mod_q(n, m)
    bins = (a.astype(object) * nbins // m).astype(np.int64)  # exact, no int64 overflow
    counts = np.bincount(bins, minlength=nbins)
    expected = n * bin_probabilities(m, nbins)
    assert chi2(counts, expected) < chi2_threshold(nbins - 1)


def test_chi_square_rejects_naive_modulo() -> None:
    """Raw byte mod 170 puts twice the mass on 0..85: the statistic must see it (test power)."""
    m, n = 170, 200_000
    raw = np.random.default_rng(0).integers(0, 256, size=n) % m  # test input only
    counts = np.bincount(raw * 64 // m, minlength=64)
    assert chi2(counts, n * bin_probabilities(m, 64)) > chi2_threshold(63)


def test_uniform_int_range_inclusive_chi_square() -> None:
    lo, hi = -3, 3
    n = 70_000
    a = uniform_int_range(n, lo, hi)
    assert a.min() == lo and a.max() == hi
    counts = np.bincount(a - lo, minlength=7)
    assert chi2(counts, np.full(7, n / 7)) < chi2_threshold(6)
    b = uniform_int_range((100, 10), 257, 1024)
    assert b.shape == (100, 10) and b.min() >= 257 and b.max() <= 1024
    assert (uniform_int_range(5, 9, 9) == 9).all()
    with pytest.raises(ValueError):
        uniform_int_range(5, 2, 1)
    with pytest.raises(ValueError):
        uniform_int_range(5, -(2**63), 2**63 - 1)  # 2^64 values do not fit the sampler
