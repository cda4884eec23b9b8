"""measure_security: the report's security numbers on a small phantom, consistent with each
other and with the exact analysis."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sharecast.classify import classify
from sharecast.eval.results import to_jsonable
from sharecast.eval.security import auto_bins, measure_security
from sharecast.volume import shepp_logan_phantom


def test_measure_security_phantom():
    rgba = classify(shepp_logan_phantom(32), "colour-coded")
    m = measure_security(rgba, permutations=4, t_table=False, attack_pairs=((4, 5),), region="all")
    n = m.numbers
    doc = json.loads(json.dumps(to_jsonable(n)))  # JSON-able
    assert doc["leakage"]["mpvr"]["5"][0]["exact_bits"] == 0.0
    assert n.visible_fraction == pytest.approx(float(np.mean(rgba.alpha > 0)))
    assert min(u.p for u in n.uniformity.values()) > 1e-4
    for row in n.leakage["mpvr"][5]:
        assert row.exact_bits == 0.0 and abs(row.mi_bits - row.baseline_bits) < 0.02
    for row in n.leakage["msss"][5]:
        assert row.residue_excess_bits == pytest.approx(row.exact_bits, abs=0.3)
        assert row.guess_success > row.prior_success
    whole = n.rss_whole_colour_exact_bits
    assert whole[5] > whole[1] > 0
    att = n.rss_attack[(4, 5)]
    assert att.blind.truth_consistent == 1.0
    assert att.palette.exact >= att.coherent.certain
    assert att.coherent.mean_log2_candidates <= att.blind.mean_log2_candidates
    assert set(n.summary) == {"mpvr", "msss", "rss"}
    assert m.attack_guess[(4, 5)].shape == rgba.rgb.shape
    assert m.opacity.image.shape == (128, 128)
    with pytest.raises(ValueError, match="region"):
        measure_security(rgba, region="inside")


def test_auto_bins():
    assert auto_bins(20748, 200) == 12
    assert auto_bins(10**7, 256) == 64 and auto_bins(100, 256) == 4
