"""Readers on small files this test writes itself: NRRD, NIfTI, npy/npz, VTK, raw + sidecar.

Axis-order checks write the file in the *library's* native index order (pynrrd 'F',
nibabel [i, j, k], VTK x-fastest text) and compare element by element with
``Volume.data[z, y, x]``, so a transposition bug cannot cancel out.
"""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sharecast.volume import load_volume
from sharecast.volume.load import detect_format
from sharecast.volume.nifti_io import read_nifti
from sharecast.volume.nrrd_io import read_nrrd
from sharecast.volume.numpy_io import read_npy, read_npz
from sharecast.volume.raw import read_raw
from sharecast.volume.vtk_io import read_vtk

NX, NY, NZ = 5, 4, 3


def _xyz_array(dtype="int16") -> np.ndarray:
    """arr[x, y, z] = 100 x + 10 y + z (distinct, position-coded)."""
    x, y, z = np.meshgrid(np.arange(NX), np.arange(NY), np.arange(NZ), indexing="ij")
    return (100 * x + 10 * y + z).astype(dtype)


def _check_zyx(vol, arr_xyz, scale=1.0, offset=0.0):
    assert vol.data.shape == (NZ, NY, NX)
    assert vol.dims == (NX, NY, NZ)
    assert vol.data.flags.c_contiguous
    for x, y, z in [(0, 0, 0), (4, 0, 0), (0, 3, 0), (0, 0, 2), (3, 2, 1)]:
        assert vol.data[z, y, x] == pytest.approx(scale * arr_xyz[x, y, z] + offset)


# ---------------------------------------------------------------- NRRD (pynrrd)
@pytest.mark.parametrize("encoding", ["raw", "gzip", "ascii"])
def test_nrrd_space_directions(tmp_path, encoding):
    import nrrd

    a = _xyz_array()
    header = {
        "space": "left-posterior-superior",
        "encoding": encoding,
        "space directions": np.array([[-0.5, 0, 0], [0, 0.7, 0], [0, 0, 2.0]]),
        "space origin": np.array([10.0, -20.0, 30.5]),
        "endian": "big",
    }
    p = tmp_path / "v.nrrd"
    nrrd.write(str(p), a, header, index_order="F")
    assert detect_format(p) == "nrrd"
    vol = load_volume(p)
    _check_zyx(vol, a)
    assert vol.spacing == pytest.approx((0.5, 0.7, 2.0))
    assert vol.origin == (10.0, -20.0, 30.5)
    assert vol.data.dtype == np.int16 and vol.data.dtype.isnative
    assert np.allclose(np.array(vol.meta["direction"])[:, 0], [-1, 0, 0])
    assert vol.meta["space"] == "left-posterior-superior"


def test_nrrd_spacings_field_and_list_axis(tmp_path):
    import nrrd

    a = _xyz_array("float32")[None]  # a size-1 leading 'list' axis (fastest in the file)
    p = tmp_path / "s.nrrd"
    nrrd.write(
        str(p),
        a,
        {"kinds": ["list", "domain", "domain", "domain"], "spacings": [np.nan, 1.5, 2.5, 3.5]},
        index_order="F",
    )
    vol = read_nrrd(p)
    _check_zyx(vol, a[0])
    assert vol.spacing == (1.5, 2.5, 3.5)
    assert vol.meta["spacing_from"] == "spacings"


def test_nrrd_without_geometry_records_assumed_spacing(tmp_path):
    import nrrd

    p = tmp_path / "plain.nrrd"
    nrrd.write(str(p), _xyz_array("uint8"), index_order="F")
    vol = read_nrrd(p)
    assert vol.spacing == (1.0, 1.0, 1.0)
    assert "ASSUMED" in vol.meta["spacing_from"]


# ---------------------------------------------------------------- NIfTI (nibabel)
@pytest.mark.parametrize("name", ["v.nii", "v.nii.gz"])
def test_nifti_zooms_and_float_slope(tmp_path, name):
    import nibabel as nib

    a = _xyz_array()
    affine = np.diag([0.5, 0.7, 2.0, 1.0])
    affine[:3, 3] = [-12.0, 3.0, 40.0]
    img = nib.Nifti1Image(a, affine)
    img.header.set_slope_inter(0.25, -5.0)
    img.header.set_xyzt_units("mm")
    p = tmp_path / name
    nib.save(img, str(p))
    assert detect_format(p) == "nifti"
    vol = load_volume(p)
    _check_zyx(vol, a, scale=0.25, offset=-5.0)
    assert vol.data.dtype == np.float32
    assert vol.spacing == pytest.approx((0.5, 0.7, 2.0))
    # the RAS affine's translation (-12, 3, 40) in LPS (x, y negated)
    assert vol.origin == pytest.approx((12.0, -3.0, 40.0))
    assert np.allclose(vol.direction, np.diag([-1.0, -1.0, 1.0]))
    assert vol.meta["scl_slope"] == 0.25 and vol.meta["scl_inter"] == -5.0


def test_nifti_integer_rescale_stays_exact_and_4d_single_volume(tmp_path):
    import nibabel as nib

    a = _xyz_array("uint16")[..., None]  # (x, y, z, t=1)
    img = nib.Nifti1Image(a, np.diag([1.0, 1.0, 1.0, 1.0]))
    img.header.set_slope_inter(1.0, -1024.0)
    p = tmp_path / "ct.nii"
    nib.save(img, str(p))
    vol = read_nifti(p)
    assert vol.data.dtype == np.int16  # 0-432 - 1024 fits int16 exactly
    _check_zyx(vol, a[..., 0].astype(np.int64), offset=-1024)


def test_nifti_metre_units_become_mm(tmp_path):
    import nibabel as nib

    img = nib.Nifti1Image(_xyz_array("float32"), np.diag([0.001, 0.002, 0.003, 1.0]))
    img.header.set_xyzt_units("meter")
    p = tmp_path / "m.nii"
    nib.save(img, str(p))
    assert read_nifti(p).spacing == pytest.approx((1.0, 2.0, 3.0))


# ---------------------------------------------------------------- npy / npz
def test_npy_and_npz(tmp_path):
    zyx = np.transpose(_xyz_array("float64"), (2, 1, 0)).copy()
    p = tmp_path / "v.npy"
    np.save(p, zyx.astype(">f8"))
    vol = load_volume(p, spacing=(2, 3, 4))
    assert vol.data.dtype == np.float64 and vol.data.dtype.isnative
    assert np.array_equal(vol.data, zyx) and vol.spacing == (2.0, 3.0, 4.0)
    q = tmp_path / "v.npz"
    np.savez(q, data=zyx, spacing=np.array([0.5, 0.6, 0.7]), origin=np.array([1.0, 2.0, 3.0]))
    vol = load_volume(q)
    assert detect_format(q) == "npz"
    assert np.array_equal(vol.data, zyx)
    assert vol.spacing == (0.5, 0.6, 0.7) and vol.origin == (1.0, 2.0, 3.0)
    r = tmp_path / "only.npz"
    np.savez_compressed(r, volume=zyx.astype(np.uint8))
    assert read_npz(r).meta["array"] == "volume"
    b = tmp_path / "mask.npy"
    np.save(b, zyx > 200)
    assert read_npy(b).data.dtype == np.uint8


# ---------------------------------------------------------------- legacy VTK
def _vtk_header(mode, tname, spacing_kw="SPACING", lookup=True):
    lines = [
        "# vtk DataFile Version 3.0",
        "test volume",
        mode,
        "DATASET STRUCTURED_POINTS",
        f"DIMENSIONS {NX} {NY} {NZ}",
        f"{spacing_kw} 0.5 0.25 2",
        "ORIGIN 1 2 3",
        f"POINT_DATA {NX * NY * NZ}",
        f"SCALARS density {tname} 1",
    ]
    if lookup:
        lines.append("LOOKUP_TABLE default")
    return ("\n".join(lines) + "\n").encode()


def _xfastest(a_xyz):
    return np.transpose(a_xyz, (2, 1, 0)).ravel()  # z slowest, x fastest


def test_vtk_binary_is_big_endian(tmp_path):
    a = _xyz_array() - 200  # negative values too
    p = tmp_path / "b.vtk"
    p.write_bytes(_vtk_header("BINARY", "short") + _xfastest(a).astype(">i2").tobytes() + b"\n")
    vol = load_volume(p)
    _check_zyx(vol, a)
    assert vol.spacing == (0.5, 0.25, 2.0) and vol.origin == (1.0, 2.0, 3.0)
    assert vol.meta["payload_offset"] == len(_vtk_header("BINARY", "short"))


@pytest.mark.parametrize("lookup", [True, False])
def test_vtk_ascii_float(tmp_path, lookup):
    a = _xyz_array("float32") / 8.0
    text = "\n".join(" ".join(f"{v:g}" for v in row) for row in _xfastest(a).reshape(-1, 6))
    p = tmp_path / "a.vtk"
    p.write_bytes(_vtk_header("ASCII", "float", "ASPECT_RATIO", lookup) + text.encode() + b"\n")
    vol = read_vtk(p)
    _check_zyx(vol, a)
    assert vol.data.dtype == np.float32
    assert vol.spacing == (0.5, 0.25, 2.0)


def test_vtk_matches_the_vtk_library(tmp_path):
    """Independent check: VTK's own legacy reader gives the same values and geometry."""
    legacy = pytest.importorskip("vtkmodules.vtkIOLegacy")
    from vtkmodules.util.numpy_support import vtk_to_numpy

    a = _xyz_array("uint16") * 3
    p = tmp_path / "c.vtk"
    p.write_bytes(_vtk_header("BINARY", "unsigned_short") + _xfastest(a).astype(">u2").tobytes())
    r = legacy.vtkStructuredPointsReader()
    r.SetFileName(str(p))
    r.Update()
    img = r.GetOutput()
    ref = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(NZ, NY, NX)
    vol = read_vtk(p)
    assert np.array_equal(vol.data, ref)
    assert vol.spacing == tuple(img.GetSpacing()) and vol.origin == tuple(img.GetOrigin())


# ---------------------------------------------------------------- raw + sidecar
def test_raw_sidecar_big_endian_float_with_header(tmp_path):
    a = _xyz_array("float32") * 0.5
    p = tmp_path / "scan.raw"
    p.write_bytes(b"H" * 16 + _xfastest(a).astype(">f4").tobytes())
    side = {
        "dims": [NX, NY, NZ],
        "dtype": "float32",
        "endian": "big",
        "spacing": [0.3, 0.4, 1.2],
        "origin": [-1, -2, -3],
        "header_bytes": 16,
        "meta": {"modality": "MR"},
    }
    (tmp_path / "scan.raw.json").write_text(json.dumps(side))
    vol = load_volume(p)
    _check_zyx(vol, a)
    assert vol.spacing == (0.3, 0.4, 1.2) and vol.origin == (-1.0, -2.0, -3.0)
    assert vol.meta["modality"] == "MR"
    assert vol.meta["provenance"]["dims"] == "sidecar scan.raw.json"
    # keywords win over the sidecar, key by key
    vol2 = load_volume(p, spacing=(1, 1, 1))
    assert vol2.spacing == (1.0, 1.0, 1.0) and vol2.meta["provenance"]["spacing"] == "keyword"


def test_raw_gz_with_stem_sidecar_and_little_endian_default(tmp_path):
    a = _xyz_array("uint16")
    p = tmp_path / "scan.raw.gz"
    p.write_bytes(gzip.compress(_xfastest(a).astype("<u2").tobytes()))
    (tmp_path / "scan.json").write_text(json.dumps({"dims": [NX, NY, NZ], "dtype": "uint16"}))
    vol = load_volume(p)
    _check_zyx(vol, a)
    assert vol.meta["format"] == "raw.gz"
    assert vol.meta["provenance"]["endian"] == "assumed little-endian"


def test_raw_file_name_convention_big_endian(tmp_path):
    a = _xyz_array("int16") - 300
    p = tmp_path / f"mine_{NX}x{NY}x{NZ}_int16_be.raw"
    p.write_bytes(_xfastest(a).astype(">i2").tobytes())
    vol = read_raw(p)
    _check_zyx(vol, a)
    assert "ASSUMED" in vol.meta["provenance"]["spacing"]  # not a data set of the table


# ---------------------------------------------------------------- dispatcher
def test_format_forcing_options_and_overrides(tmp_path):
    import nrrd

    p = tmp_path / "v.nrrd"
    nrrd.write(str(p), _xyz_array(), {"spacings": [1.0, 2.0, 3.0]}, index_order="F")
    vol = load_volume(p, spacing=(9, 9, 9), origin=(1, 1, 1))
    assert vol.spacing == (9.0, 9.0, 9.0) and vol.origin == (1.0, 1.0, 1.0)
    assert vol.meta["spacing_overridden"]["file"] == (1.0, 2.0, 3.0)
    with pytest.raises(TypeError, match="dims"):
        load_volume(p, dims=(1, 2, 3))
    q = tmp_path / "noext"
    q.write_bytes(_xfastest(_xyz_array("uint8")).tobytes())
    vol = load_volume(q, format="raw", dims=(NX, NY, NZ), dtype="uint8")
    _check_zyx(vol, _xyz_array("uint8"))


def test_nrrd_detached_header_and_nifti_pair(tmp_path):
    import nibabel as nib
    import nrrd

    a = _xyz_array("uint16")
    h = tmp_path / "det.nhdr"
    nrrd.write(str(h), a, {"spacings": [0.5, 0.5, 1.0]}, index_order="F", detached_header=True)
    vol = load_volume(h)
    _check_zyx(vol, a)
    assert vol.spacing == (0.5, 0.5, 1.0)
    img = nib.Nifti1Pair(a, np.diag([0.9, 0.8, 0.7, 1.0]))
    nib.save(img, str(tmp_path / "pair.img"))
    for name in ("pair.hdr", "pair.img"):
        vol = load_volume(tmp_path / name)
        _check_zyx(vol, a)
        assert vol.spacing == pytest.approx((0.9, 0.8, 0.7))


@settings(max_examples=40, deadline=None)
@given(
    dims=st.tuples(*[st.integers(1, 5)] * 3),
    code=st.sampled_from(["u1", "i1", "u2", "i2", "u4", "i4", "f4", "f8"]),
    order=st.sampled_from(["<", ">"]),
    header=st.integers(0, 9),
    gz=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_raw_round_trip_property(tmp_path_factory, dims, code, order, header, gz, seed):
    """Any dims/type/byte order/header: bytes written X-fastest read back as data[z, y, x]."""
    nx, ny, nz = dims
    rng = np.random.default_rng(seed)
    zyx = (rng.standard_normal((nz, ny, nx)) * 50).astype(order + code)
    blob = b"\xab" * header + zyx.tobytes()  # C order of [z, y, x] is X fastest
    p = tmp_path_factory.mktemp("rt") / ("v.raw.gz" if gz else "v.raw")
    p.write_bytes(gzip.compress(blob) if gz else blob)
    endian = "big" if order == ">" else "little"
    vol = load_volume(p, dims=dims, dtype=code, endian=endian, header_bytes=header)
    assert vol.data.dtype.isnative and vol.data.dtype == np.dtype(code)
    assert np.array_equal(vol.data, zyx.astype(code))
