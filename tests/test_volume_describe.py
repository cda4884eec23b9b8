"""describe / format_description on volumes whose statistics are known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sharecast.volume import Volume, format_description
from sharecast.volume.describe import describe


def _ramp() -> Volume:
    data = np.arange(1000, dtype=np.uint16).reshape(10, 10, 10)
    return Volume(
        data=data,
        spacing=(2.0, 1.0, 0.5),
        origin=(1.0, 2.0, 3.0),
        source="ramp",
        meta={"modality": "CT", "units": "HU"},
    )


def test_known_statistics_of_a_ramp():
    """Values 0..999 once each.

    mean = 499.5; population std = sqrt((n^2 - 1) / 12) = sqrt(999999 / 12) = 288.67499;
    linear-interpolated percentile p of 0..999 is p/100 * 999 (p50 = 499.5, p1 = 9.99).
    Histogram: 16 bins of width 999/16 = 62.4375; bin b holds the integers v with
    floor(v / 62.4375) == b (999 falls in the last, closed bin).
    """
    d = describe(_ramp())
    assert d["dims"] == (10, 10, 10) and d["dtype"] == "uint16"
    assert d["min"] == 0 and d["max"] == 999 and isinstance(d["max"], int)
    assert d["mean"] == pytest.approx(499.5)
    assert d["std"] == pytest.approx(math.sqrt(999999 / 12))
    assert d["percentiles"][50] == pytest.approx(499.5)
    assert d["percentiles"][1] == pytest.approx(9.99)
    assert d["percentiles"][99] == pytest.approx(989.01)
    expected = [0] * 16
    for v in range(1000):
        expected[min(15, int(v // 62.4375))] += 1
    assert d["histogram"]["counts"] == expected
    assert d["histogram"]["edges"][0] == 0.0 and d["histogram"]["edges"][-1] == 999.0
    assert d["extent"] == (18.0, 9.0, 4.5)
    assert d["bounds"] == [(1.0, 19.0), (2.0, 11.0), (3.0, 7.5)]
    assert d["nbytes"] == 2000
    assert d["meta"] == {"modality": "CT", "units": "HU"}


def test_nonfinite_values_are_counted_not_used():
    data = np.zeros((2, 2, 2), np.float32)
    data[0, 0, 0] = np.nan
    data[1, 1, 1] = 8.0
    d = describe(Volume(data=data))
    assert d["nonfinite"] == 1
    assert d["max"] == 8.0 and d["mean"] == pytest.approx(8.0 / 7)
    assert "1 non-finite" in format_description(Volume(data=data))


def test_constant_volume_and_all_nan():
    d = describe(Volume(data=np.full((2, 3, 4), 7, np.int8)))
    assert d["min"] == d["max"] == 7 and d["std"] == 0.0
    assert sum(d["histogram"]["counts"]) == 24
    assert describe(Volume(data=np.full((1, 1, 2), np.nan)))["min"] is None


def test_format_description_lines():
    text = format_description(_ramp())
    assert "10 x 10 x 10 (x, y, z)" in text
    assert "p50=499.5" in text and "p1=9.99" in text
    assert "source      : ramp" in text
    assert "spacing     : (2, 1, 0.5)" in text
    hist_rows = [ln for ln in text.splitlines() if ln.startswith("  [")]
    assert len(hist_rows) == 16
    assert hist_rows[0].split()[-1] == "63" and hist_rows[-1].split()[-1] == "63"
    assert "62.438)" in hist_rows[0] and "999]" in hist_rows[-1]  # half-open, last closed
