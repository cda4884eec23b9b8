"""Chi-square machinery (no scipy) and the SR-MPVR uniformity claim (paper §7.1.1).

Known answers come from outside the code: closed forms of Q(a, x) (A&S 6.5.13, 6.5.17 and
the Poisson sum for integer a, evaluated with math.exp / math.erfc / exact Fractions) and
printed chi-square tables (upper 5 % and 1 % points, e.g. NIST/SEMATECH e-Handbook §1.3.6.7.4).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from conftest import data_file

from sharecast.classify import RGBAVolume, classify
from sharecast.eval.stats import (
    chi2_sf,
    chi_square_uniform,
    gammainc,
    gammaincc,
    uniform_bin_edges,
)
from sharecast.schemes import default_params, share_volume
from sharecast.volume import load_volume, shepp_logan_phantom


@pytest.mark.parametrize("x", [1e-8, 0.1, 0.7, 1.0, 2.5, 10.0, 50.0, 300.0])
def test_q_of_one_is_exp(x):
    assert gammaincc(1.0, x) == pytest.approx(math.exp(-x), rel=1e-13, abs=1e-300)


@pytest.mark.parametrize("x", [1e-6, 0.2, 1.0, 1.5, 4.0, 12.0, 30.0])
def test_q_of_half_is_erfc(x):
    assert gammaincc(0.5, x) == pytest.approx(math.erfc(math.sqrt(x)), rel=1e-12)


def _poisson_tail(n: int, x: Fraction) -> float:
    """Q(n, x) = e^−x Σ_{j<n} x^j / j! with the sum in exact rationals."""
    s = sum(x**j / math.factorial(j) for j in range(n))
    return math.exp(-float(x)) * float(s)


@pytest.mark.parametrize("n", [2, 3, 7, 20, 60])
@pytest.mark.parametrize("x", ["1/3", "5", "19", "61", "150"])
def test_q_of_integer_is_poisson_sum(n, x):
    xf = Fraction(x)
    assert gammaincc(n, float(xf)) == pytest.approx(_poisson_tail(n, xf), rel=1e-11)


@pytest.mark.parametrize("n", [1, 2, 5, 31])
@pytest.mark.parametrize("x", [0.3, 3.0, 25.0, 90.0])
def test_q_of_half_integer_closed_form(n, x):
    """Q(n + 1/2, x) = erfc(√x) + e^−x Σ_{j=1}^{n} x^(j−1/2) / Γ(j + 1/2)."""
    want = math.erfc(math.sqrt(x)) + sum(
        math.exp(-x + (j - 0.5) * math.log(x) - math.lgamma(j + 0.5)) for j in range(1, n + 1)
    )
    assert gammaincc(n + 0.5, x) == pytest.approx(want, rel=1e-11)


def test_p_plus_q_and_tails():
    for a in (0.3, 2.0, 17.5, 400.0, 1e4):
        for x in (0.01 * a, 0.9 * a, a, 1.1 * a + 1, 3 * a + 10):
            assert gammainc(a, x) + gammaincc(a, x) == pytest.approx(1.0, abs=1e-13)
    # deep tails keep their relative precision
    assert gammaincc(1.0, 700.0) == pytest.approx(math.exp(-700.0), rel=1e-12)
    assert gammainc(1.0, 1e-10) == pytest.approx(-math.expm1(-1e-10), rel=1e-12)
    arr = gammaincc(np.array([1.0, 0.5]), np.array([[2.0], [1.0]]))
    assert arr.shape == (2, 2) and arr[0, 0] == pytest.approx(math.exp(-2.0))
    with pytest.raises(ValueError):
        gammaincc(0.0, 1.0)
    with pytest.raises(ValueError):
        gammaincc(1.0, -1.0)


@pytest.mark.parametrize(
    "df,crit,p",
    [
        (1, 3.841, 0.05),
        (1, 6.635, 0.01),
        (2, 5.991, 0.05),
        (10, 18.307, 0.05),
        (10, 23.209, 0.01),
        (30, 43.773, 0.05),
        (63, 82.529, 0.05),
        (100, 124.342, 0.05),
        (100, 135.807, 0.01),
    ],
)
def test_chi_square_table(df, crit, p):
    """Upper critical values printed to three decimals: p matches to the rounding."""
    got = chi2_sf(crit, df)
    # 0.0005 in the statistic moves p by at most pdf·0.0005 < 1e-4 here
    assert abs(got - p) < 1e-4, (df, crit, got)


def test_uniform_bin_edges_and_hand_statistic():
    assert uniform_bin_edges(10, 3).tolist() == [0, 4, 7, 10]
    assert uniform_bin_edges(2560000000013, 4).tolist() == [
        0,
        640000000004,
        1280000000007,
        1920000000010,
        2560000000013,
    ]
    # 7 zeros and 3 threes on [0, 4) in 2 bins: O = (7, 3), E = (5, 5), X² = 8/5,
    # p = Q(1/2, 4/5) = erfc(√0.8)
    stat, p = chi_square_uniform(np.array([0] * 7 + [3] * 3), 4, bins=2)
    assert stat == pytest.approx(1.6) and p == pytest.approx(math.erfc(math.sqrt(0.8)))
    with pytest.raises(ValueError, match="outside|lie in"):
        chi_square_uniform(np.array([0] * 9 + [4]), 4, bins=2)
    with pytest.raises(ValueError, match="too few"):
        chi_square_uniform(np.arange(19) % 4, 4, bins=4)


def test_chi_square_rejects_non_uniform():
    """The test can fail: an SR-MSSS share volume is far from uniform on [0, max]."""
    rgba = classify(shepp_logan_phantom(24), "colour-coded")
    sv = share_volume(rgba, default_params("msss"))[0]
    _, p = chi_square_uniform(sv.values, int(sv.values.max()) + 1)
    assert p < 1e-12
    rng = np.random.default_rng(3)
    _, p = chi_square_uniform(rng.integers(0, 1000, 100_000) // 2 * 2 % 900, 1000, bins=50)
    assert p < 1e-12


def _mpvr_p_values(rgba: RGBAVolume) -> list[float]:
    params = default_params("mpvr")
    shares = share_volume(rgba, params)
    return [chi_square_uniform(sv.values, params.q, bins=64)[1] for sv in (shares[0], shares[4])]


def test_mpvr_share_uniform_for_black_volume():
    """Secret 1: every colour 0 — a single share (x = 1, x = 5) is still uniform on [0, q)."""
    shape = (40, 40, 40)
    rgba = RGBAVolume(np.zeros(shape + (3,), np.uint8), np.full(shape, 0.5, np.float32))
    # each p-value is uniform on [0, 1] under the claim: 1e-4 keeps false alarms negligible
    assert min(_mpvr_p_values(rgba)) > 1e-4


def test_mpvr_share_uniform_for_real_volume():
    """Secret 2: a real classified volume (ironprot, CT bone preset)."""
    vol = load_volume(data_file("ironprot", "ironprot_68x68x68_uint8.raw"))
    rgba = classify(vol, "ct-bone")
    assert len(np.unique(rgba.rgb.reshape(-1, 3), axis=0)) > 1000
    assert min(_mpvr_p_values(rgba)) > 1e-4


def test_mpvr_share_uniform_for_phantom_channels():
    """The colour-coded phantom, each channel separately (the lesion is the rare colour)."""
    rgba = classify(shepp_logan_phantom(40), "colour-coded")
    params = default_params("mpvr")
    sv = share_volume(rgba, params)[2]
    for c in range(3):
        assert chi_square_uniform(sv.values[..., c], params.q, bins=32)[1] > 1e-4
