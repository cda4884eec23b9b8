"""The float-quotient reductions of ``sharecast.field`` (used by the SR-MPVR share renderer
and the client's recovery) against Python integers."""

from __future__ import annotations

import numpy as np

from sharecast.field import choose_q, mpvr_fused_ok, mulmod_float, mulred_float, reduce_float
from sharecast.field._primes import next_prime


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


def _mulred_all(x, c, q):
    out = np.empty_like(x)
    qinv = 1.0 / q
    for i in range(x.size):
        out[i] = mulred_float(x[i], c[i], c[i] * qinv, q)
    return out


def _mulred_cases(q: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Worst cases of the SR-MPVR fused step (x the unreduced 8-corner sum up to
    8·(q−1)·10^4, c = O^(f) up to 10^6) and of the bound itself (x up to 2^63 − 1 with c
    as large as x·c/q < 2^50 allows), plus random pairs inside the bound."""
    lim = 2**50 * q - 1  # x·c must stay <= this (x·c/q < 2^50)
    xmax = min(8 * (q - 1) * 10**4, 2**63 - 1)
    xs = [xmax, xmax - 1, xmax, 0, 1, q - 1, q, q + 1, 2 * q - 1, 2**63 - 1, 2**63 - 1]
    cs = [10**6, 10**6, 1, 10**6, 10**6, 10**6, 10**6, 10**6, 10**6, lim // (2**63 - 1), 1]
    for x in rng.integers(0, 2**63 - 1, size=4000, dtype=np.int64).tolist():
        cmax = min(lim // max(x, 1), 2**53 - 1)
        xs += [x, x]
        cs += [cmax, int(rng.integers(0, cmax + 1))]
    xs += rng.integers(0, xmax + 1, size=4000, dtype=np.int64).tolist()
    cs += rng.integers(0, 10**6 + 1, size=4000).tolist()
    for c in (2**53 - 1, 2**40, 3):
        xs.append(min(lim // c, 2**63 - 1))
        cs.append(c)
    x = np.array(xs, dtype=np.int64)
    c = np.array(cs, dtype=np.int64)
    assert all(int(a) * int(b) < 2**50 * q for a, b in zip(xs, cs, strict=True))
    return x, c


def test_fused_mulred_matches_python_at_the_bound():
    """The SR-MPVR share renderer's one-reduction step (x·O^(f) mod q from the unreduced
    8-corner sum x) is exact wherever ``mpvr_fused_ok`` admits it, worst cases included."""
    rng = np.random.default_rng(11)
    for q in (choose_q(4, 6), choose_q(1, 1), choose_q(3, 4), next_prime(2**51)):
        x, c = _mulred_cases(q, rng)
        got = _mulred_all(x, c, np.int64(q))
        want = np.array([int(a) * int(b) % q for a, b in zip(x.tolist(), c.tolist(), strict=True)])
        assert np.array_equal(got, want), q


def test_fused_bound():
    """``mpvr_fused_ok`` holds for the defaults and fails exactly where the quotient bound
    8·(q−1)·10^(d+f) < 2^50·q or the int64 sum bound does."""
    assert mpvr_fused_ok(choose_q(4, 6), 4, 6)
    assert mpvr_fused_ok(choose_q(1, 1), 1, 1)
    # d + f = 14: 8·10^14 < 2^50 ≈ 1.13·10^15 (the int64 sum bound fails first there)
    assert not mpvr_fused_ok(2**51 + 1, 9, 5)  # 8·q·10^9 > 2^63
    assert not mpvr_fused_ok(2**40 + 15, 4, 11)  # quotient 8·10^15 > 2^50
    assert not mpvr_fused_ok(2039, 1, 1)  # below the float reduction's range (q > 2^11)
    for d, f in ((4, 6), (3, 8), (2, 9), (5, 5)):
        q = choose_q(d, f)
        want = 8 * (q - 1) * 10 ** (d + f) < 2**50 * q and 8 * (q - 1) * 10**d < 2**63
        assert mpvr_fused_ok(q, d, f) == want
