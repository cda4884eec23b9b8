"""Share-time withholding (``--mask``, ``--crop``) on the streamed path: slab by slab,
the label file memory-mapped, bit-identical to the whole-volume ``withhold``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sharecast import wire
from sharecast.classify import (
    CropBox,
    WithheldSlabs,
    classify,
    classify_slabs,
    opacity_u8,
    withhold,
)
from sharecast.schemes import files as share_files
from sharecast.schemes.stream import classified_slabs
from sharecast.volume import Volume


def _ct_like(shape=(45, 37, 52), seed=3) -> Volume:
    nz, ny, nx = shape
    z, y, x = np.mgrid[0:nz, 0:ny, 0:nx]
    r = np.sqrt(((z - nz / 2) / nz) ** 2 + ((y - ny / 2) / ny) ** 2 + ((x - nx / 3) / nx) ** 2)
    rng = np.random.default_rng(seed)
    v = np.where(r < 0.3, 40, -1000) + np.where(r < 0.15, 900, 0) + rng.integers(-20, 20, shape)
    return Volume(v.astype(np.int16), spacing=(0.8, 0.9, 1.5), origin=(-3.0, 2.0, 7.5))


def _labels(shape, seed=5) -> np.ndarray:
    nz, ny, nx = shape
    lab = np.ones(shape, dtype=np.uint8)
    lab[:, :, : nx // 3] = 0  # the "face" side withheld
    lab[nz // 2 :, ny // 2 :, :] = 2  # another non-zero label: kept
    rng = np.random.default_rng(seed)
    lab[rng.random(shape) < 0.05] = 0
    return lab


@pytest.mark.parametrize(
    ("use_mask", "crop", "slab"),
    [
        (True, None, 7),
        (False, "5:40,3:30,4:41", 16),
        (True, "10:,:25,9:33", 5),
        (True, ":,:,:", 64),
    ],
)
def test_withheld_slabs_bit_identical(
    use_mask: bool, crop: str | None, slab: int, tmp_path: Path
) -> None:
    vol = _ct_like()
    direction = ((0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    box = None if crop is None else CropBox.parse(crop)
    keep = None
    if use_mask:
        np.save(tmp_path / "lab.npy", _labels(vol.data.shape))
        keep = np.load(tmp_path / "lab.npy", mmap_mode="r")  # read slab by slab
    whole = withhold(
        classify(vol, "ct-bone"),
        keep=None if keep is None else np.asarray(keep) != 0,
        crop=box,
        direction=direction,
    )
    ws = WithheldSlabs(
        classify_slabs(vol, "ct-bone", slab=slab), keep=keep, crop=box, direction=direction
    )
    assert ws.shape == whole.shape
    assert ws.origin == whole.origin
    got = list(ws)
    assert [(s.z0, s.z1) for s in got] == ws.bounds()
    rgb = np.concatenate([s.rgb for s in got])
    alpha = np.concatenate([s.alpha for s in got])
    np.testing.assert_array_equal(rgb, whole.rgb)
    assert alpha.view(np.uint32).tolist() == whole.alpha.view(np.uint32).tolist()
    rows = list(classified_slabs(ws, 16, sub_planes=6))
    np.testing.assert_array_equal(np.concatenate([r.secrets for r in rows]), whole.rgb)
    np.testing.assert_array_equal(
        np.concatenate([r.alpha_u8 for r in rows]), opacity_u8(whole.alpha)
    )
    if use_mask:
        assert ws.masked > 0  # the mask really withheld visible voxels


def test_withheld_slabs_refuse_a_mask_of_another_grid() -> None:
    from sharecast.classify import WithholdError

    vol = _ct_like()
    with pytest.raises(WithholdError, match="does not fit"):
        WithheldSlabs(classify_slabs(vol, "ct-bone"), keep=np.ones((3, 4, 5), np.uint8))


def test_share_command_streams_mask_and_crop(tmp_path: Path) -> None:
    """``sharecast share --mask --crop`` streamed equals ``--dense``: same grid, origin and
    opacity; withheld voxels have opacity 0 (their bricks absent when all withheld)."""
    from sharecast.cli import main

    vol = _ct_like((40, 48, 56))
    np.save(tmp_path / "v.npy", vol.data)
    lab = _labels(vol.data.shape)
    lab[:, :, 40:] = 0  # a whole brick column withheld: those bricks must be absent
    np.save(tmp_path / "lab.npy", lab)
    args = ["--scheme", "mpvr", "--mask", str(tmp_path / "lab.npy"), "--crop", "2:,1:47,3:"]
    args += ["--brick-size", "16", "--preset", "ct-bone"]
    for mode in ("dense", "streamed"):
        extra = ["--dense"] if mode == "dense" else []
        out = tmp_path / mode
        assert main(["share", str(tmp_path / "v.npy"), "-o", str(out), *args, *extra]) == 0
    pd = json.loads((tmp_path / "dense" / "params.json").read_text())
    ps = json.loads((tmp_path / "streamed" / "params.json").read_text())
    for key in ("shape_zyx", "origin", "spacing"):
        assert ps[key] == pd[key]
    assert ps["shape_zyx"] == [37, 46, 54]
    d = share_files.read_volume(tmp_path / "dense" / "share_1" / "share.bin")
    s = share_files.read_volume(tmp_path / "streamed" / "share_1" / "share.bin")
    np.testing.assert_array_equal(opacity_u8(s.alpha), opacity_u8(d.alpha))
    with wire.open_share_volume(tmp_path / "streamed" / "share_1" / "share.bin") as r:
        occ = r.occupancy
    assert occ.shape == (3, 3, 4)
    assert not occ[:, :, 3].any()  # x from 40 - 2 = 38 on: withheld, so never shared
    assert 0 < ps["format"]["bricks_present"] < ps["format"]["bricks"]
    assert ps["format"]["voxels_nonzero_opacity"] == int(np.count_nonzero(opacity_u8(d.alpha)))
