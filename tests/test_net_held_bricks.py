"""A datacenter holds 16³ bricks in memory although its store keeps larger chunks.

The store records, at ingest, which 16³ bricks are present (by the rule of
:mod:`sharecast.volume.bricks`, from the opacity brick by brick); the lazy loader cuts
each stored chunk into those bricks and holds only them, SR-MPVR values packed (17 bytes
per held voxel). Frames are bit-identical to the dense share volume; a store written
before this keeps working with its own brick size; a damaged or inconsistent record is
:class:`CorruptVolume`, never a frame with bricks missing.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _brickviews import dc_frames, dense_frames, embedded_phantom

from sharecast.net import CorruptVolume
from sharecast.net.service import Datacenter, Limits
from sharecast.net.store import POOL_BRICK, ShareStore, write_index
from sharecast.render import ViewOptions
from sharecast.schemes import default_params, share_volume
from sharecast.volume.bricks import BrickGrid, occupancy_reference

STORED = 32  # the stored chunks; held bricks are POOL_BRICK = 16


@pytest.fixture(scope="module")
def rgba():
    """A phantom off-centre in a larger grid: absent 32³ chunks, and present 32³ chunks
    with absent 16³ bricks in them (uint8-exact opacity, as the wire carries)."""
    return embedded_phantom((80, 72, 96), (20, 10, 36))


@pytest.fixture(scope="module", params=["mpvr", "msss"])
def share(request, rgba):
    return share_volume(rgba, default_params(request.param), volume_id="vol")[1]


def _crops(rgba):
    nz, ny, nx = rgba.alpha.shape
    sx, sy, sz = rgba.spacing
    yield ViewOptions()
    yield ViewOptions(crop=(0.0, 52 * sx, 0.0, ny * sy, 0.0, nz * sz))
    yield ViewOptions(crop=(50 * sx, nx * sx, 0.0, ny * sy, 30 * sz, nz * sz))


def test_store_records_the_exact_16_cubed_occupancy(tmp_path, share, rgba):
    with ShareStore(tmp_path, fsync=False) as st:
        info = st.commit(share, brick_size=STORED)
        reader = st.reader("vol")
    want = occupancy_reference(share.alpha, POOL_BRICK)
    assert info.pool_brick == POOL_BRICK == reader.pool_grid.size
    assert np.array_equal(reader.pool_occupancy, want)
    assert info.pool_present == int(want.sum()) == info.held_present
    coarse = occupancy_reference(share.alpha, STORED)
    assert info.present == int(coarse.sum())
    # fewer voxels held than stored: present 32³ chunks hold absent 16³ bricks
    assert info.pool_present * POOL_BRICK**3 < info.present * STORED**3
    packed = share.params.scheme == "mpvr"
    assert info.packed == packed
    per_voxel = 2 * 8 + 1 if packed else 3 * share.values.itemsize + 1
    assert info.brick_bytes == POOL_BRICK**3 * per_voxel
    meta = json.loads((tmp_path / "volumes" / "vol" / "zarr.json").read_text())
    assert meta["attributes"]["sharecast"]["pool_brick"] == POOL_BRICK


def test_frames_from_held_bricks_equal_the_dense_volume(tmp_path, share, rgba):
    with ShareStore(tmp_path, fsync=False) as st:
        info = st.commit(share, brick_size=STORED)
    crops = list(_crops(rgba))
    want = dense_frames(share, rgba, crops)
    dc = Datacenter(tmp_path, fsync=False, limits=Limits(cache_bytes=1 << 30))
    try:
        got = dc_frames(dc, rgba, crops)
        assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
        assert dc.cache.reads == info.present  # each stored chunk read once
        res = dc.cache._items["vol"]
        assert len(res.lru) == info.pool_present
        assert res.loaded_bytes == info.nbytes == info.pool_present * info.brick_bytes
    finally:
        dc.close()


def test_a_small_cache_evicts_held_bricks_and_stays_exact(tmp_path, share, rgba):
    with ShareStore(tmp_path, fsync=False) as st:
        info = st.commit(share, brick_size=STORED)
    crops = list(_crops(rgba))[1:]
    probe = Datacenter(tmp_path, fsync=False)
    try:
        res = probe.cache._resident("vol")
        need = max(len(res.needed(o)) for o in crops)
    finally:
        probe.close()
    assert need < info.pool_present
    dc = Datacenter(tmp_path, fsync=False, limits=Limits(cache_bytes=need * info.brick_bytes))
    try:
        got = dc_frames(dc, rgba, crops * 2)
        assert len(dc.cache._items["vol"].lru) <= need
    finally:
        dc.close()
    want = dense_frames(share, rgba, crops * 2)
    assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))


def test_a_store_written_before_held_bricks_renders_with_its_own_bricks(tmp_path, share, rgba):
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(share, brick_size=STORED)
    vol = tmp_path / "volumes" / "vol"
    zj = json.loads((vol / "zarr.json").read_text())
    meta = zj["attributes"]["sharecast"]
    del meta["pool_brick"], meta["pool_present"]
    (vol / "zarr.json").write_text(json.dumps(zj))
    zj = json.loads((vol / "zarr.json").read_text())
    for p in sorted((vol / "pool_occupancy").rglob("*"), reverse=True):
        p.unlink() if p.is_file() else p.rmdir()
    (vol / "pool_occupancy").rmdir()
    write_index(vol)
    crops = list(_crops(rgba))
    dc = Datacenter(tmp_path, fsync=False, limits=Limits(cache_bytes=1 << 30))
    try:
        info = dc.store.info("vol")
        assert info.pool_brick == 0 and info.held_brick == STORED
        got = dc_frames(dc, rgba, crops)
        assert len(dc.cache._items["vol"].lru) == info.present
    finally:
        dc.close()
    want = dense_frames(share, rgba, crops)
    assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))


@pytest.mark.parametrize("damage", ["flip", "record"])
def test_a_damaged_held_brick_record_is_corrupt(tmp_path, share, damage):
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(share, brick_size=STORED)
    vol = tmp_path / "volumes" / "vol"
    if damage == "flip":  # the chunk no longer matches its SHA-256 in the index
        chunk = vol / "pool_occupancy" / "c" / "0" / "0" / "0"
        raw = bytearray(chunk.read_bytes())
        raw[0] ^= 1
        chunk.write_bytes(bytes(raw))
    else:  # consistent files, a record that disagrees with them
        zj = json.loads((vol / "zarr.json").read_text())
        zj["attributes"]["sharecast"]["pool_present"] += 1
        (vol / "zarr.json").write_text(json.dumps(zj))
        write_index(vol)
    dc = Datacenter(tmp_path, fsync=False)
    try:
        with pytest.raises(CorruptVolume, match="vol"):
            dc.cache.frame("vol")
    finally:
        dc.close()


def test_held_bricks_lie_in_stored_present_chunks(share):
    """Every present 16³ brick's stored chunk is present (the reader checks it too)."""
    fine = BrickGrid(share.shape, POOL_BRICK).occupancy(share.alpha)
    coarse = BrickGrid(share.shape, STORED).occupancy(share.alpha)
    z, y, x = np.nonzero(fine)
    r = STORED // POOL_BRICK
    assert coarse[z // r, y // r, x // r].all()
