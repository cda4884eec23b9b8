"""The HU Shepp-Logan phantom: geometry, tissue values, and the lesion's reserved range."""

from __future__ import annotations

import numpy as np
import pytest

from sharecast.volume import shepp_logan_phantom
from sharecast.volume.phantom import KAK_SLANEY_HU, LESION_RANGE


def _lesion_mask(vol):
    lo, hi = vol.meta["lesion_range"]
    return (vol.data >= lo) & (vol.data <= hi)


def test_known_voxels_at_64():
    """Hand-computed with u_i = -1 + (2 i + 1) / 64 (cell-centred voxels):

    * i = 32 -> u = 0.015625: (u, u, u) is outside ventricles c, d (|dz| = 0.266 > 0.22)
      and grey matter e (|dy - 0.35| / 0.25 > 1): brain, 30 HU.
    * x: i = 53 -> u = 0.671875: (u / 0.6624)^2 = 1.029 > 1 (not brain),
      (u / 0.69)^2 + small = 0.949 < 1 (skull): 1100 HU.
    * y: i = 61 -> u = 0.921875: (u / 0.92)^2 = 1.004 (not skull), (u / 0.96)^2 = 0.922
      (scalp, skull axis 0.92 + 0.04): 40 HU; i = 63 -> u = 0.984 > 0.96: air, -1000 HU.
    * centre of ventricle d (0.22, 0, -0.25) lies in voxel (39, 32, 24): 8 HU.
    """
    vol = shepp_logan_phantom(64, antialias=False)
    d = vol.data
    assert d[32, 32, 32] == 30.0
    assert d[32, 32, 53] == 1100.0 and d[32, 32, 10] == 1100.0  # i = 10 -> u = -0.671875
    assert d[32, 61, 32] == 40.0
    assert d[32, 63, 32] == -1000.0
    assert d[24, 32, 39] == 8.0
    assert d[0, 0, 0] == d[-1, -1, -1] == -1000.0


def test_geometry_and_meta():
    vol = shepp_logan_phantom((40, 36, 24))
    assert vol.data.shape == (24, 36, 40)
    assert vol.data.dtype == np.float32
    assert vol.spacing == pytest.approx((210 / 40, 210 / 36, 210 / 24))
    # centred on the world origin: first and last voxel centres are symmetric
    for o, e in zip(vol.origin, vol.extent, strict=True):
        assert o == pytest.approx(-e / 2)
    assert vol.meta["modality"] == "CT" and vol.meta["units"] == "HU"
    assert tuple(vol.meta["lesion_range"]) == LESION_RANGE


def test_values_are_piecewise_constant_tissue_values():
    vol = shepp_logan_phantom(48, antialias=False)
    allowed = set(vol.meta["tissues"].values())
    assert set(np.unique(vol.data).tolist()) <= allowed
    assert vol.data.min() == -1000.0 and vol.data.max() == 1100.0
    assert np.count_nonzero(vol.data == 1100.0) > 0  # skull present
    soft = [hu for name, hu, *_ in KAK_SLANEY_HU if name not in ("skull",)]
    assert all(5 <= hu <= 45 for hu in soft)


def test_no_tissue_uses_the_lesion_range():
    lo, hi = LESION_RANGE
    for hu in [
        v for k, v in shepp_logan_phantom(32).meta["tissues"].items() if not k.startswith("lesion")
    ]:
        assert not lo <= hu <= hi
    vol = shepp_logan_phantom(32, lesion=False)
    assert not _lesion_mask(vol).any()
    assert vol.meta["lesion_voxels"] == 0 and vol.meta["lesion_center_xyz"] is None


@pytest.mark.parametrize("size", [16, 32, (40, 36, 24), 64])
def test_lesion_range_only_inside_the_lesion(size):
    vol = shepp_logan_phantom(size, antialias=False)
    plain = shepp_logan_phantom(size, lesion=False, antialias=False)
    mask = _lesion_mask(vol)
    assert mask.sum() == vol.meta["lesion_voxels"] >= 7
    # outside the lesion the volume is the lesion-free phantom
    assert np.array_equal(vol.data[~mask], plain.data[~mask])
    # inside: every lesion voxel replaced brain tissue, and lies within the stated ellipsoid
    assert set(np.unique(plain.data[mask]).tolist()) <= {30.0}
    k, j, i = np.nonzero(mask)
    world = np.stack([i, j, k], axis=1) * np.array(vol.spacing) + np.array(vol.origin)
    q = (
        (
            (world - np.array(vol.meta["lesion_center_xyz"]))
            / np.array(vol.meta["lesion_semi_axes_mm"])
        )
        ** 2
    ).sum(axis=1)
    assert q.max() <= 1.0 + 1e-9
    ci, cj, ck = vol.meta["lesion_center_ijk"]
    assert vol.data[ck, cj, ci] == 155.0  # core
    assert 145.0 in vol.data[mask]  # rim
    # "a few voxels radius": at least 2 voxels along every axis
    assert all(
        a / s >= 2.0 - 1e-9
        for a, s in zip(vol.meta["lesion_semi_axes_mm"], vol.spacing, strict=True)
    )


def test_bad_sizes():
    for bad in (8, (32, 32), (32, 32, 0), 32.5):
        with pytest.raises(ValueError, match="size"):
            shepp_logan_phantom(bad)


@pytest.mark.parametrize("size", [16, 32, 64])
def test_antialiased_phantom_keeps_the_lesion_range_to_the_lesion(size):
    """Partial-volume blending creates intermediate values everywhere, but none in the
    lesion's range outside the lesion; the lesion keeps both its values at any size."""
    vol = shepp_logan_phantom(size)
    hard = shepp_logan_phantom(size, antialias=False)
    assert vol.meta["antialias"] is True
    assert len(np.unique(vol.data)) > 10 * len(np.unique(hard.data))  # smooth, not terraced
    assert vol.data.min() >= -1000.0 and vol.data.max() <= 1100.0
    mask = _lesion_mask(vol)
    assert mask.sum() == vol.meta["lesion_voxels"] > 0
    k, j, i = np.nonzero(mask)
    world = np.stack([i, j, k], axis=1) * np.array(vol.spacing) + np.array(vol.origin)
    r = np.sqrt(
        (
            (
                (world - np.array(vol.meta["lesion_center_xyz"]))
                / np.array(vol.meta["lesion_semi_axes_mm"])
            )
            ** 2
        ).sum(axis=1)
    )
    # within the ellipsoid grown by the two-voxel blending margin
    grow = 2.0 * max(vol.spacing) / min(vol.meta["lesion_semi_axes_mm"])
    assert r.max() <= 1.0 + grow
    ci, cj, ck = vol.meta["lesion_center_ijk"]
    assert vol.data[ck, cj, ci] == pytest.approx(155.0, abs=0.5)


def test_antialiased_phantom_is_smooth_at_the_skull():
    """Along a line through the skull the antialiased values change gradually: no jump
    from brain to bone between two neighbouring voxels."""
    vol = shepp_logan_phantom(64)
    line = vol.data[32, 32, :]
    assert np.abs(np.diff(line)).max() < 0.75 * (1100.0 - 30.0)
