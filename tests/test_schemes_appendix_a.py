"""Known answers from the paper's Appendix A (SR-MPVR, (2, 3), d = 4, f = 6).

Numbers are the paper's, read with the DESIGN errata: Appendix A's q = 257000000011 is
not prime, so any prime above 2.55·10^12 is used (2560000000013); O_1^(6) = 284200
because A_{s1} is printed as 0.406; Table 3's blue values at s2 give B_{s2} = 99.625,
not the printed 93.25, so the chain from the tables ends in blue 70, not 68.
"""

from __future__ import annotations

from itertools import combinations

import pytest

from sharecast.field import choose_q, is_prime
from sharecast.schemes.mpvr import (
    decode_colour,
    fixed_point,
    scaled_composite,
    scaled_interpolation,
)
from sharecast.sharing import lagrange_coefficients_at_zero
from sharecast.sharing._shamir import shamir_evaluate

Q = 2560000000013

# Table 3 (the secret volume V): the corners of s1 and s2, in the order the paper lists
# them; the second "4,3,3" is 4,3,4 (errata).
S1 = {  # coordinate: (R, G, B, A)
    (3, 3, 3): (37, 44, 211, 0.4),
    (3, 3, 4): (37, 45, 210, 0.3),
    (3, 4, 3): (45, 45, 120, 0.7),
    (3, 4, 4): (45, 46, 121, 0.4),
    (4, 3, 3): (44, 46, 121, 0.1),
    (4, 3, 4): (44, 46, 120, 0.6),
    (4, 4, 3): (45, 46, 135, 0.5),
    (4, 4, 4): (46, 245, 100, 0.25),
}
S2 = {
    (5, 5, 5): (105, 45, 150, 0.1),
    (5, 5, 6): (110, 50, 100, 0.4),
    (5, 6, 5): (111, 50, 98, 0.5),
    (5, 6, 6): (110, 48, 98, 0.1),
    (6, 5, 5): (100, 50, 100, 0.5),
    (6, 5, 6): (50, 50, 100, 0.3),
    (6, 6, 5): (50, 50, 101, 0.4),
    (6, 6, 6): (150, 50, 50, 0.3),
}
# interpolating factors as printed, and D^(4)
D1 = [0.125] * 8
D2 = [0.125, 0.125, 0.0, 0.25, 0.25, 0.0, 0.125, 0.125]
# printed interpolated share colours (R_{i,p}, G_{i,p}, B_{i,p}) for p = 1, 2, 3
PRINTED_S1 = {
    1: (1428750, 1703750, 2422500),
    2: (2428750, 2703750, 3422500),
    3: (3428750, 3703750, 4422500),
}
PRINTED_S2 = {
    1: (2043750, 1488750, 1932500),
    2: (3043750, 2488750, 2932500),
    3: (4043750, 3488750, 3932500),
}
# printed composites (R'_p, G'_p, B'_p)
PRINTED_COMPOSITE = {
    1: (1019175750000, 930830750000, 1268224500000),
    2: (1603375750000, 1515030750000, 1852424500000),
    3: (2187575750000, 2099230750000, 2436624500000),
}
O_F = (284200, 300000)  # O_1^(6) (s1, A = 0.406 behind s2) and O_2^(6) (s2, A = 0.3, front)


def test_appendix_modulus_erratum():
    assert not is_prime(257000000011)  # = 31 · 1423 · 5825947 (DESIGN errata)
    assert 31 * 1423 * 5825947 == 257000000011
    assert is_prime(Q) and Q > 255 * 10**10
    assert choose_q(4, 6) == Q


def test_fixed_point_factors():
    assert [fixed_point(w, 4) for w in D1] == [1250] * 8
    assert [fixed_point(w, 4) for w in D2] == [1250, 1250, 0, 2500, 2500, 0, 1250, 1250]
    # O_2 = 0.3 (front sample), O_1 = 0.406 · (1 − 0.3) = 0.2842
    assert fixed_point(0.3, 6) == 300000
    assert fixed_point(0.406 * (1 - 0.3), 6) == 284200


def test_composites_from_printed_interpolated_shares():
    """Datacenters 1–3: Σ_i C'_{s_i,p} O_i^(6) mod q equals the printed R'_p, G'_p, B'_p."""
    for p in (1, 2, 3):
        got = tuple(
            scaled_composite((PRINTED_S1[p][c], PRINTED_S2[p][c]), O_F, Q) for c in range(3)
        )
        assert got == PRINTED_COMPOSITE[p]


@pytest.mark.parametrize("pair", list(combinations((1, 2, 3), 2)))
def test_every_pair_recovers_43_34_68(pair):
    lam = lagrange_coefficients_at_zero(pair, Q)
    rgb = []
    for c in range(3):
        c_prime = sum(int(lam[j]) * PRINTED_COMPOSITE[p][c] for j, p in enumerate(pair)) % Q
        rgb.append(decode_colour(c_prime, 4, 6))
    assert rgb == [43, 34, 68]


def _share_tables() -> dict[int, tuple[list, list]]:
    """V_p from F(x) = C + 100x (the paper's polynomial), via the library's evaluator."""
    out = {}
    corners1 = [S1[c][:3] for c in S1]
    corners2 = [S2[c][:3] for c in S2]
    for p in (1, 2, 3):
        t1, t2 = [], []
        for src, dst in ((corners1, t1), (corners2, t2)):
            for rgbv in src:
                dst.append(tuple(int(shamir_evaluate([[v], [100]], [p], Q)[0, 0]) for v in rgbv))
        out[p] = (t1, t2)
    return out


def test_share_tables_match_tables_4_to_6():
    tabs = _share_tables()
    # a few printed rows of Tables 4, 5, 6 (V_1, V_2, V_3)
    assert tabs[1][0][0] == (137, 144, 311)  # 3,3,3 in V_1
    assert tabs[2][0][7] == (246, 445, 300)  # 4,4,4 in V_2
    assert tabs[3][1][0] == (405, 345, 450)  # 5,5,5 in V_3
    assert tabs[2][1][7] == (350, 250, 250)  # 6,6,6 in V_2


def test_interpolated_shares_from_tables():
    """From Tables 4–6 and D^(4): the printed interpolated share colours, except blue at
    s2, which the tables give as 1996250 + 10^6 (p − 1) (errata)."""
    tabs = _share_tables()
    d1 = [fixed_point(w, 4) for w in D1]
    d2 = [fixed_point(w, 4) for w in D2]
    for p in (1, 2, 3):
        s1 = tuple(scaled_interpolation([row[c] for row in tabs[p][0]], d1, Q) for c in range(3))
        s2 = tuple(scaled_interpolation([row[c] for row in tabs[p][1]], d2, Q) for c in range(3))
        assert s1 == PRINTED_S1[p]
        assert s2[:2] == PRINTED_S2[p][:2]
        assert s2[2] == 1996250 + 10**6 * (p - 1)  # printed: 1932500 + 10^6 (p − 1)


def test_full_chain_from_tables_gives_43_34_70():
    tabs = _share_tables()
    d1 = [fixed_point(w, 4) for w in D1]
    d2 = [fixed_point(w, 4) for w in D2]
    composite = {}
    for p in (1, 2, 3):
        composite[p] = [
            scaled_composite(
                (
                    scaled_interpolation([row[c] for row in tabs[p][0]], d1, Q),
                    scaled_interpolation([row[c] for row in tabs[p][1]], d2, Q),
                ),
                O_F,
                Q,
            )
            for c in range(3)
        ]
    for pair in combinations((1, 2, 3), 2):
        lam = lagrange_coefficients_at_zero(pair, Q)
        rgb = [
            decode_colour(sum(int(lam[j]) * composite[p][c] for j, p in enumerate(pair)) % Q, 4, 6)
            for c in range(3)
        ]
        assert rgb == [43, 34, 70]
