"""Readers on the real data sets in ../shared/data.

Expected dims, dtypes, spacings and sha256 of the raw payloads are copied from
../shared/data/README.md (the hashes are of the payload in its *stored* byte order, so
each test converts the native array back before hashing).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_file, sha256_of

from sharecast.volume import load_volume
from sharecast.volume.load import detect_format
from sharecast.volume.raw import read_raw
from sharecast.volume.vtk_io import read_vtk

# (dir, file, dims (x, y, z), native dtype, stored dtype, spacing, sha256 from the README)
REAL = [
    (
        "bucky",
        "bucky_32x32x32_uint8.raw",
        (32, 32, 32),
        "uint8",
        "u1",
        (1, 1, 1),
        "8976ab31eb1944d2c9bbbe825935357cd25f65b48d3e13ba45427bf80418232d",
    ),
    (
        "ironprot",
        "ironprot_68x68x68_uint8.raw",
        (68, 68, 68),
        "uint8",
        "u1",
        (1, 1, 1),
        "e55377a16495bebf926293ad9b79205b6c47ce45f73186dfeb79c980de58899f",
    ),
    (
        "cthead",
        "cthead_256x256x113_uint16_be.raw.gz",
        (256, 256, 113),
        "uint16",
        ">u2",
        (1, 1, 2),
        "163572eca68c0a6b4142ce43396922b465027e6bf97949b9fad168405e27e6c7",
    ),
    (
        "headsq",
        "headsq_quarter_64x64x93_int16_le.raw",
        (64, 64, 93),
        "int16",
        "<i2",
        (3.2, 3.2, 1.5),
        "74011a3339b1a56ca85c8c6920a46c0f80bddcc660bd9f78512888e06c496ce3",
    ),
    (
        "tooth",
        "tooth_103x94x161_uint8.raw",
        (103, 94, 161),
        "uint8",
        "u1",
        (1, 1, 1),
        "1ae7d4681ad9b58c3778af0742f3c585354625a6aed232a181c93c669522172e",
    ),
    (
        "headmrvolume",
        "headmrvolume_48x62x42_uint8.raw",
        (48, 62, 42),
        "uint8",
        "u1",
        (4, 4, 4),
        "714ff5b2db59d3867675d0f2419c24a71ed234985b39dc1ea83ee7d72110de4b",
    ),
]


@pytest.mark.parametrize(
    ("folder", "name", "dims", "dtype", "stored", "spacing", "sha"), REAL, ids=[r[0] for r in REAL]
)
def test_real_raw_from_file_name(folder, name, dims, dtype, stored, spacing, sha):
    path = data_file(folder, name)
    assert detect_format(path) == "raw"
    vol = load_volume(path)
    assert vol.dims == dims
    assert vol.data.shape == dims[::-1]
    assert vol.data.dtype == np.dtype(dtype)
    assert vol.data.dtype.isnative
    assert vol.spacing == pytest.approx(spacing)
    assert sha256_of(vol.data.astype(stored).tobytes()) == sha
    assert vol.meta["provenance"]["dims"] == "file name"


def test_cthead_big_endian_values_and_assumed_spacing():
    """README: values 0-3272; spacing 1 1 2 is only 'usually quoted' -> recorded as assumed."""
    vol = load_volume(data_file("cthead", "cthead_256x256x113_uint16_be.raw.gz"))
    assert (int(vol.data.min()), int(vol.data.max())) == (0, 3272)
    assert vol.meta["format"] == "raw.gz"
    assert vol.meta["stored_dtype"] == ">u2"
    assert "ASSUMED" in vol.meta["provenance"]["spacing"]
    assert "ASSUMED" in vol.source


def test_headsq_little_endian_is_not_byteswapped():
    """A byte-swapped int16 CT would show values far outside a scanner range."""
    vol = load_volume(data_file("headsq", "headsq_quarter_64x64x93_int16_le.raw"))
    swapped = vol.data.byteswap()
    assert np.abs(vol.data.astype(np.int64)).max() < np.abs(swapped.astype(np.int64)).max()
    assert vol.spacing == (3.2, 3.2, 1.5)
    assert vol.extent == pytest.approx((63 * 3.2, 63 * 3.2, 92 * 1.5))


def test_keywords_override_file_name():
    """Reading bucky with explicit (matching) keywords gives the same array and says so."""
    path = data_file("bucky", "bucky_32x32x32_uint8.raw")
    vol = read_raw(path, dims=(32, 32, 32), dtype="unsigned_char", spacing=(0.5, 0.5, 0.5))
    assert vol.meta["provenance"]["dims"] == "keyword"
    assert vol.spacing == (0.5, 0.5, 0.5)
    assert np.array_equal(vol.data, load_volume(path).data)


def test_ironprot_vtk_equals_raw():
    vtk_path = data_file("ironprot", "ironProt.vtk")
    raw_path = data_file("ironprot", "ironprot_68x68x68_uint8.raw")
    assert detect_format(vtk_path) == "vtk"
    v = read_vtk(vtk_path)
    r = load_volume(raw_path)
    assert v.meta["payload_offset"] == 209  # README: "payload from byte 209"
    assert v.dims == (68, 68, 68)
    assert v.data.dtype == np.uint8
    assert np.array_equal(v.data, r.data)
    assert v.spacing == (1.0, 1.0, 1.0) and v.origin == (0.0, 0.0, 0.0)
    assert sha256_of(v.data.tobytes()) == REAL[1][-1]
