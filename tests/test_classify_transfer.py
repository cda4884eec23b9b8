"""TransferFunction: interpolation, gradient opacity, painting a range, JSON, validation.

Expected numbers are hand interpolations between the control points written in each test.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from sharecast.classify import TransferFunction, TransferFunctionError, get_preset


def _tf(**kw) -> TransferFunction:
    base = dict(
        color=((0, 0.0, 0.0, 0.0), (10, 1.0, 0.5, 0.0), (20, 1.0, 1.0, 1.0)),
        opacity=((0, 0.0), (10, 0.5), (20, 1.0)),
    )
    base.update(kw)
    return TransferFunction(**base)


def test_interpolation_at_and_between_control_points_and_clamping():
    tf = _tf()
    v = np.array([-5, 0, 5, 10, 15, 20, 25])
    # clamped below 0 and above 20; linear in between
    assert tf.scalar_opacity(v).tolist() == [0.0, 0.0, 0.25, 0.5, 0.75, 1.0, 1.0]
    np.testing.assert_allclose(
        tf.rgb(v),
        [[0, 0, 0], [0, 0, 0], [0.5, 0.25, 0], [1, 0.5, 0], [1, 0.75, 0.5], [1, 1, 1], [1, 1, 1]],
    )
    assert tf.rgb(2.5).shape == (3,)
    np.testing.assert_allclose(tf.rgb(2.5), [0.25, 0.125, 0.0])


def test_single_point_is_constant():
    tf = TransferFunction(color=((5, 0.2, 0.4, 0.6),), opacity=((5, 0.3),))
    assert tf.scalar_opacity([-100, 5, 100]).tolist() == [0.3, 0.3, 0.3]
    np.testing.assert_allclose(tf.rgb(1e6), [0.2, 0.4, 0.6])


def test_gradient_modulated_opacity():
    # opacity 0.8 everywhere; G(|g|) = clamp(|g| / 10, 0, 1)
    tf = TransferFunction(
        color=((0, 1, 1, 1),), opacity=((0, 0.8),), gradient_opacity=((0, 0.0), (10, 1.0))
    )
    np.testing.assert_allclose(tf.alpha([0, 0, 0, 0], [0, 5, 10, 20]), [0.0, 0.4, 0.8, 0.8])
    with pytest.raises(TransferFunctionError, match="grad_mag"):
        tf.alpha([0])
    # without gradient opacity the gradient is ignored
    plain = _tf()
    assert plain.alpha([10], [123.0]).tolist() == [0.5]


def test_gradient_weight_blends_modulation_in_and_out_by_value():
    # w(v): 1 at v <= 0, 0 at v >= 10, so at v = 5, w = 0.5.
    # A = a·(1 − w + w·G); with a = 0.8 and |g| = 5 → G = 0.5:
    #   v = 0 → 0.8·0.5 = 0.4;  v = 5 → 0.8·(0.5 + 0.25) = 0.6;  v = 10 → 0.8.
    tf = TransferFunction(
        color=((0, 1, 1, 1),),
        opacity=((0, 0.8),),
        gradient_opacity=((0, 0.0), (10, 1.0)),
        gradient_weight=((0, 1.0), (10, 0.0)),
    )
    np.testing.assert_allclose(tf.alpha([0, 5, 10], [5, 5, 5]), [0.4, 0.6, 0.8])


def test_remapped_moves_positions_and_scales_gradients():
    tf = _tf(gradient_opacity=((0, 0.0), (10, 1.0)))
    m = tf.remapped(0.5, 100.0)
    v = np.array([-3.0, 0.0, 7.0, 12.5, 20.0, 40.0])
    np.testing.assert_array_equal(m.scalar_opacity(0.5 * v + 100), tf.scalar_opacity(v))
    np.testing.assert_array_equal(m.rgb(0.5 * v + 100), tf.rgb(v))
    assert m.gradient_opacity == ((0.0, 0.0), (5.0, 1.0))  # |∇f'| = 0.5 |∇f|
    with pytest.raises(TransferFunctionError, match="scale"):
        tf.remapped(-1.0, 0.0)


def test_with_range_paints_inside_and_keeps_outside():
    tf = _tf(gradient_opacity=((0, 0.0), (10, 1.0)))
    p = tf.with_range(12, 14, (1.0, 0.0, 1.0), 0.9, ramp=0.5)
    inside = np.array([12, 13, 14])
    np.testing.assert_allclose(p.scalar_opacity(inside), 0.9)
    np.testing.assert_allclose(p.rgb(inside), [[1, 0, 1]] * 3)
    # no gradient modulation inside: the interior is opaque even where ∇f = 0
    np.testing.assert_allclose(p.alpha(inside, [0, 0, 0]), 0.9)
    outside = np.array([0, 5, 10, 11.5, 14.5, 17, 20])
    np.testing.assert_allclose(p.scalar_opacity(outside), tf.scalar_opacity(outside))
    np.testing.assert_allclose(p.rgb(outside), tf.rgb(outside))
    np.testing.assert_allclose(p.alpha(outside, [0] * 7), tf.alpha(outside, [0] * 7))
    # halfway up the ramp: 11.75 is between 11.5 (base 0.575) and 12 (0.9)
    np.testing.assert_allclose(p.scalar_opacity(11.75), (0.575 + 0.9) / 2)
    single = tf.with_range(13, 13, (0, 1, 0), 1.0)
    assert single.scalar_opacity(13) == 1.0
    with pytest.raises(TransferFunctionError, match="lo <= hi"):
        tf.with_range(14, 12, (1, 0, 1), 0.9)
    with pytest.raises(TransferFunctionError, match="ramp"):
        tf.with_range(12, 14, (1, 0, 1), 0.9, ramp=0.0)
    with pytest.raises(TransferFunctionError, match="outside"):
        tf.with_range(12, 14, (1, 0, 1), 1.5)


def test_json_round_trip(tmp_path):
    tf = _tf(
        gradient_opacity=((0, 0.0), (7.5, 1.0)),
        gradient_weight=((0, 1.0), (3, 0.0)),
        name="mine",
        units="HU",
        description="test",
    )
    back = TransferFunction.from_json(tf.to_json())
    assert back == tf and back.description == "test"
    path = tmp_path / "tf.json"
    tf.save(path)
    assert TransferFunction.load(path) == tf
    # get_preset accepts the file; with no volume it comes back unmapped
    assert get_preset(str(path)) == tf
    # presets survive the round trip as well
    bone = get_preset("ct-bone")
    assert TransferFunction.from_json(bone.to_json(indent=None)) == bone


def test_json_rgb_scale_255_and_defaults():
    text = json.dumps(
        {"color": [[0, 255, 0, 51], [100, 0, 255, 0]], "opacity": [[0, 0.5]], "rgb_scale": 255}
    )
    tf = TransferFunction.from_json(text)
    assert tf.color[0] == (0.0, 1.0, 0.0, 0.2)
    assert tf.units == "data" and tf.name == "custom" and tf.gradient_opacity is None


@pytest.mark.parametrize(
    "text, match",
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "must be an object"),
        ('{"opacity": [[0, 1]]}', "needs 'color'"),
        ('{"color": [[0, 1, 1, 1]], "opacity": [[0, 1]], "colour": 1}', "unknown"),
        ('{"color": [[0, 1, 1, 1]], "opacity": [[0, 1]], "format": "vtk"}', "unsupported"),
        ('{"color": [[0, 1, 1, 1]], "opacity": [[0, 1]], "rgb_scale": 100}', "rgb_scale"),
        ('{"color": [[0, 1, 1]], "opacity": [[0, 1]]}', "4 numbers"),
    ],
)
def test_json_errors(text, match):
    with pytest.raises(TransferFunctionError, match=match):
        TransferFunction.from_json(text)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(opacity=((0, 0.0), (20, 1.0), (10, 0.5))), "strictly increasing"),
        (dict(opacity=((0, 0.0), (0, 1.0))), "strictly increasing"),
        (dict(color=((10, 0, 0, 0), (0, 1, 1, 1))), "strictly increasing"),
        (dict(opacity=((0, 0.0), (10, 1.5))), r"outside \[0, 1\]"),
        (dict(opacity=((0, -0.1),)), "outside"),
        (dict(color=((0, 0, 0, 2.0),)), "outside"),
        (dict(color=((0, 0, 0, 255),)), "outside"),
        (dict(opacity=((0, float("nan")),)), "finite"),
        (dict(opacity=()), "at least one"),
        (dict(opacity=(("a", 1),)), "numbers"),
        (dict(gradient_opacity=((-1, 0.0), (1, 1.0))), ">= 0"),
        (dict(gradient_opacity=((0, 0.0), (1, 2.0))), "outside"),
        (dict(gradient_weight=((0, 1.0), (0, 0.0))), "strictly increasing"),
        (dict(units="mm"), "units"),
    ],
)
def test_validation_errors(kw, match):
    with pytest.raises(TransferFunctionError, match=match):
        _tf(**kw)


def test_transfer_function_error_is_a_value_error():
    assert issubclass(TransferFunctionError, ValueError)


def test_from_slicer_strings():
    tf = TransferFunction.from_slicer("4 0 0 100 1", "8 0 0 0 0 100 1 0.5 0.25", "4 0 0 50 1")
    assert tf.opacity == ((0.0, 0.0), (100.0, 1.0))
    assert tf.color[1] == (100.0, 1.0, 0.5, 0.25)
    assert tf.gradient_opacity == ((0.0, 0.0), (50.0, 1.0))
    # Slicer's usual constant-one gradient opacity means no modulation
    flat = TransferFunction.from_slicer("2 0 1", "4 0 1 1 1", "4 0 1 255 1")
    assert flat.gradient_opacity is None
    with pytest.raises(TransferFunctionError, match="count"):
        TransferFunction.from_slicer("6 0 0 100 1", "4 0 1 1 1")
    with pytest.raises(TransferFunctionError, match="count"):
        TransferFunction.from_slicer("3 0 0 100", "4 0 1 1 1")
    with pytest.raises(TransferFunctionError, match="numbers"):
        TransferFunction.from_slicer("2 0 x", "4 0 1 1 1")
