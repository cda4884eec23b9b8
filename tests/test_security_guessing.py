"""The guessing count T of the paper's eq. 20 (SR-MSSS, §7.1.1) against brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sharecast.eval.guessing import (
    eq20_count,
    eq20_count_bruteforce,
    eq20_count_literal,
    msss_guess_count,
    msss_guess_count_bruteforce,
    msss_guess_table,
)


def test_eq20_hand_values():
    # k = 2: ⌊F/x⌋ + 1; the paper's example a_1 > 256, x < 5 ⇒ F ≥ 257x ⇒ T ≥ 258 > 256
    assert eq20_count(1028, 4, 2) == 258
    assert eq20_count(0, 3, 2) == 1 and eq20_count(5, 3, 2) == 2
    # k = 3, x = 2, F = 5: (C, a1, a2) ∈ {(5,0,0), (3,1,0), (1,2,0), (1,0,1)} → 4
    assert eq20_count(5, 2, 3) == 4
    assert eq20_count(5, 2, 3) == eq20_count_literal(5, 2)


@pytest.mark.parametrize("x", [1, 2, 3, 4, 5])
def test_eq20_closed_form_equals_printed_sum_and_enumeration(x):
    for f in range(0, 90):
        t = eq20_count(f, x, 3)
        assert t == eq20_count_literal(f, x) == eq20_count_bruteforce(f, x, 3)
        assert eq20_count(f, x, 2) == eq20_count_bruteforce(f, x, 2) == f // x + 1
    for f in range(0, 40):
        assert eq20_count(f, x, 4) == eq20_count_bruteforce(f, x, 4)


def test_eq20_x1_is_stars_and_bars():
    """x = 1: T counts the solutions of C + a_1 + … + a_{k−1} = F, i.e. C(F + k − 1, k − 1)."""
    for k in (2, 3, 4):
        for f in (0, 1, 17, 300, 30975):
            assert eq20_count(f, 1, k) == math.comb(f + k - 1, k - 1)


def test_t_grows_with_share_and_k():
    for x in (2, 3):
        ts = [eq20_count(f, x, 3) for f in range(200)]
        assert all(a <= b for a, b in zip(ts, ts[1:], strict=False))
        assert all(eq20_count(f, x, 3) >= eq20_count(f, x, 2) for f in range(200))


CASES = [
    (2, (2, 5), 1),
    (2, (0, 3), 3),
    (2, (4, 4), 2),
    (3, (2, 5), 1),
    (3, (1, 3), 2),
    (3, (0, 2), 4),
    (4, (1, 2), 2),
]


@pytest.mark.parametrize("k,rng_,x", CASES)
@pytest.mark.parametrize("prior", [None, "ramp"])
def test_guess_count_matches_bruteforce(k, rng_, x, prior):
    smax = 9
    pr = None if prior is None else np.arange(1, smax + 2) ** 2
    a = msss_guess_count(k, rng_, x=x, secret_max=smax, prior=pr)
    b = msss_guess_count_bruteforce(k, rng_, x=x, secret_max=smax, prior=pr)
    for field in (
        "share_min",
        "share_max",
        "t_min",
        "t_max",
        "t_median",
        "candidates_min",
        "candidates_max",
    ):
        assert getattr(a, field) == getattr(b, field), field
    for field in ("candidates_mean", "bayes_success", "prior_success"):
        assert getattr(a, field) == pytest.approx(getattr(b, field), rel=1e-12), field


def test_real_candidates_are_few_whatever_t():
    """T > 256 (the paper's criterion) yet C ≡ F' (mod x): at most ⌈256/x⌉ colours remain
    and the MAP guess beats the prior 1/256 by a factor of up to ~5 at x = 5."""
    for k in (2, 3):
        for x in range(1, 6):
            g = msss_guess_count(k, (257, 1024), x=x)
            assert g.paper_claim_holds and g.t_min > 256
            assert g.candidates_max == -(-256 // x)
            assert g.candidates_min == 1  # the extreme shares give the colour away
            assert g.bayes_success > 1 / 256
    g5 = msss_guess_count(2, (257, 1024), x=5)
    assert g5.t_min == 258 and g5.candidates_max == 52
    assert g5.bayes_success == pytest.approx(0.0208, abs=5e-4)
    # the paper's T for k = 2 is independent of the range's width: 257..1024 and
    # 257..4096 both give t_min = 258, but the candidates and success differ
    assert msss_guess_count(2, (257, 4096), x=1).t_min == 258
    # a zero coefficient range start breaks the claim: share 0 means C = 0
    low = msss_guess_count(2, (0, 255), x=1)
    assert not low.paper_claim_holds and low.t_min == 1


def test_table_shape():
    rows = msss_guess_table(ks=(2,), coef_ranges=((257, 1024),), xs=(1, 2))
    assert [(r.k, r.x) for r in rows] == [(2, 1), (2, 2)]
    assert rows[0].t_max == 255 + 1024 + 1
