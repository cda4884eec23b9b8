"""The brick grid and its occupancy (sharecast.volume.bricks)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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


@settings(max_examples=60, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 40), st.integers(1, 40), st.integers(1, 40)),
    sizes=st.sampled_from([(32, 16), (16, 8), (64, 16), (8, 2)]),
    density=st.sampled_from([0.0, 0.0005, 0.003, 0.05]),
    seed=st.integers(0, 2**31),
)
def test_marking_the_boxes_of_a_partition_gives_the_occupancy(shape, sizes, density, seed):
    """What a datacenter's store does at ingest: each stored brick (of the coarser grid)
    marks the finer bricks its voxels make present; over all bricks that is exactly the
    finer grid's occupancy, margins across brick faces included."""
    a = np.random.default_rng(seed).random(shape) < density
    coarse, fine = BrickGrid(shape, sizes[0]), BrickGrid(shape, sizes[1])
    occ = np.zeros(fine.counts, np.bool_)
    for idx in coarse.indices():
        sl = coarse.slices(idx)
        fine.mark_box(occ, a[sl], (sl[0].start, sl[1].start, sl[2].start))
    assert np.array_equal(occ, occupancy_reference(a, sizes[1]))


def test_mark_box_refuses_a_box_outside_the_volume() -> None:
    g = BrickGrid((10, 10, 10), 4)
    occ = np.zeros(g.counts, np.bool_)
    with pytest.raises(ValueError, match="does not fit"):
        g.mark_box(occ, np.ones((4, 4, 4)), (8, 0, 0))
    with pytest.raises(ValueError, match="bool array"):
        g.mark_box(np.zeros((2, 2, 2), np.bool_), np.ones((4, 4, 4)), (0, 0, 0))
