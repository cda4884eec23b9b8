"""Primality, next_prime, the SR-MPVR bounds (eq. 15, Theorem 1) and choose_q.

Independent references: a numpy sieve of Eratosthenes and trial division by every prime up
to sqrt(n); hand evaluation of eq. 15; the paper's Theorem 1 and the DESIGN errata.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from sharecast.field import (
    choose_q,
    is_prime,
    max_samples_eq15,
    mpvr_fast_path_ok,
    mpvr_max_scaled_colour,
)
from sharecast.field._bounds import (
    INT64_MAX,
    epsilon_bound,
    max_samples_theorem1,
    product_fits_int64,
)
from sharecast.field._primes import MR_DETERMINISTIC_LIMIT, next_prime


def sieve(n: int) -> np.ndarray:
    is_p = np.ones(n + 1, dtype=bool)
    is_p[:2] = False
    for p in range(2, math.isqrt(n) + 1):
        if is_p[p]:
            is_p[p * p :: p] = False
    return is_p


SIEVE = sieve(1_700_000)
SMALL_PRIMES = np.flatnonzero(SIEVE).astype(np.int64)


def trial_division_is_prime(n: int) -> bool:
    """Exact for n < 1.7e6^2 ~ 2.9e12 (covers the default q)."""
    assert n < 1_700_000**2
    if n <= 1_700_000:
        return bool(SIEVE[n])
    ps = SMALL_PRIMES[SMALL_PRIMES <= math.isqrt(n)]
    return not bool((n % ps == 0).any())


def test_is_prime_matches_sieve_below_100000() -> None:
    ref = sieve(100_000)
    got = np.array([is_prime(n) for n in range(100_001)])
    np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize(
    "n", [2**31 - 1, 2**61 - 1, 2**62 - 57, 2_560_000_000_013, 18446744073709551557]
)  # last: 2^64 - 59
def test_known_primes(n: int) -> None:
    assert is_prime(n)


@pytest.mark.parametrize("start", [2_549_999_999_900, 2_559_999_999_950, 1_699_990])
def test_is_prime_matches_trial_division_near_default_q(start: int) -> None:
    for n in range(start, start + 120):
        assert is_prime(n) == trial_division_is_prime(n), n


@pytest.mark.parametrize(
    "n,factors",
    [
        (257_000_000_011, (31, 1423, 5825947)),  # the paper's Appendix A "prime" (errata)
        (561, (3, 11, 17)),  # Carmichael
        (3_215_031_751, (151, 751, 28351)),  # strong pseudoprime to bases 2, 3, 5, 7
        (3_825_123_056_546_413_051, (149491, 747451, 34233211)),  # spsp to bases 2..23
        ((2**31 - 1) ** 2, (2**31 - 1, 2**31 - 1)),
        ((2**61 - 1) * 3, (3, 2**61 - 1)),
    ],
)
def test_known_composites(n: int, factors: tuple[int, ...]) -> None:
    assert math.prod(factors) == n
    assert not is_prime(n)


def test_is_prime_refuses_beyond_deterministic_range() -> None:
    with pytest.raises(ValueError):
        is_prime(MR_DETERMINISTIC_LIMIT)


def test_next_prime() -> None:
    assert [next_prime(x) for x in (-5, 0, 1, 2, 3, 13, 14, 89)] == [2, 2, 2, 3, 5, 17, 17, 97]
    assert next_prime(2**31 - 2) == 2**31 - 1
    assert next_prime(2**62 - 58) == 2**62 - 57
    q = next_prime(2_560_000_000_000)
    assert q == 2_560_000_000_013
    # independent check: trial division says q is prime and nothing in between is
    assert trial_division_is_prime(q)
    assert not any(trial_division_is_prime(v) for v in range(2_560_000_000_001, q))


def test_epsilon_bound_hand_values() -> None:
    # eq. 15 at d=4, f=6, c=7000: 510·7000e-10 + 127.5·7000e-6 + 1020e-4 = 0.994857
    assert epsilon_bound(7000, 4, 6) == pytest.approx(0.000357 + 0.8925 + 0.102, abs=1e-12)
    # section 5.2: c < 700 -> d = 4, f = 5 suffice
    assert epsilon_bound(700, 4, 5) < 1
    assert epsilon_bound(0, 4, 6) == pytest.approx(0.102)


def test_theorem1_holds_by_eq15() -> None:
    for t in range(0, 6):
        for d in range(4, 8):
            f = t + 3
            assert epsilon_bound(7 * 10**t, d, f) <= 1, (t, d)
            assert max_samples_theorem1(d, f) == 7 * 10**t
            assert max_samples_eq15(d, f) >= max_samples_theorem1(d, f)
    assert max_samples_theorem1(3, 6) == 0 and max_samples_theorem1(4, 2) == 0


def test_max_samples_eq15_is_the_largest() -> None:
    for d, f in [(4, 6), (4, 5), (5, 7), (6, 3), (4, 3)]:
        c = max_samples_eq15(d, f)

        def exact(c: int, d: int = d, f: int = f) -> Fraction:
            return (
                Fraction(510 * c, 10 ** (f + d))
                + Fraction(255 * c, 2 * 10**f)
                + Fraction(1020, 10**d)
            )

        assert exact(c) < 1 <= exact(c + 1), (d, f, c)
    assert max_samples_eq15(4, 6) == 7040
    assert max_samples_eq15(3, 6) == -1  # 1020·10^-3 > 1: no ray is admissible


def test_choose_q_default_and_errata() -> None:
    q = choose_q(4, 6)
    assert q == 2_560_000_000_013 == choose_q()  # the errata's example prime
    assert 2.55e12 < q < 2**42
    assert mpvr_max_scaled_colour(4, 6) == 2_560_000_000_000 < q
    assert choose_q(4, 6, eps_max=Fraction(1, 2)) == next_prime(2_555_000_000_000)
    assert choose_q(0, 0, eps_max=0) == 257
    assert choose_q(1, 1) == next_prime(25600)
    with pytest.raises(ValueError):
        choose_q(8, 9)  # 2.56e19 > 2^62


def test_fast_path_rules() -> None:
    q = choose_q(4, 6)
    # DESIGN §1: q·10^4·8 < 2^59 and q·10^6 + q < 2^63
    assert 8 * q * 10**4 < 2**59 and q * 10**6 + q < 2**63
    assert mpvr_fast_path_ok(q, 4, 6)
    assert not mpvr_fast_path_ok(choose_q(4, 7), 4, 7)  # 2.56e13·10^7 > 2^63
    assert not mpvr_fast_path_ok(choose_q(7, 5), 7, 5)  # 8·2.56e14·10^7 > 2^63
    # exactness of the boundary
    qb = INT64_MAX // (10**6 + 1) + 1  # (qb - 1)(10^6 + 1) <= INT64_MAX
    assert mpvr_fast_path_ok(qb, 0, 6) and not mpvr_fast_path_ok(qb + 1, 0, 6)
    assert product_fits_int64(INT64_MAX, 1) and not product_fits_int64(2**62, 2)
