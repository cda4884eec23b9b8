"""Orientation: every oriented reader returns the LPS transform written into its file.

The same volume (int16, a distinct value per voxel) is written with one known transform
``P = origin + D · diag(spacing) · (i, j, k)`` as NIfTI (RAS affine), NRRD (LPS and RAS
``space``), MetaImage (SimpleITK), VTI and a DICOM series; each reader must return the same
array, spacing, origin and ``direction`` (LPS), and the same 4x4 ``affine``.
"""

from __future__ import annotations

import numpy as np
import pytest
from oriented_files import WRITERS, rotation, write_mha, write_nrrd, write_vti

from sharecast.volume import Volume, format_description, load_volume
from sharecast.volume.orientation import axis_codes, orientation_text, right_handed

NX, NY, NZ = 7, 5, 4
SPACING = (0.7, 0.9, 2.5)
ORIGIN = (-31.5, 12.25, 80.0)

#: (name, D): flipped axes, a reflection (z stacked top-down) and two oblique rotations.
CASES = {
    "identity-LPS": np.eye(3),
    "RAS-storage": np.diag([-1.0, -1.0, 1.0]),
    "coronal": np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]),
    "z-top-down": np.diag([1.0, 1.0, -1.0]),
    "oblique": rotation(20.0, -10.0, 35.0),
    "oblique-flipped": rotation(0.0, 25.0, -40.0) @ np.diag([-1.0, 1.0, 1.0]),
}


def _array() -> np.ndarray:
    k, j, i = np.mgrid[0:NZ, 0:NY, 0:NX]
    return (100 * k + 10 * j + i - 150).astype(np.int16)


def _writers_for(d: np.ndarray) -> list[str]:
    proper = np.linalg.det(d) > 0
    return [w for w in WRITERS if w != "dicom" or proper]  # DICOM: n = r x c, det +1


@pytest.mark.parametrize("case", sorted(CASES))
def test_every_oriented_reader_returns_the_written_transform(tmp_path, case):
    d = CASES[case]
    arr = _array()
    want = np.eye(4)
    want[:3, :3] = d * np.asarray(SPACING)[None, :]
    want[:3, 3] = ORIGIN
    for fmt in _writers_for(d):
        folder = tmp_path / fmt
        folder.mkdir()
        vol = load_volume(WRITERS[fmt](folder, arr, SPACING, ORIGIN, d))
        # DICOM decimal strings keep 6 decimals, NIfTI stores float32
        tol = {"dicom": 1e-5, "nifti": 2e-5}.get(fmt, 1e-9)
        assert vol.orientation_known, fmt
        assert np.array_equal(vol.data, arr), fmt
        np.testing.assert_allclose(vol.spacing, SPACING, rtol=tol, err_msg=fmt)
        np.testing.assert_allclose(vol.origin, ORIGIN, atol=tol, err_msg=fmt)
        np.testing.assert_allclose(vol.direction_matrix, d, atol=tol, err_msg=fmt)
        np.testing.assert_allclose(vol.affine, want, atol=10 * tol, err_msg=fmt)


def test_readers_agree_with_each_other_on_a_voxel_position(tmp_path):
    """A voxel's LPS position, computed from each reader's affine, is the same point."""
    d = CASES["oblique"]
    arr = _array()
    ijk = np.array([5, 1, 3, 1.0])
    points = {}
    for fmt in _writers_for(d):
        folder = tmp_path / fmt
        folder.mkdir()
        vol = load_volume(WRITERS[fmt](folder, arr, SPACING, ORIGIN, d))
        points[fmt] = (vol.affine @ ijk)[:3]
        assert vol.data[3, 1, 5] == arr[3, 1, 5]
    ref = points.pop("metaimage")  # ITK's reading as the reference
    for fmt, p in points.items():
        np.testing.assert_allclose(p, ref, atol=1e-4, err_msg=fmt)


def test_nifti_affine_matches_simpleitk(tmp_path):
    """ITK reads NIfTI into LPS itself: an independent check of the RAS -> LPS conversion."""
    sitk = pytest.importorskip("SimpleITK")
    d = CASES["oblique-flipped"]
    p = WRITERS["nifti"](tmp_path, _array(), SPACING, ORIGIN, d)
    img = sitk.ReadImage(str(p))
    vol = load_volume(p)
    np.testing.assert_allclose(vol.origin, img.GetOrigin(), atol=1e-4)
    np.testing.assert_allclose(
        vol.direction_matrix, np.reshape(img.GetDirection(), (3, 3)), atol=1e-5
    )
    assert np.array_equal(vol.data, sitk.GetArrayFromImage(img))


def test_files_without_orientation_keep_the_index_frame(tmp_path):
    arr = _array()
    np.save(tmp_path / "a.npy", arr)
    raw = load_volume(tmp_path / "a.npy")
    vti = load_volume(write_vti(tmp_path, arr, SPACING, ORIGIN, np.eye(3), direction=False))
    import nrrd

    nrrd.write(str(tmp_path / "n.nrrd"), arr, {"spacings": list(SPACING)}, index_order="C")
    plain_nrrd = load_volume(tmp_path / "n.nrrd")
    for vol in (raw, vti, plain_nrrd):
        assert vol.direction is None and not vol.orientation_known
        np.testing.assert_array_equal(vol.direction_matrix, np.eye(3))
        assert "orientation unknown" in format_description(vol)
    assert vti.origin == ORIGIN


def test_nrrd_space_without_patient_meaning_is_unknown(tmp_path):
    import nrrd

    hdr = {
        "space": "3D-right-handed",
        "space directions": np.diag(SPACING),
        "kinds": ["domain"] * 3,
    }
    nrrd.write(str(tmp_path / "s.nrrd"), _array(), hdr, index_order="C")
    vol = load_volume(tmp_path / "s.nrrd")
    assert vol.direction is None and vol.spacing == pytest.approx(SPACING)


def test_metaimage_anatomical_orientation_only(tmp_path):
    """No TransformMatrix: ITK's 'from' letters (RAI = identity in LPS; LPI = x and y
    reversed)."""
    arr = _array()
    (tmp_path / "v.raw").write_bytes(arr.astype("<i2").tobytes())
    for code, diag in (("RAI", (1, 1, 1)), ("LPI", (-1, -1, 1)), ("RAS", (1, 1, -1))):
        (tmp_path / "v.mhd").write_text(
            "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
            f"ElementSpacing = 0.7 0.9 2.5\nOffset = 1 2 3\nAnatomicalOrientation = {code}\n"
            f"DimSize = {NX} {NY} {NZ}\nElementType = MET_SHORT\nElementDataFile = v.raw\n"
        )
        vol = load_volume(tmp_path / "v.mhd")
        assert np.array_equal(vol.data, arr)
        np.testing.assert_array_equal(vol.direction_matrix, np.diag(diag).astype(float))
        assert vol.meta["anatomical_orientation"] == code
    (tmp_path / "v.mhd").write_text(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nElementSpacing = 1 1 1\n"
        f"DimSize = {NX} {NY} {NZ}\nElementType = MET_SHORT\nElementDataFile = v.raw\n"
    )
    assert load_volume(tmp_path / "v.mhd").direction is None


def test_axis_codes_and_info_text(tmp_path):
    assert axis_codes(np.eye(3)) == "LPS"
    assert axis_codes(np.diag([-1.0, -1.0, 1.0])) == "RAS"
    assert axis_codes(CASES["coronal"]) == "LIP"
    assert axis_codes(None) is None
    vol = load_volume(write_mha(tmp_path, _array(), SPACING, ORIGIN, CASES["oblique"]))
    text = format_description(vol)
    assert "orientation : " in text and "oblique" in text and "LPS" in text
    assert "oblique" not in orientation_text(Volume(_array(), direction=np.eye(3)))


@pytest.mark.parametrize("case", ["z-top-down", "oblique-flipped", "RAS-storage"])
def test_right_handed_keeps_every_voxel_where_it_was(tmp_path, case):
    d = CASES[case]
    vol = load_volume(write_nrrd(tmp_path, _array(), SPACING, ORIGIN, d))
    rh = right_handed(vol)
    assert np.linalg.det(rh.direction_matrix) > 0
    if np.linalg.det(d) > 0:
        assert rh is vol
        return
    assert rh.meta["index_x_reversed"]
    # every voxel value sits at the same LPS point before and after
    k, j, i = np.mgrid[0:NZ, 0:NY, 0:NX]
    idx = np.stack([i.ravel(), j.ravel(), k.ravel(), np.ones(i.size)])
    p_old = (vol.affine @ idx)[:3]
    idx_new = idx.copy()
    idx_new[0] = NX - 1 - idx[0]
    p_new = (rh.affine @ idx_new)[:3]
    np.testing.assert_allclose(p_old, p_new, atol=1e-9)
    assert np.array_equal(rh.data[k, j, NX - 1 - i], vol.data[k, j, i])


def test_nifti_without_qform_or_sform_is_unknown(tmp_path):
    import nibabel as nib

    img = nib.Nifti1Image(_array().transpose(2, 1, 0), np.diag([*SPACING, 1.0]))
    img.set_qform(None, code=0)
    img.set_sform(None, code=0)
    nib.save(img, str(tmp_path / "u.nii"))
    vol = load_volume(tmp_path / "u.nii")
    assert vol.direction is None and vol.spacing == pytest.approx(SPACING)
    assert np.array_equal(vol.data, _array())


def test_vti_extent_not_starting_at_zero_moves_the_origin(tmp_path):
    """Index 0 of the Volume is the extent's first point: origin + D·(x0, y0, z0)·spacing."""
    arr = _array()
    vals = " ".join(str(v) for v in arr.ravel())
    ext = f"2 {NX + 1} 0 {NY - 1} 1 {NZ}"
    (tmp_path / "e.vti").write_text(
        '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian">'
        f'<ImageData WholeExtent="{ext}" Origin="1 1 1" Spacing="2 3 4" '
        'Direction="0 -1 0 1 0 0 0 0 1">'
        f'<Piece Extent="{ext}"><PointData><DataArray type="Int16" Name="a" format="ascii">'
        f"{vals}</DataArray></PointData></Piece></ImageData></VTKFile>"
    )
    vol = load_volume(tmp_path / "e.vti")
    assert np.array_equal(vol.data, arr)
    # D (row-major) maps index x to +y and index y to -x: (2·2, 0, 1·4) -> (0, 4, 4)
    assert vol.origin == pytest.approx((1.0, 5.0, 5.0))
    np.testing.assert_allclose(vol.direction_matrix, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
