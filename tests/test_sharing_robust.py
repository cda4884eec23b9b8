"""Robust decoding of GF(q) Shamir shares (Reed–Solomon view) and real-valued residual checks.

The compiled decoder is checked against a slow pure-Python brute force (every k-subset, Python
ints) on random error patterns, then on the scenarios of DESIGN §1 (Integrity).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sharecast.sharing import (
    integer_split,
    real_consistency_check,
    shamir_robust_decode,
    shamir_split,
)
from sharecast.sharing._lagrange import lagrange_coefficients_at
from sharecast.sharing._ramp import rss_split

Q = 2_560_000_000_013
XS5 = (1, 2, 3, 4, 5)


def slow_decode(col: list[int], xs: tuple[int, ...], k: int, q: int):
    """Reference: the unique polynomial agreeing with >= m - e shares, by brute force."""
    m = len(xs)
    e = (m - k) // 2
    for sub in itertools.combinations(range(m), k):
        sx = tuple(xs[i] for i in sub)
        preds = [
            sum(c * col[i] for c, i in zip(lagrange_coefficients_at(sx, x, q), sub, strict=True))
            % q
            for x in xs
        ]
        wrong = [preds[i] != col[i] for i in range(m)]
        if sum(wrong) <= e:
            val = (
                sum(
                    c * col[i] for c, i in zip(lagrange_coefficients_at(sx, 0, q), sub, strict=True)
                )
                % q
            )
            return val, wrong, False
    return None, [False] * m, True


@pytest.mark.parametrize("k,m", [(3, 5), (2, 5), (3, 7), (3, 4), (1, 3)])
def test_matches_slow_reference(k: int, m: int) -> None:
    rng = np.random.default_rng(k * 100 + m)
    xs = tuple(range(1, m + 1))
    n_vals = 5000  # several of the decoder's blocks
    secret = rng.integers(0, Q, size=n_vals, dtype=np.int64)
    sh = shamir_split(secret, k, m, Q)
    n_err = rng.integers(0, m - k + 2, size=n_vals)  # 0 .. m-k+1 wrong shares per value
    for j in range(n_vals):
        rows = rng.choice(m, size=min(n_err[j], m), replace=False)
        sh[rows, j] = (sh[rows, j] + rng.integers(1, Q, size=len(rows))) % Q
    res = shamir_robust_decode(sh, xs, k, Q)
    for j in range(0, n_vals, 7):
        val, wrong, unc = slow_decode([int(v) for v in sh[:, j]], xs, k, Q)
        assert bool(res.uncorrectable[j]) == unc, j
        if not unc:
            assert res.values[j] == val
            np.testing.assert_array_equal(res.wrong_mask[:, j], wrong)
    e = (m - k) // 2
    ok = n_err <= e
    np.testing.assert_array_equal(res.values[ok], secret[ok])  # every correctable value right
    assert not res.uncorrectable[ok].any()


def test_clean_3_5_image() -> None:
    secret = np.random.default_rng(0).integers(0, 256, size=(64, 64, 3), dtype=np.int64)
    res = shamir_robust_decode(shamir_split(secret, 3, 5, Q), XS5, 3, Q)
    assert res.clean and res.verified
    np.testing.assert_array_equal(res.values, secret)
    assert res.max_correctable == 1 and res.max_detectable == 2
    assert res.suspect_shares == () and res.wrong_counts.tolist() == [0] * 5


def test_one_wrong_share_per_value_random_positions() -> None:
    rng = np.random.default_rng(1)
    secret = rng.integers(0, 256, size=(40, 50, 3), dtype=np.int64)
    sh = shamir_split(secret, 3, 5, Q)
    pos = rng.integers(0, 5, size=secret.shape)
    tampered = rng.random(secret.shape) < 0.5
    truth = np.zeros(sh.shape, dtype=bool)
    for i in range(5):
        sel = tampered & (pos == i)
        sh[i][sel] = (sh[i][sel] + rng.integers(1, Q, size=int(sel.sum()))) % Q
        truth[i] = sel
    res = shamir_robust_decode(sh, XS5, 3, Q)
    np.testing.assert_array_equal(res.values, secret)
    np.testing.assert_array_equal(res.wrong_mask, truth)
    np.testing.assert_array_equal(res.wrong_counts, truth.reshape(5, -1).sum(axis=1))
    assert not res.uncorrectable.any() and not res.clean
    np.testing.assert_array_equal(res.corrected, tampered)


@pytest.mark.parametrize("bad", range(5))
def test_whole_share_image_wrong_is_named(bad: int) -> None:
    rng = np.random.default_rng(bad)
    secret = rng.integers(0, 256, size=(30, 70, 3), dtype=np.int64)
    sh = shamir_split(secret, 3, 5, Q)
    sh[bad] = (sh[bad] + 1) % Q  # the smallest possible tampering
    res = shamir_robust_decode(sh, XS5, 3, Q)
    np.testing.assert_array_equal(res.values, secret)
    assert res.suspect_shares == (bad + 1,)
    assert res.wrong_counts[bad] == secret.size


def test_two_wrong_shares_are_detected_not_silently_wrong() -> None:
    rng = np.random.default_rng(7)
    secret = rng.integers(0, 256, size=(50, 60), dtype=np.int64)
    sh = shamir_split(secret, 3, 5, Q)
    for j in np.ndindex(secret.shape):
        rows = rng.choice(5, size=2, replace=False)
        sh[(rows,) + j] = (sh[(rows,) + j] + rng.integers(1, Q, size=2)) % Q
    res = shamir_robust_decode(sh, XS5, 3, Q)
    assert res.uncorrectable.all() and not res.clean


def test_colluding_two_shares_beyond_e_documented_limit() -> None:
    """Two shares crafted to fit another polynomial G through honest shares 1 and 2 exceed
    e = 1: the decoder (as documented) 'corrects' to G(0) and blames honest share 3 — but it
    never reports the value as consistent."""
    f = [100, 5, 7]  # F(x) = 100 + 5x + 7x^2

    def ev(c: list[int], x: int) -> int:
        return sum(ci * x**i for i, ci in enumerate(c)) % Q

    # make G agree with F exactly at x = 1, 2: G - F = a·(x - 1)(x - 2) = a(x^2 - 3x + 2)
    a = 100
    g = [f[0] + 2 * a, f[1] - 3 * a, f[2] + a]
    assert ev(g, 1) == ev(f, 1) and ev(g, 2) == ev(f, 2) and ev(g, 3) != ev(f, 3)
    col = np.array([[ev(f, 1)], [ev(f, 2)], [ev(f, 3)], [ev(g, 4)], [ev(g, 5)]], dtype=np.int64)
    res = shamir_robust_decode(col, XS5, 3, Q)
    assert res.values[0] == ev(g, 0) != ev(f, 0)
    assert res.suspect_shares == (3,) and not res.clean and res.corrected[0]


def test_n_equals_k_is_unverifiable() -> None:
    secret = np.arange(30, dtype=np.int64)
    sh = shamir_split(secret, 3, 3, Q)
    sh[1, 4] = (sh[1, 4] + 9) % Q
    res = shamir_robust_decode(sh, (1, 2, 3), 3, Q)
    assert not res.verified and not res.clean and "no redundancy" in res.reason
    assert not res.wrong_mask.any() and not res.uncorrectable.any()
    assert res.values[4] != secret[4]  # nothing could have caught it
    np.testing.assert_array_equal(np.delete(res.values, 4), np.delete(secret, 4))


def test_detection_only_with_one_extra_share() -> None:
    """Shares 1, 3, 4, 5 of a (3, 5) sharing (datacenter 2 down): e = 0, detects 1."""
    secret = np.arange(100, dtype=np.int64)
    sh = shamir_split(secret, 3, 5, Q)[[0, 2, 3, 4]]
    sh[2, 10] = (sh[2, 10] + 1) % Q
    res = shamir_robust_decode(sh, (1, 3, 4, 5), 3, Q)
    assert res.verified and res.max_correctable == 0
    assert res.uncorrectable.tolist() == [j == 10 for j in range(100)]
    assert not res.wrong_mask.any()
    np.testing.assert_array_equal(np.delete(res.values, 10), np.delete(secret, 10))


def test_3_of_7_corrects_two() -> None:
    rng = np.random.default_rng(9)
    secret = rng.integers(0, 256, size=3000, dtype=np.int64)
    sh = shamir_split(secret, 3, 7, Q)
    sh[1] = (sh[1] + 5) % Q
    sh[6] = (sh[6] + 11) % Q
    res = shamir_robust_decode(sh, range(1, 8), 3, Q)
    np.testing.assert_array_equal(res.values, secret)
    assert res.suspect_shares == (2, 7)


def test_out_of_range_share_raises() -> None:
    sh = shamir_split(np.arange(5), 3, 5, Q)
    sh[0, 0] = Q
    with pytest.raises(ValueError, match="outside"):
        shamir_robust_decode(sh, XS5, 3, Q)


# ----------------------------------------------------------------- real-valued residual checks


def test_tolerance_formula_known_answer() -> None:
    """Predicting x = 4 from x = 1, 2, 3 uses λ = (1, -3, 3): tol = δ·(1 + 1 + 3 + 3) = 8δ."""
    delta = 0.01
    ys = np.array([[1.0, 1.0], [4.0, 4.0], [9.0, 9.0], [16.0 + 7.9 * delta, 16.0 + 8.1 * delta]])
    res = real_consistency_check(ys, (1, 2, 3, 4), 3, precision=delta)
    assert res.inconsistent.tolist() == [False, True]
    assert res.max_ratio[0] == pytest.approx(7.9 / 8) and res.max_ratio[1] == pytest.approx(8.1 / 8)
    assert not res.can_name and res.suspect.tolist() == [-1, -1]


def test_msss_tampered_share_is_named() -> None:
    rng = np.random.default_rng(3)
    secret = rng.integers(0, 256, size=(40, 40))
    sh = integer_split(secret, 3, 5).astype(np.float64)
    delta = 1e-3
    sh += rng.uniform(-delta, delta, size=sh.shape)  # rendering-like noise within precision
    clean = real_consistency_check(sh, XS5, 3, precision=delta)
    assert clean.clean and clean.verified and clean.can_name
    np.testing.assert_allclose(clean.coefficients[0], secret, atol=31 * delta * 2)
    bad = sh.copy()
    bad[1, 5:9, 5:9] += 2.0  # share 2 (in the first-3 fit)
    bad[4, 20, :] -= 0.5  # share 5 (predicted)
    res = real_consistency_check(bad, XS5, 3, precision=delta)
    expect = np.zeros(secret.shape, dtype=bool)
    expect[5:9, 5:9] = True
    expect[20, :] = True
    np.testing.assert_array_equal(res.inconsistent, expect)
    assert (res.suspect[5:9, 5:9] == 1).all() and (res.suspect[20] == 4).all()
    assert res.suspect_counts.tolist() == [0, 16, 0, 0, 40]
    assert not res.ambiguous.any()
    np.testing.assert_allclose(res.coefficients[0], secret, atol=31 * delta * 2)


def test_two_tampered_real_shares_are_ambiguous() -> None:
    sh = integer_split(np.full(10, 77), 3, 5).astype(np.float64)
    sh[0, 3] += 1.0
    sh[2, 3] += 1.0
    res = real_consistency_check(sh, XS5, 3, precision=1e-6)
    assert res.inconsistent.tolist() == [j == 3 for j in range(10)]
    assert res.ambiguous[3] and res.suspect[3] == -1


def test_two_real_errors_fitting_a_polynomial_blame_the_wrong_share() -> None:
    """Limit (as for GF(q)): errors +1 at x = 1 and x = 4 equal (x-2)(x-3)/2 on x = 1..4, so
    shares 1..4 look consistent and honest share 5 is named.  Attribution assumes one error."""
    sh = integer_split(np.full(4, 77), 3, 5).astype(np.float64)
    sh[0, 1] += 1.0
    sh[3, 1] += 1.0
    res = real_consistency_check(sh, XS5, 3, precision=1e-6)
    assert res.inconsistent.tolist() == [False, True, False, False]
    assert res.suspect[1] == 4


def test_rss_detects_but_cannot_name() -> None:
    rgb = np.random.default_rng(4).integers(0, 256, size=(20, 20, 3), dtype=np.uint8)
    sh = np.round(rss_split(rgb).astype(np.float64), 2)
    assert real_consistency_check(sh, XS5, 4, precision=0.005).clean
    sh[2, 7, 7] += 0.5
    res = real_consistency_check(sh, XS5, 4, precision=0.005)
    assert res.inconsistent.sum() == 1 and res.inconsistent[7, 7]
    assert not res.can_name and res.ambiguous[7, 7] and "cannot name" in res.reason


def test_real_m_equals_r_unverifiable_and_validation() -> None:
    sh = integer_split(np.arange(6), 3, 3).astype(np.float64)
    res = real_consistency_check(sh, (1, 2, 3), 3, precision=0.0)
    assert not res.verified and not res.clean and "nothing can be checked" in res.reason
    np.testing.assert_allclose(res.coefficients[0], np.arange(6))
    with pytest.raises(ValueError):
        real_consistency_check(sh, (1, 2, 3), 3, precision=-1.0)
    with pytest.raises(ValueError):
        real_consistency_check(np.full((3, 2), np.nan), (1, 2, 3), 2, precision=0.1)
