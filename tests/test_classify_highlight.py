"""--highlight (a value range in a distinct colour over any preset) and the withdrawn MIP
presets."""

from __future__ import annotations

import numpy as np
import pytest

from sharecast.classify import (
    Highlight,
    TransferFunctionError,
    UnknownPresetError,
    classify,
    get_preset,
    list_presets,
)
from sharecast.volume import Volume


def _ct() -> Volume:
    """int16 HU: air, soft tissue 40 and a 'lesion' block of 120 HU inside."""
    a = np.full((12, 12, 12), -1000, np.int16)
    a[2:10, 2:10, 2:10] = 40
    a[5:8, 5:8, 5:8] = 120
    return Volume(a, meta={"units": "HU"})


def test_parse():
    assert Highlight.parse("100:200") == Highlight(100.0, 200.0, (1.0, 0.0, 1.0))
    h = Highlight.parse("-50.5:10:#00ff80")
    assert (h.lo, h.hi) == (-50.5, 10.0) and h.rgb == pytest.approx((0.0, 1.0, 128 / 255))
    assert Highlight.parse("1:2:red").rgb == (1.0, 0.0, 0.0)
    for bad in ("1", "1:2:3:4", "a:b", "5:1", "1:2:puce", "1:2:#12345"):
        with pytest.raises(TransferFunctionError):
            Highlight.parse(bad)


def test_highlight_paints_the_range_and_nothing_else():
    vol = _ct()
    plain = classify(vol, "ct-soft-tissue", shading=False)
    lit = classify(
        vol, "ct-soft-tissue", shading=False, highlight=[Highlight.parse("100:140:green")]
    )
    inside = np.zeros(vol.shape, bool)
    inside[5:8, 5:8, 5:8] = True
    assert (lit.rgb[inside] == (0, 255, 0)).all()
    assert np.allclose(lit.alpha[inside], 0.85)
    assert np.array_equal(lit.rgb[~inside], plain.rgb[~inside])
    assert np.array_equal(lit.alpha[~inside], plain.alpha[~inside])


def test_highlight_is_in_the_volumes_own_values():
    """uint8 data (mapped linearly from HU): the range is given in the stored values."""
    a = np.zeros((10, 10, 10), np.uint8)
    a[3:7, 3:7, 3:7] = 90
    a[4:6, 4:6, 4:6] = 200
    tf = get_preset("ct-bone", Volume(a), highlight=[Highlight(190, 210, (1.0, 1.0, 0.0))])
    np.testing.assert_allclose(tf.rgb(np.array([200.0]))[0], (1.0, 1.0, 0.0))
    assert float(tf.scalar_opacity(np.array([200.0]))[0]) == pytest.approx(0.85)


def test_mip_presets_are_withdrawn_with_the_reason():
    assert not any("mip" in n for n in list_presets())
    for name in ("ct-mip", "MR-MIP"):
        with pytest.raises(UnknownPresetError, match="cannot be computed from shares"):
            get_preset(name)
