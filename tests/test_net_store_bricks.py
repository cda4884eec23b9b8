"""The bricked share store and the datacenter's lazily loaded brick cache.

Zarr v3 with chunks = bricks, only present bricks written, occupancy stored, every chunk in
``index.json`` with its SHA-256 (a listed chunk that is missing is damage, never zeros);
version-1 (dense z-slab) volumes are migrated; a frame loads the bricks its view touches
into an LRU cache bounded by ``--cache-mb`` and renders bit-identically to the dense
volume, or is refused with 507 naming the size it needs.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time

import numpy as np
import pytest
from _brickviews import cams, dc_frames, dense_frames, embedded_phantom

from sharecast.net import CorruptVolume
from sharecast.net.errors import Refused
from sharecast.net.service import Datacenter, Limits
from sharecast.net.store import ShareStore, VolumeInfo, write_index, write_volume
from sharecast.render import ViewOptions
from sharecast.schemes import default_params, render_share, share_volume
from sharecast.volume.bricks import BrickGrid

B = 16  # brick edge of these small volumes


@pytest.fixture(scope="module")
def rgba():
    """A phantom with a thick empty margin (many absent bricks) and uint8-exact opacity
    (what the sparse wire format carries)."""
    return embedded_phantom((64, 56, 72), (12, 8, 20))


@pytest.fixture(scope="module")
def shares(rgba):
    return share_volume(rgba, default_params("mpvr"), volume_id="vol")


def _crops(rgba):
    nz, ny, nx = rgba.alpha.shape
    sx, sy, sz = rgba.spacing
    yield ViewOptions()
    yield ViewOptions(crop=(0.0, 30 * sx, 0.0, ny * sy, 0.0, nz * sz))  # left part
    yield ViewOptions(crop=(40 * sx, nx * sx, 0.0, ny * sy, 20 * sz, nz * sz))  # right part


def test_only_present_bricks_are_stored_and_indexed(tmp_path, shares):
    sv = shares[0]
    with ShareStore(tmp_path, fsync=False) as st:
        info = st.commit(sv, brick_size=B)
        grid = BrickGrid(sv.shape, B)
        occ = grid.occupancy(sv.alpha)
        assert 0 < occ.sum() < occ.size and info.present == occ.sum()
        assert info.alpha_dtype == "uint8" and info.brick_size == B
        vol = tmp_path / "volumes" / "vol"
        index = json.loads((vol / "index.json").read_text())["files"]
        chunks = {k for k in index if k.startswith(("values/c/", "alpha/c/"))}
        want = set()
        for bz, by, bx in grid.present_indices(occ):
            want |= {f"values/c/{bz}/{by}/{bx}/0", f"alpha/c/{bz}/{by}/{bx}"}
        assert chunks == want  # absent bricks never written
        on_disk = {
            p.relative_to(vol).as_posix() for p in (vol / "values" / "c").rglob("*") if p.is_file()
        }
        assert on_disk == {k for k in want if k.startswith("values")}
        r = st.reader("vol")
        assert np.array_equal(r.occupancy, occ)
        back = st.load("vol")  # dense: absent bricks read as 0
        mask = np.zeros(sv.shape, bool)
        for idx in grid.present_indices(occ):
            mask[grid.slices(idx)] = True
        assert np.array_equal(back.values[mask], sv.values[mask])
        assert not back.values[~mask].any() and not sv.alpha[~mask].any()
        assert back.alpha.tobytes() == sv.alpha.tobytes()
        # the raw chunk reader agrees with zarr's own decoding
        import zarr

        z = zarr.open_group(str(vol), mode="r")
        idx = next(grid.present_indices(occ))
        v, a = r.read(idx)
        ez, ey, ex = grid.brick_shape(idx)
        assert np.array_equal(v[:ez, :ey, :ex], z["values"][grid.slices(idx)])
        assert np.array_equal(a[:ez, :ey, :ex], z["alpha"][grid.slices(idx)])


@pytest.mark.parametrize("damage", ["delete", "flip", "unlisted"])
def test_missing_or_altered_brick_is_corrupt_never_zeros(tmp_path, shares, damage):
    with ShareStore(tmp_path, fsync=False) as st:
        st.commit(shares[0], brick_size=B)
    vol = tmp_path / "volumes" / "vol"
    index = json.loads((vol / "index.json").read_text())
    key = next(k for k in sorted(index["files"]) if k.startswith("values/c/"))
    if damage == "delete":
        (vol / key).unlink()
    elif damage == "flip":
        raw = bytearray((vol / key).read_bytes())
        raw[77] ^= 1
        (vol / key).write_bytes(bytes(raw))
    else:  # the index no longer lists a present brick: not "absent", damage
        del index["files"][key]
        (vol / key).unlink()
        (vol / "index.json").write_text(json.dumps(index))
    dc = Datacenter(tmp_path, fsync=False)
    try:
        with pytest.raises(CorruptVolume, match="vol"):
            dc.cache.frame("vol")
        assert "vol" in dc.store.unavailable()
    finally:
        dc.close()


def _dense_images(sv, rgba):
    return dense_frames(sv, rgba, list(_crops(rgba)))


def _dc_images(dc, rgba):
    return dc_frames(dc, rgba, list(_crops(rgba)))


def test_lazy_frames_equal_the_dense_volume_and_lru_evicts_correctly(tmp_path, shares, rgba):
    """A big cache and a cache holding only the bricks of one crop give the same frames
    as the dense share volume; the small one re-reads evicted bricks (and never renders
    with one missing); a view needing more than the cache is refused with 507."""
    sv = shares[1]
    with ShareStore(tmp_path, fsync=False) as st:
        info = st.commit(sv, brick_size=B)
    want = _dense_images(sv, rgba)
    big = Datacenter(tmp_path, fsync=False, limits=Limits(cache_bytes=1 << 30))
    try:
        assert all(np.array_equal(a, b) for a, b in zip(_dc_images(big, rgba), want, strict=True))
        assert big.cache.reads == info.present  # every brick read once
    finally:
        big.close()
    # room for the bricks of the larger crop only, not for every present brick
    grid = BrickGrid(sv.shape, B)
    crops = list(_crops(rgba))
    dc = Datacenter(tmp_path, fsync=False, limits=Limits(cache_bytes=1 << 30))
    try:
        res = dc.cache._resident("vol")
        need = max(len(res.needed(o)) for o in crops[1:])
    finally:
        dc.close()
    assert need < info.present
    small = Datacenter(tmp_path, fsync=False, limits=Limits(cache_bytes=need * info.brick_bytes))
    try:
        with pytest.raises(Refused) as e:  # the whole volume does not fit
            small.cache.frame("vol", crops[0])
        assert e.value.status == 507 and "MiB" in e.value.detail and "--cache-mb" in e.value.detail
        got = []
        for cam in cams(rgba):
            for opts in crops[1:] * 2:
                item, lock = small.cache.frame("vol", opts)
                try:
                    got.append(render_share(item.sv, cam, prepared=item.prepared, options=opts))
                finally:
                    lock.release()
                held = small.cache._items["vol"].lru
                assert len(held) * info.brick_bytes <= small.cache.max_bytes
        want_crops = [
            render_share(sv, cam, options=opts).values
            for cam in cams(rgba)
            for opts in crops[1:] * 2
        ]
        assert all(np.array_equal(a.values, b) for a, b in zip(got, want_crops, strict=True))
        assert small.cache.reads > need  # evicted bricks were read again
        assert grid.nbricks > info.present
    finally:
        small.close()


def test_version1_volume_is_migrated_and_renders_the_same(tmp_path, shares, rgba):
    """A volume stored before bricks (dense z-slabs, float32 opacity) is rewritten as
    bricks on first use, keeping its upload digest, and renders as before."""
    sv = shares[2]
    (tmp_path / "volumes").mkdir(parents=True)
    info = VolumeInfo(
        "vol", sv.x, sv.params, sv.shape, sv.spacing, sv.origin, "int64", "cd" * 32, 99,
        time.time(), "",
    )  # fmt: skip
    old = tmp_path / "volumes" / "vol"
    write_volume(old, info, sv.values, sv.alpha, 5)
    write_index(old)
    meta = json.loads((old / "zarr.json").read_text())["attributes"]["sharecast"]
    assert meta["version"] == 1
    dc = Datacenter(tmp_path, fsync=False)
    try:
        assert dc.store.info("vol").brick_size == 0
        got = _dc_images(dc, rgba)
        new = dc.store.info("vol")
        assert new.brick_size == 64 and new.upload_sha256 == "cd" * 32
        assert new.alpha_dtype == "uint8"
    finally:
        dc.close()
    assert all(np.array_equal(a, b) for a, b in zip(got, _dense_images(sv, rgba), strict=True))
    with ShareStore(tmp_path) as st:  # still there after a restart, as version 2
        assert st.info("vol").brick_size == 64
        assert not list((tmp_path / "trash").iterdir())
    assert dataclasses.asdict(info)["upload_bytes"] == 99
    assert os.path.isdir(tmp_path / "volumes" / "vol" / "occupancy")
