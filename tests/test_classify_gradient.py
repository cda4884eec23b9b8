"""Gradients in world units, magnitudes and normals (sharecast.classify._gradient).

Expected values are hand computations (written out in the comments) or numpy.gradient, an
independent implementation of the same central/one-sided differences.
"""

from __future__ import annotations

import numpy as np
import pytest

from sharecast.classify._gradient import gradient, gradient_block, gradient_magnitude, normals
from sharecast.volume import Volume

# Binary-exact spacings, so a linear ramp's differences are exact in float32.
SPACING = (0.5, 2.0, 0.25)  # dx, dy, dz


def _grid(shape):
    k, j, i = np.meshgrid(*(np.arange(n) for n in shape), indexing="ij")
    return k, j, i


@pytest.mark.parametrize("axis", [0, 1, 2])  # component x, y, z
def test_linear_ramp_gives_exact_constant_gradient_with_anisotropic_spacing(axis):
    # f = 3 * (world coordinate along the axis): ∇f = 3 along that axis, 0 elsewhere,
    # at every voxel including the borders (one-sided differences are exact on a ramp).
    shape = (5, 6, 7)
    k, j, i = _grid(shape)
    idx = (i, j, k)[axis]
    data = (3.0 * idx * SPACING[axis]).astype(np.float32)
    g = gradient(Volume(data, spacing=SPACING))
    assert g.shape == shape + (3,) and g.dtype == np.float32
    expected = np.zeros(3, np.float32)
    expected[axis] = 3.0
    np.testing.assert_array_equal(g, np.broadcast_to(expected, g.shape))


def test_integer_ramp_in_voxel_steps_divides_by_spacing():
    # f[k, j, i] = 2i + 5j + 7k (integers, int16): ∂f/∂x = 2/dx = 4, ∂f/∂y = 5/dy = 2.5,
    # ∂f/∂z = 7/dz = 28.
    k, j, i = _grid((4, 3, 5))
    data = (2 * i + 5 * j + 7 * k).astype(np.int16)
    g = gradient(Volume(data, spacing=SPACING))
    np.testing.assert_array_equal(g, np.broadcast_to(np.float32([4.0, 2.5, 28.0]), g.shape))


def test_3x3x3_by_hand():
    # f[k, j, i] = i² + 3j + k³, spacing (dx, dy, dz) = (0.5, 2, 0.25).
    # x: values 0, 1, 4 along i → i=0: (1-0)/0.5 = 2; i=1: (4-0)/(2·0.5) = 4; i=2: (4-1)/0.5 = 6
    # y: values 0, 3, 6 along j → j=0: 3/2 = 1.5; j=1: 6/4 = 1.5; j=2: 3/2 = 1.5
    # z: values 0, 1, 8 along k → k=0: (1-0)/0.25 = 4; k=1: (8-0)/0.5 = 16; k=2: (8-1)/0.25 = 28
    k, j, i = _grid((3, 3, 3))
    data = (i**2 + 3 * j + k**3).astype(np.uint8)
    g = gradient(Volume(data, spacing=SPACING))
    gx, gz = [2.0, 4.0, 6.0], [4.0, 16.0, 28.0]
    for kk in range(3):
        for jj in range(3):
            for ii in range(3):
                assert g[kk, jj, ii].tolist() == [gx[ii], 1.5, gz[kk]], (kk, jj, ii)


def test_borders_are_one_sided_and_unsigned_data_do_not_wrap():
    # uint8 decreasing along x: 200, 150, 50, 0 (dx = 0.5)
    # i=0: (150-200)/0.5 = -100; i=1: (50-200)/1 = -150; i=2: (0-150)/1 = -150;
    # i=3: (0-50)/0.5 = -100.
    data = np.array([200, 150, 50, 0], np.uint8).reshape(1, 1, 4)
    g = gradient(data, spacing=SPACING)
    assert g[0, 0, :, 0].tolist() == [-100.0, -150.0, -150.0, -100.0]
    # A single voxel along y and z: no derivative there.
    assert np.all(g[..., 1:] == 0)


def test_two_voxels_along_an_axis_use_the_one_sided_difference_at_both_ends():
    data = np.array([[[1.0]], [[4.0]]], np.float32)  # two planes in z, dz = 0.25
    g = gradient(data, spacing=SPACING)
    assert g[:, 0, 0, 2].tolist() == [12.0, 12.0]  # (4-1)/0.25


def test_matches_numpy_gradient_on_random_data():
    rng = np.random.default_rng(7)
    data = rng.integers(-1000, 2000, size=(6, 9, 8)).astype(np.int16)
    g = gradient(Volume(data, spacing=(0.7, 1.3, 2.9)))
    gz, gy, gx = np.gradient(data.astype(np.float64), 2.9, 1.3, 0.7, edge_order=1)
    np.testing.assert_allclose(g, np.stack([gx, gy, gz], axis=-1), rtol=2e-6, atol=1e-3)


def test_slabs_equal_whole_volume():
    rng = np.random.default_rng(8)
    data = rng.normal(size=(7, 4, 5)).astype(np.float32)
    whole = gradient(Volume(data, spacing=SPACING))
    for z0, z1 in [(0, 1), (0, 3), (2, 5), (6, 7), (1, 7)]:
        np.testing.assert_array_equal(gradient_block(data, SPACING, z0, z1), whole[z0:z1])
    with pytest.raises(ValueError, match="slab"):
        gradient_block(data, SPACING, 3, 3)


def test_magnitude_and_normals_by_hand():
    g = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0], [0.0, -2.0, 0.0]], np.float32)
    assert gradient_magnitude(g).tolist() == [5.0, 0.0, 2.0]
    n = normals(g)
    # N = −∇f/|∇f|: (−0.6, −0.8, 0), zero vector where ∇f = 0, (0, 1, 0)
    np.testing.assert_allclose(n, [[-0.6, -0.8, 0.0], [0, 0, 0], [0, 1.0, 0]], rtol=1e-6)


def test_normals_are_unit_length_where_the_gradient_is_not_zero():
    rng = np.random.default_rng(9)
    data = rng.integers(0, 4, size=(6, 6, 6)).astype(np.uint8)
    g = gradient(Volume(data, spacing=(1.0, 0.5, 3.0)))
    n = normals(g)
    length = np.linalg.norm(n.astype(np.float64), axis=-1)
    nonzero = gradient_magnitude(g) > 0
    assert nonzero.any() and (~nonzero).any()
    np.testing.assert_allclose(length[nonzero], 1.0, atol=1e-6)
    assert np.all(length[~nonzero] == 0)
    # and they point against the gradient
    assert np.all(np.einsum("...i,...i->...", n, g)[nonzero] < 0)


def test_normals_eps_threshold():
    g = np.array([[1e-3, 0, 0], [1.0, 0, 0]], np.float32)
    assert normals(g, eps=1e-2)[0].tolist() == [0.0, 0.0, 0.0]
    assert normals(g, eps=1e-2)[1].tolist() == [-1.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="eps"):
        normals(g, eps=-1.0)


def test_errors():
    with pytest.raises(ValueError, match="3-D"):
        gradient(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="spacing"):
        gradient(np.zeros((2, 2, 2)), spacing=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="Volume carries"):
        gradient(Volume(np.zeros((2, 2, 2))), spacing=(1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="components last"):
        gradient_magnitude(np.zeros((3, 2)))
