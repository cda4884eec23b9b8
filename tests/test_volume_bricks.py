"""The brick grid and its occupancy (sharecast.volume.bricks)."""

from __future__ import annotations

import numpy as np
import pytest

from sharecast.volume.bricks import BrickGrid, occupancy_reference


def test_counts_bounds_and_flat_order() -> None:
    g = BrickGrid((130, 64, 65), 64)
    assert g.counts == (3, 1, 2)
    assert g.nbricks == 6
    assert g.bounds((2, 0, 1)) == ((128, 130), (0, 64), (64, 65))
    assert g.brick_shape((2, 0, 1)) == (2, 64, 1)
    assert [g.flat(i) for i in g.indices()] == list(range(6))
    assert all(g.unflat(g.flat(i)) == i for i in g.indices())
    with pytest.raises(IndexError):
        g.bounds((3, 0, 0))
    with pytest.raises(ValueError, match="power of two"):
        BrickGrid((8, 8, 8), 48)


@pytest.mark.parametrize("size", [4, 8])
def test_occupancy_equals_reference_and_slabs_compose(size: int) -> None:
    # random sparse voxels, including ones on brick faces, edges and the volume's border
    rng = np.random.default_rng(7)  # test data only, not secret randomness
    a = np.zeros((19, 17, 23), dtype=np.uint8)
    for _ in range(6):
        z, y, x = (int(rng.integers(0, n)) for n in a.shape)
        a[z, y, x] = 1 + int(rng.integers(0, 255))
    a[size - 1, size, 0] = 3  # on a brick boundary: its neighbours' bricks are present
    g = BrickGrid(a.shape, size)
    ref = occupancy_reference(a, size)
    occ = g.occupancy(a)
    np.testing.assert_array_equal(occ, ref)
    assert occ[0, 1, 0] and occ[1, 1, 0] and occ[0, 0, 0]  # grown by one voxel
    # slabs of any height OR to the whole-volume answer
    for h in (1, 5, size):
        acc = np.zeros(g.counts, dtype=bool)
        for z0 in range(0, a.shape[0], h):
            acc |= g.occupancy_of_slab(a[z0 : z0 + h], z0)
        np.testing.assert_array_equal(acc, ref)


def test_occupancy_empty_and_full() -> None:
    g = BrickGrid((9, 9, 9), 4)
    assert not g.occupancy(np.zeros((9, 9, 9), np.float32)).any()
    assert g.occupancy(np.ones((9, 9, 9), np.float32)).all()
    assert list(g.present_indices(g.occupancy(np.ones((9, 9, 9))))) == list(g.indices())
