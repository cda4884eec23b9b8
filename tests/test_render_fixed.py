"""The float-quotient reductions of ``sharecast.field`` (used by the SR-MPVR share renderer
and the client's recovery) against Python integers."""

from __future__ import annotations

import numpy as np
from numba import njit

from sharecast.field import choose_q, mulmod_float, reduce_float
from sharecast.field._primes import next_prime


@njit(cache=True)
def _reduce_all(xs, q):
    out = np.empty_like(xs)
    qinv = 1.0 / q
    for i in range(xs.size):
        out[i] = reduce_float(xs[i], q, qinv)
    return out


def test_reduce_float_matches_python_mod():
    rng = np.random.default_rng(7)
    for q in (choose_q(1, 1), choose_q(4, 6), next_prime(2**46), next_prime(2**52 - 2**40)):
        edge = np.array(
            [
                0,
                1,
                q - 1,
                q,
                q + 1,
                2 * q - 1,
                2 * q,
                2**62,
                2**63 - 1,
                (2**63 - 1) // q * q,
                (2**63 - 1) // q * q - 1,
            ],
            dtype=np.int64,
        )
        rand = rng.integers(0, 2**63 - 1, size=20000, dtype=np.int64)
        small = rng.integers(0, 8 * q, size=2000, dtype=np.int64)
        xs = np.concatenate([edge, rand, small])
        got = _reduce_all(xs, np.int64(q))
        want = np.array([int(x) % q for x in xs.tolist()], dtype=np.int64)
        assert np.array_equal(got, want), q


@njit(cache=True)
def _mulmod_all(a, c, q):
    out = np.empty_like(a)
    for i in range(a.size):
        out[i] = mulmod_float(a[i], c[i], c[i] / q, q)
    return out


def test_float_mulmod_matches_python():
    """The client's SR-MPVR recovery kernel multiplies by λ_p with a float quotient."""
    rng = np.random.default_rng(3)
    for q in (choose_q(4, 6), next_prime(2**49), 2579):
        a = np.concatenate([rng.integers(0, q, 20000), [0, 1, q - 1, q - 1]]).astype(np.int64)
        c = np.concatenate([rng.integers(0, q, 20000), [q - 1, q - 1, 1, q - 1]]).astype(np.int64)
        got = _mulmod_all(a, c, np.int64(q))
        want = np.array([int(x) * int(y) % q for x, y in zip(a.tolist(), c.tolist(), strict=True)])
        assert np.array_equal(got, want), q
