"""Shamir over GF(q): the paper's Appendix A first, then round trips, homomorphism, secrecy.

Appendix A numbers come from the paper's Tables 3–6 and its composite share colours, with
the errata of DESIGN §1 (q = 2 560 000 000 013 instead of the composite 257000000011;
Table 6's G(0,0,0) = 552).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sharecast.sharing._shamir as shamir_mod
from sharecast.field import choose_q
from sharecast.sharing import lagrange_coefficients_at_zero, shamir_reconstruct, shamir_split
from sharecast.sharing._lagrange import lagrange_coefficients_at
from sharecast.sharing._shamir import shamir_evaluate

Q = 2_560_000_000_013

# Table 3 colours and Tables 4/5/6 (shares 1, 2, 3 of F(x) = C + 100x), rows of the tables
TABLE3 = [(120, 252, 3), (5, 45, 9), (37, 44, 211), (46, 245, 100), (150, 50, 50)]
TABLE4 = [(220, 352, 103), (105, 145, 109), (137, 144, 311), (146, 345, 200), (250, 150, 150)]
TABLE5 = [(320, 452, 203), (205, 245, 209), (237, 244, 411), (246, 445, 300), (350, 250, 250)]
TABLE6 = [(420, 552, 303), (305, 345, 309), (337, 344, 511), (346, 545, 400), (450, 350, 350)]


def test_appendix_a_share_tables() -> None:
    c = np.array(TABLE3, dtype=np.int64)
    coeffs = np.stack([c, np.full_like(c, 100)])  # F(x) = C + 100 x
    shares = shamir_evaluate(coeffs, [1, 2, 3], Q)
    np.testing.assert_array_equal(shares[0], TABLE4)
    np.testing.assert_array_equal(shares[1], TABLE5)
    np.testing.assert_array_equal(shares[2], TABLE6)  # with the erratum G(0,0,0) = 552
    for sub in itertools.combinations(range(3), 2):
        rec = shamir_reconstruct(shares[list(sub)], [s + 1 for s in sub], Q)
        np.testing.assert_array_equal(rec, TABLE3)


def test_appendix_a_composite_colours() -> None:
    """(R'_p, G'_p, B'_p) printed in Appendix A; any two give (43, 34, 68) after /10^10."""
    comp = np.array(
        [
            [1019175750000, 930830750000, 1268224500000],
            [1603375750000, 1515030750000, 1852424500000],
            [2187575750000, 2099230750000, 2436624500000],
        ],
        dtype=np.int64,
    )
    for sub in itertools.combinations(range(3), 2):
        rec = shamir_reconstruct(comp[list(sub)], [s + 1 for s in sub], Q)
        np.testing.assert_array_equal(rec // 10**10, [43, 34, 68])
    # hand: 2·R'_1 - R'_2 = 434975750000
    assert shamir_reconstruct(comp[:2, :1], [1, 2], Q)[0] == 434975750000


def test_lagrange_known_answers() -> None:
    assert lagrange_coefficients_at_zero((1, 2), Q) == (2, Q - 1)  # (2, -1)
    assert lagrange_coefficients_at_zero((3, 4, 5), Q) == (10, Q - 15, 6)
    assert lagrange_coefficients_at_zero((1, 2, 3), 7) == (3, 4, 1)  # (3, -3, 1) mod 7
    # predicting F(4) from x = 1, 2, 3: (1, -3, 3)
    assert lagrange_coefficients_at((1, 2, 3), 4, Q) == (1, Q - 3, 3)
    with pytest.raises(ValueError):
        lagrange_coefficients_at_zero((1, 1), Q)
    with pytest.raises(ValueError):
        lagrange_coefficients_at_zero((1, 8), 7)  # 8 = 1 mod 7
    with pytest.raises(ValueError):
        lagrange_coefficients_at_zero((1, 2), 15)  # not prime


@pytest.mark.parametrize("q", [257, Q, 2**62 - 57])
@pytest.mark.parametrize("k,n", [(1, 1), (1, 3), (2, 3), (3, 5), (4, 5), (5, 5), (3, 7)])
def test_round_trip_every_k_subset(q: int, k: int, n: int) -> None:
    rng = np.random.default_rng(k * 10 + n)
    secret = rng.integers(0, min(q, 2**62), size=(6, 7), dtype=np.int64)
    secret[0, :3] = [0, 1, q - 1]
    shares = shamir_split(secret, k, n, q)
    assert shares.shape == (n, 6, 7) and shares.dtype == np.int64
    assert shares.min() >= 0 and shares.max() < q
    for sub in itertools.combinations(range(n), k):
        rec = shamir_reconstruct(shares[list(sub)], [s + 1 for s in sub], q)
        np.testing.assert_array_equal(rec, secret)
    if k < n:  # more than k consistent shares interpolate the same secret
        np.testing.assert_array_equal(shamir_reconstruct(shares, range(1, n + 1), q), secret)


@settings(max_examples=40, deadline=None)
@given(
    k=st.integers(1, 5),
    extra=st.integers(0, 3),
    data=st.data(),
    q=st.sampled_from([257, 65537, Q, 2**61 - 1]),
)
def test_round_trip_property(k: int, extra: int, data: st.DataObject, q: int) -> None:
    n = k + extra
    secret = np.array(
        data.draw(st.lists(st.integers(0, q - 1), min_size=1, max_size=20)), dtype=np.int64
    )
    shares = shamir_split(secret, k, n, q)
    sub = data.draw(st.lists(st.integers(0, n - 1), min_size=k, max_size=k, unique=True))
    rec = shamir_reconstruct(shares[sub], [s + 1 for s in sub], q)
    np.testing.assert_array_equal(rec, secret)


def test_split_matches_explicit_polynomial_evaluation() -> None:
    """Shares are a degree-(k-1) polynomial with the secret as constant term: a 4th share
    predicted from shares 1..3 by Lagrange (Python ints) equals the returned share 4."""
    secret = np.arange(20, dtype=np.int64) * 13
    sh = shamir_split(secret, 3, 5, Q)
    lam = lagrange_coefficients_at((1, 2, 3), 4, Q)
    for j in range(20):
        pred = sum(int(c) * int(sh[i, j]) for i, c in enumerate(lam)) % Q
        assert pred == sh[3, j]


def test_multiple_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(shamir_mod, "_BLOCK", 1000)
    secret = np.random.default_rng(1).integers(0, 256, size=(7, 11, 37), dtype=np.int64)
    shares = shamir_split(secret, 3, 5, Q)
    np.testing.assert_array_equal(shamir_reconstruct(shares[[4, 0, 2]], [5, 1, 3], Q), secret)
    # the blocks draw fresh coefficients: no two blocks share a polynomial
    poly_a1 = (shares[1] - shares[0]).reshape(-1)[:2000]
    assert len(np.unique(poly_a1)) > 1990


def test_homomorphism() -> None:
    """Σ w_i·share(S_i) reconstructs Σ w_i·S_i mod q (section 4.2.2), also with weights ≥ q."""
    rng = np.random.default_rng(2)
    secrets = rng.integers(0, 256, size=(4, 50), dtype=np.int64)
    weights = [3, 10**4, Q - 1, 2**40]
    shares = [shamir_split(s, 3, 5, Q) for s in secrets]
    comb = np.zeros_like(shares[0])
    for w, sh in zip(weights, shares, strict=True):
        comb = ((comb.astype(object) + w * sh.astype(object)) % Q).astype(np.int64)
    expect = sum(w * secrets[i].astype(object) for i, w in enumerate(weights)) % Q
    rec = shamir_reconstruct(comb[[1, 3, 4]], [2, 4, 5], Q)
    np.testing.assert_array_equal(rec, expect.astype(np.int64))


def test_k_minus_1_shares_are_uniform_whatever_the_secret() -> None:
    """Perfect secrecy smoke test: shares 1 and 2 of (3, 5) for the constant secrets 0 and 255
    are jointly uniform over an 8×8 grid of bins (chi-square, ~1e-6 false alarm)."""
    q = 65537
    for value in (0, 255):
        sh = shamir_split(np.full(64_000, value, dtype=np.int64), 3, 5, q)
        bins = (sh[0] * 8 // q) * 8 + sh[1] * 8 // q
        counts = np.bincount(bins, minlength=64)
        p1 = np.diff([-(-(b * q) // 8) for b in range(9)]) / q
        expected = 64_000 * np.outer(p1, p1).reshape(-1)
        assert ((counts - expected) ** 2 / expected).sum() < 131.8  # chi2(63) upper 1e-6


def test_validation() -> None:
    s = np.array([1, 2, 3])
    with pytest.raises(ValueError):
        shamir_split(s, 4, 3, Q)
    with pytest.raises(ValueError):
        shamir_split(s, 0, 3, Q)
    with pytest.raises(ValueError):
        shamir_split(np.array([Q]), 2, 3, Q)
    with pytest.raises(ValueError):
        shamir_split(np.array([-1]), 2, 3, Q)
    with pytest.raises(ValueError):
        shamir_split(s, 2, 3, 2**32)  # not prime
    with pytest.raises(ValueError):
        shamir_split(s, 2, 7, 7)  # n >= q
    with pytest.raises(TypeError):
        shamir_split(np.array([1.0]), 2, 3, Q)
    sh = shamir_split(s, 2, 3, Q)
    with pytest.raises(ValueError):
        shamir_reconstruct(sh[:2], [1, 2, 3], Q)
    bad = sh[:2].copy()
    bad[0, 0] = Q
    with pytest.raises(ValueError, match="outside"):
        shamir_reconstruct(bad, [1, 2], Q)


def test_default_q_and_uint8_colours() -> None:
    rgb = np.random.default_rng(3).integers(0, 256, size=(4, 5, 6, 3), dtype=np.uint8)
    q = choose_q()
    sh = shamir_split(rgb, 3, 5, q)
    assert sh.shape == (5, 4, 5, 6, 3)
    np.testing.assert_array_equal(shamir_reconstruct(sh[2:], [3, 4, 5], q), rgb)
