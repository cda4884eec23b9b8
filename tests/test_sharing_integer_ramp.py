"""SR-MSSS integer sharing and SR-RSS ramp sharing: known answers, bounds, round trips.

Known answers: Lagrange coefficients at 0 for {3, 4, 5} are (10, -15, 6) and for {1, 2}
(2, -1) (hand computation, DESIGN §1); 26010 + 255·(5 + 25 + 125) = 65535 (errata 6.4.1);
the SR-RSS error amplification 2.33 / 1.13 / 0.60 for g = 1 and < 0.25 for g = 2 (errata
6.4.3).
"""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import pytest

from sharecast.sharing import (
    DEFAULT_COEFF_RANGE,
    exact_lagrange_coefficients,
    exact_vandermonde_inverse,
    integer_reconstruct,
    integer_share_bound,
    integer_split,
    ramp_default_coeff_range,
    ramp_reconstruct,
    ramp_share_bound,
    ramp_split,
)
from sharecast.sharing._lagrange import real_lagrange_coefficients_at_zero
from sharecast.sharing._ramp import (
    real_interpolating_coefficients,
    rss_a0_max,
    rss_reconstruct,
    rss_split,
)


def test_real_lagrange_known_answers() -> None:
    assert exact_lagrange_coefficients((3, 4, 5)) == (10, -15, 6)
    np.testing.assert_array_equal(real_lagrange_coefficients_at_zero((3, 4, 5)), [10, -15, 6])
    np.testing.assert_array_equal(real_lagrange_coefficients_at_zero((1, 2)), [2, -1])
    assert exact_lagrange_coefficients((1, 2, 4)) == (Fraction(8, 3), -2, Fraction(1, 3))


def test_vandermonde_inverse_is_exact() -> None:
    for xs in [(1, 2, 3, 4), (2, 3, 4, 5), (1, 3, 4, 5), (1, 2, 3, 4, 5, 6)]:
        inv = exact_vandermonde_inverse(xs)
        m = len(xs)
        for i in range(m):
            for j in range(m):
                s = sum(inv[i][t] * Fraction(xs[t]) ** j for t in range(m))
                assert s == (1 if i == j else 0)
        assert inv[0] == exact_lagrange_coefficients(xs)


def test_integer_share_bound_and_defaults() -> None:
    assert DEFAULT_COEFF_RANGE == (257, 1024)
    assert integer_share_bound(3, 5) == 255 + 30 * 1024 == 30975  # DESIGN: 255 + 30·a_max
    assert integer_share_bound(2, 4, (300, 500), secret_max=100) == 100 + 500 * 4


@pytest.mark.parametrize("k,n", [(1, 2), (2, 3), (3, 5), (4, 6)])
def test_integer_round_trip_every_subset(k: int, n: int) -> None:
    rng = np.random.default_rng(k + n)
    secret = rng.integers(0, 256, size=(9, 8), dtype=np.uint8)
    secret[0, :2] = [0, 255]
    shares = integer_split(secret, k, n)
    assert shares.shape == (n, 9, 8) and shares.dtype == np.int32
    for sub in itertools.combinations(range(n), k):
        rec = integer_reconstruct(shares[list(sub)], [s + 1 for s in sub])
        assert rec.dtype == np.float64
        np.testing.assert_array_equal(rec, secret)  # exact, even where λ are fractions


def test_integer_split_structure() -> None:
    """(2, n): share_p = S + a·p with one a in the range for all p."""
    secret = np.random.default_rng(0).integers(0, 256, size=5000)
    sh = integer_split(secret, 2, 4, coeff_range=(300, 310)).astype(np.int64)
    a = sh[0] - secret
    assert a.min() == 300 and a.max() == 310  # inclusive range, both ends hit
    for p in range(1, 5):
        np.testing.assert_array_equal(sh[p - 1], secret + a * p)
    big = integer_split(np.array([255]), 3, 5, coeff_range=(2**40, 2**40))
    assert big.dtype == np.int64 and big[4, 0] == 255 + 2**40 * 30
    with pytest.raises(ValueError):
        integer_split(np.array([-1]), 2, 3)
    with pytest.raises(ValueError):
        integer_split(np.array([1]), 2, 3, coeff_range=(5, 4))


def test_integer_float32_shares_known_amplification() -> None:
    """A float32 share error δ on x = {3, 4, 5} moves the result by ≤ (10 + 15 + 6)·δ."""
    secret = np.full(100, 200)
    sh = integer_split(secret, 3, 5)[2:].astype(np.float64)
    delta = 1e-3
    noisy = sh + np.array([delta, -delta, delta])[:, None]  # the worst-case sign pattern
    rec = integer_reconstruct(noisy, [3, 4, 5])
    np.testing.assert_allclose(rec - secret, 31 * delta, rtol=1e-6)


def test_rss_bounds() -> None:
    assert rss_a0_max(5) == 26010 and 26010 + 255 * (5 + 25 + 125) == 65535
    assert rss_a0_max(4) == 65535 - 255 * (4 + 16 + 64) == 44115
    assert ramp_default_coeff_range(1, 3, 5) == (0, 26010)
    assert ramp_share_bound(1, 3, 5, 26010) == 65535
    with pytest.raises(ValueError):
        rss_a0_max(6)  # 255·(6 + 36 + 216) > 65535
    with pytest.raises(ValueError):
        ramp_default_coeff_range(2, 3, 5)  # secret part alone exceeds 16 bits


def test_rss_worst_case_fits_16_bits() -> None:
    rgb = np.full((200, 200, 3), 255, dtype=np.uint8)
    sh = rss_split(rgb)
    assert sh.dtype == np.uint16 and sh.shape == (5, 200, 200)
    k = sh[0].astype(np.int64) - 255 * 3  # a_0 = F'(1) - R - G - B
    assert k.min() >= 0 and k.max() <= 26010
    assert k.max() > 25500 and k.min() < 500  # the whole a_0 range is used
    assert int(sh.max()) <= 65535 and (sh[4].astype(np.int64) == k + 255 * 155).all()


def test_rss_round_trip_every_4_subset() -> None:
    rgb = np.random.default_rng(4).integers(0, 256, size=(30, 20, 3), dtype=np.uint8)
    rgb[0, 0] = (0, 0, 0)
    rgb[0, 1] = (255, 255, 255)
    sh = rss_split(rgb)
    a0 = None
    for sub in itertools.combinations(range(5), 4):
        k, r, g, b = rss_reconstruct(sh[list(sub)], [s + 1 for s in sub])
        np.testing.assert_array_equal(np.stack([r, g, b], axis=-1), rgb)
        assert k.min() >= 0 and k.max() <= 26010
        if a0 is None:
            a0 = k
        np.testing.assert_array_equal(k, a0)
    sh4 = rss_split(rgb, n=4)
    k, r, g, b = rss_reconstruct(sh4, [1, 2, 3, 4])
    np.testing.assert_array_equal(np.stack([r, g, b], axis=-1), rgb)
    assert k.max() <= 44115
    with pytest.raises(ValueError):
        rss_reconstruct(sh[:3], [1, 2, 3])
    with pytest.raises(TypeError):
        rss_split(rgb.astype(np.uint16))


def test_rss_rounding_amplification_errata() -> None:
    """Errata 6.4.3: shares rounded to 0.1 (error ≤ 0.05) move R by up to 2.33 for {2,3,4,5},
    1.13 for {1,2,3,4}, 0.60 for {1,2,4,5}; g = 2 keeps every subset below 0.25."""

    def worst(xs: tuple[int, ...], row: int, delta: float) -> float:
        return float(sum(abs(c) for c in exact_vandermonde_inverse(xs)[row])) * delta

    assert worst((2, 3, 4, 5), 1, 0.05) == pytest.approx(2.3333, abs=1e-4)
    assert worst((1, 2, 3, 4), 1, 0.05) == pytest.approx(1.1333, abs=1e-4)
    assert worst((1, 2, 4, 5), 1, 0.05) == pytest.approx(0.60, abs=1e-9)
    assert (
        max(
            worst(xs, row, 0.005)
            for xs in itertools.combinations(range(1, 6), 4)
            for row in (1, 2, 3)
        )
        < 0.25
    )
    # and the reconstruction really attains it: errors ±0.05 with the signs of V^-1 row 1
    xs = (2, 3, 4, 5)
    signs = np.sign([float(c) for c in exact_vandermonde_inverse(xs)[1]])
    sh = rss_split(np.full((1, 3), 100, dtype=np.uint8).reshape(1, 3))[1:].astype(np.float64)
    _, r, _, _ = rss_reconstruct(sh + 0.05 * signs[:, None], xs)
    assert r[0] - 100 == pytest.approx(2.3333, abs=1e-4)


def test_general_ramp_round_trip() -> None:
    """(3, k+3, n) generalisation: t = 2 random coefficients, l = 3 secrets, n = 6."""
    secrets = np.random.default_rng(5).integers(0, 256, size=(3, 40), dtype=np.int64)
    sh = ramp_split(secrets, 2, 6, coeff_range=(1000, 50000))
    assert sh.shape == (6, 40)
    assert sh.max() <= ramp_share_bound(2, 3, 6, 50000)
    for sub in itertools.combinations(range(6), 5):
        rec = ramp_reconstruct(sh[list(sub)], [s + 1 for s in sub], t=2)
        np.testing.assert_array_equal(rec, secrets)
        allc = real_interpolating_coefficients(sh[list(sub)], [s + 1 for s in sub])
        assert (allc[0] >= 1000).all() and (allc[1] <= 50000).all()
    with pytest.raises(ValueError):
        ramp_split(secrets, 2, 4, coeff_range=(0, 1))  # n < t + l
    with pytest.raises(ValueError):
        ramp_split(secrets + 300, 1, 5)  # secrets above secret_max
