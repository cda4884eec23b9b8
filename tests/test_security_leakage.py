"""Leakage of one share: exact mutual information, its estimator, and the best guess.

Known answers: a hand-computed MI (secret and coefficient uniform on two values), and the
exact engine against brute-force enumeration of every (colour, coefficients) tuple. The
estimator is then checked against the exact value of the very distribution it samples.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter

import numpy as np
import pytest
from conftest import data_file

from sharecast.classify import classify
from sharecast.eval.exact_leakage import (
    box_convolve,
    msss_noise_counts,
    msss_share_mi_exact,
    rss_share_mi_exact,
)
from sharecast.eval.leakage import (
    best_guess_success,
    discretize,
    entropy_bits,
    joint_codes,
    mutual_information,
    random_permutation,
)
from sharecast.eval.security import single_share_leakage
from sharecast.schemes import default_params, share_volume
from sharecast.sharing import integer_split, ramp_split
from sharecast.volume import load_volume, shepp_logan_phantom


def _mi_of_counter(joint: Counter) -> float:
    a, b = Counter(), Counter()
    for (u, v), n in joint.items():
        a[u] += n
        b[v] += n
    return (
        entropy_bits(list(a.values()))
        + entropy_bits(list(b.values()))
        - entropy_bits(list(joint.values()))
    )


def test_hand_computed_mi():
    """C, a uniform on two values, S = C + a: S has counts (1, 2, 1) of 4, H(S) = 1.5,
    H(S | C) = H(a) = 1, so I = 0.5 bit exactly."""
    assert msss_share_mi_exact(np.ones(2), 2, (5, 6), 1) == pytest.approx(0.5, abs=1e-15)
    # one coefficient value: S − C is known, the share *is* the secret: I = H(C)
    assert msss_share_mi_exact(np.ones(8), 2, (3, 3), 2) == pytest.approx(3.0, abs=1e-15)
    assert entropy_bits([1, 2, 1]) == pytest.approx(1.5)


def test_box_convolve_against_direct_sum():
    rng = np.random.default_rng(0)
    h = rng.integers(0, 9, 37)
    for lo, hi, stride in [(0, 0, 1), (0, 4, 1), (2, 5, 3), (1, 7, 10)]:
        want = np.zeros(h.size + hi * stride, dtype=np.int64)
        for a in range(lo, hi + 1):
            want[a * stride : a * stride + h.size] += h
        assert np.array_equal(box_convolve(h, lo, hi, stride), want)
    w, off = msss_noise_counts(3, (2, 4), 2)  # a1·2 + a2·4, a in {2, 3, 4}
    direct = Counter(2 * a1 + 4 * a2 for a1 in range(2, 5) for a2 in range(2, 5))
    assert off == 12 and {off + i: int(c) for i, c in enumerate(w) if c} == dict(direct)


@pytest.mark.parametrize(
    "k,rng_,x,smax", [(2, (2, 5), 1, 7), (2, (0, 3), 3, 9), (3, (2, 4), 2, 7), (3, (1, 3), 3, 5)]
)
def test_msss_exact_mi_vs_enumeration(k, rng_, x, smax):
    prior = np.arange(1, smax + 2)  # non-uniform weights 1..V
    joint: Counter = Counter()
    for c in range(smax + 1):
        for a in itertools.product(range(rng_[0], rng_[1] + 1), repeat=k - 1):
            joint[(c, c + sum(ai * x ** (i + 1) for i, ai in enumerate(a)))] += int(prior[c])
    assert msss_share_mi_exact(prior, k, rng_, x) == pytest.approx(_mi_of_counter(joint), abs=1e-12)


@pytest.mark.parametrize("x", [1, 2, 4])
def test_rss_exact_mi_vs_enumeration(x):
    cols = np.array(list(itertools.product(range(4), range(3), range(4))))
    cols = np.concatenate([cols, cols[:7]])  # a non-uniform colour law
    lo, hi = 0, 5
    for channel in (0, 1, 2, None):
        joint: Counter = Counter()
        for col in cols:
            key = tuple(col) if channel is None else int(col[channel])
            for a0 in range(lo, hi + 1):
                joint[(key, a0 + col[0] * x + col[1] * x**2 + col[2] * x**3)] += 1
        got = rss_share_mi_exact(cols, x, channel=channel, coef_range=(lo, hi))
        assert got == pytest.approx(_mi_of_counter(joint), abs=1e-12), channel
        # binned: the enumeration's shares summed into three bins
        edges = np.array([0, 7, 20, 300])
        jb: Counter = Counter()
        for (u, s), n in joint.items():
            jb[(u, int(np.searchsorted(edges, s, side="right")))] += n
        got_b = rss_share_mi_exact(cols, x, channel=channel, coef_range=(lo, hi), edges=edges)
        assert got_b == pytest.approx(_mi_of_counter(jb), abs=1e-12), channel


def test_rss_uniform_prior_by_an_independent_route():
    """colours=None (R, G, B uniform and independent on 0..255), channel B, x = 2."""
    got = rss_share_mi_exact(None, 2, channel=2)
    # independent route: I(B; S) = H(S) − H(S | B), S | B = 8B + (a0 + 2R + 4G)
    w = box_convolve(box_convolve(np.ones(1, np.int64), 0, 255, 2), 0, 255, 4)
    w = box_convolve(w, 0, 26010, 1)
    s = box_convolve(w, 0, 255, 8)
    assert got == pytest.approx(entropy_bits(s) - entropy_bits(w), abs=1e-12)


def test_random_permutation_is_a_permutation():
    p = random_permutation(1000)
    assert np.array_equal(np.sort(p), np.arange(1000)) and not np.array_equal(p, np.arange(1000))
    assert random_permutation(0).size == 0 and random_permutation(1).tolist() == [0]


def test_discretize_modes():
    v = np.array([5, 1, 5, 9, 1, 1])
    codes, m = discretize(v, "exact")
    assert m == 3 and codes.tolist() == [1, 0, 1, 2, 0, 0]
    codes, m = discretize(v, np.array([0, 4, 10]))
    assert m == 2 and codes.tolist() == [1, 0, 1, 1, 0, 0]
    codes, m = discretize(np.arange(1000), 4)
    assert m == 4 and np.bincount(codes).tolist() == [250] * 4
    jc, mj = joint_codes(discretize(v, "exact"), discretize(v % 2, "exact"))
    assert mj == 3
    with pytest.raises(ValueError):
        discretize(v, np.array([0, 4, 9]))


def test_estimator_against_exact_rss_uniform():
    """Sampled SR-RSS (3, 4, 5) shares at x = 5 of uniform colours: the estimate from 64
    equal-width share bins equals the exact binned MI of the sampled colour law."""
    rng = np.random.default_rng(11)
    n = 200_000
    cols = rng.integers(0, 256, (n, 3))
    s5 = ramp_split(cols.T.copy(), 1, 5)[4]
    edges = np.linspace(0, 65536, 65).astype(np.int64)
    for channel in (0, 2):
        exact = rss_share_mi_exact(cols, 5, channel=channel, edges=edges)
        est = mutual_information(cols[:, channel], s5, bins=edges, permutations=5)
        # Miller–Madow bias left ~ 1e-3; sampling s.d. of the a_0 draws ~ 3e-3
        assert est.bits == pytest.approx(exact, abs=0.012), (channel, est.bits, exact)
    # the population value (uniform law, unbinned) is above the binned one: data processing
    pop = rss_share_mi_exact(None, 5, channel=2)
    assert pop == pytest.approx(0.7285, abs=5e-4)  # printed in the report
    assert rss_share_mi_exact(cols, 5, channel=2, edges=edges) < pop


def test_estimator_against_exact_msss_residue():
    """SR-MSSS share x = 4 (k = 3): C mod 4 is read off the share; the estimate from
    (64 quantile bins, share mod 4) lands on the exact MI."""
    rng = np.random.default_rng(5)
    c = rng.integers(0, 256, 300_000)
    s = integer_split(c, 3, 5)[3].astype(np.int64)
    feats, _ = joint_codes(discretize(s, 64), discretize(s % 4, "exact"))
    est = mutual_information(c, feats, bins="exact", permutations=5)
    exact = msss_share_mi_exact(np.bincount(c, minlength=256), 3, (257, 1024), 4)
    assert exact > 2.0  # ≥ H(C mod 4) = 2 bits
    assert est.bits == pytest.approx(exact, abs=0.03)
    assert est.z > 100


def test_independent_pairs_sit_on_the_baseline():
    rng = np.random.default_rng(2)
    c = rng.integers(0, 256, 100_000)
    s = rng.integers(0, 2**40, 100_000)
    mi = mutual_information(c, s, bins=32, permutations=20)
    assert mi.plugin_bits > 0.03  # raw plug-in bias ≈ 255·31/(2N ln 2) ≈ 0.057 bit
    assert abs(mi.bits) < 0.01 and abs(mi.z) < 6
    full = mutual_information(c, c * 7 + 3, bins="exact", permutations=3)
    assert full.bits == pytest.approx(full.secret_entropy_bits, abs=0.01)


def test_best_guess_known_cases():
    rng = np.random.default_rng(4)
    c = rng.integers(0, 50, 40_000)
    ident = best_guess_success(c, c, bins="exact")
    assert ident.success == 1.0 and ident.prior_success < 0.05
    noise = best_guess_success(c, rng.integers(0, 10**9, c.size), bins=16)
    assert abs(noise.advantage) < 0.01
    # tolerance: from the share c // 4 the window ±2 around 4j + 1 (or 4j + 2) catches all
    tol = best_guess_success(c, c // 4, bins="exact", tolerance=2)
    assert tol.success == 1.0


def test_best_guess_matches_exact_bayes_success():
    """Empirical held-out MAP success for SR-MSSS (2, n), x = 3, a ∈ [20, 40], secret 0..15
    uniform, against the exact Bayes success of guessing.msss_guess_count."""
    from sharecast.eval.guessing import msss_guess_count

    rng = np.random.default_rng(9)
    c = rng.integers(0, 16, 200_000)
    s = integer_split(c, 2, 5, (20, 40))[2]
    got = best_guess_success(c, s, bins="exact")
    want = msss_guess_count(2, (20, 40), x=3, secret_max=15).bayes_success
    assert got.success == pytest.approx(want, abs=4 * got.stderr + 0.005)
    assert got.prior_success == pytest.approx(1 / 16, abs=0.01)


# -- one share of each scheme on classified volumes ---------------------------------------


def _leakage_table(rgba, x, **kw):
    out = {}
    for scheme in ("mpvr", "msss", "rss"):
        shares = share_volume(rgba, default_params(scheme))
        out[scheme] = single_share_leakage(rgba.rgb, shares, x=x, permutations=5, **kw)
    return out


def test_single_share_leakage_phantom():
    rgba = classify(shepp_logan_phantom(40), "colour-coded")
    t = _leakage_table(rgba, 5)
    for leak in t["mpvr"]:  # uniform share: nothing above the bias baseline
        assert leak.exact_bits == 0.0
        # excess over the baseline: s.d. ≈ 0.001 bit here; far below any scheme that leaks
        assert abs(leak.mi.excess_bits) < 0.006
        assert abs(leak.guess.advantage) < 0.02
    for leak in t["msss"]:  # C mod 5 is in the share: ≥ H(C mod 5) of this volume
        c = rgba.rgb[..., leak.channel].reshape(-1)
        h_res = entropy_bits(np.bincount(c % 5))
        assert leak.exact_bits >= h_res - 1e-9
        assert leak.mi_residue.z > 50
        assert leak.mi_residue.bits == pytest.approx(leak.exact_bits, abs=0.06)
        assert leak.guess.advantage > 0.015  # measured ≈ 0.03–0.04 (s.e. 0.003)
    blue = t["rss"][2]
    assert blue.mi.z > 30 and 0.05 < blue.exact_bits and blue.mi.bits <= blue.exact_bits + 0.02


def test_single_share_leakage_real_volume():
    """ironprot, CT bone: numbers of the analysis (exact MI of this volume's colour law)."""
    rgba = classify(load_volume(data_file("ironprot", "ironprot_68x68x68_uint8.raw")), "ct-bone")
    t = _leakage_table(rgba, 5, channels=(0,))
    mp, ms, rs = t["mpvr"][0], t["msss"][0], t["rss"][0]
    assert abs(mp.mi.excess_bits) < 0.004 and abs(mp.guess.advantage) < 0.01
    assert ms.exact_bits == pytest.approx(1.6857, abs=2e-3)
    assert ms.mi_residue.bits == pytest.approx(ms.exact_bits, abs=0.03)
    # quantile bins alone hardly see it: the leak is in S mod x
    assert ms.mi_residue.bits > ms.mi.bits + 1.5
    assert rs.exact_bits == pytest.approx(0.2722, abs=2e-3)
    assert rs.mi.z > 100 and rs.exact_bits - 0.03 < rs.mi.bits <= rs.exact_bits + 0.005
    assert math.isfinite(rs.mi.fraction_of_secret)
