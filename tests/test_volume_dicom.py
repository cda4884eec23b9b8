"""DICOM series written with pydicom: ordering, spacing, rescale, multi-frame, and failures.

Every series is written in a shuffled file order with InstanceNumbers that contradict
the slice positions, so only ordering by ImagePositionPatient projected on the slice
normal gives the expected stack.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sharecast.volume import DicomSeriesError, load_volume
from sharecast.volume.dicom_io import read_dicom
from sharecast.volume.errors import NonUniformSpacingWarning
from sharecast.volume.load import detect_format

pydicom = pytest.importorskip("pydicom")
from pydicom.dataset import Dataset, FileMetaDataset  # noqa: E402
from pydicom.sequence import Sequence  # noqa: E402
from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian, generate_uid  # noqa: E402

ROWS, COLS = 4, 6


def _pixels(k: int) -> np.ndarray:
    """Slice k: value 1000 k + 10 row + col (int16)."""
    r, c = np.mgrid[0:ROWS, 0:COLS]
    return (1000 * k + 10 * r + c - 500).astype(np.int16)


def _dataset(pixels: np.ndarray, *, series: str, **tags) -> Dataset:
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = CTImageStorage
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = CTImageStorage
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.Modality = "CT"
    ds.SeriesInstanceUID = series
    ds.SeriesDescription = "test"
    ds.PatientName = "Secret^Patient"
    ds.Rows, ds.Columns = pixels.shape[-2:]
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = ds.BitsStored = 16
    ds.HighBit = 15
    ds.PixelRepresentation = 1 if pixels.dtype.kind == "i" else 0
    for k, v in tags.items():
        setattr(ds, k, v)
    ds.PixelData = pixels.tobytes()
    return ds


def _write_series(
    folder,
    positions,
    *,
    iop=(1, 0, 0, 0, 1, 0),
    slope=1.0,
    intercept=0.0,
    with_ipp=True,
    series=None,
    thickness=None,
    dtype=np.int16,
):
    """Write one slice per position, in shuffled file order, InstanceNumber reversed."""
    folder.mkdir(exist_ok=True)
    series = series or generate_uid()
    order = np.random.default_rng(7).permutation(len(positions))
    for f, k in enumerate(order):
        tags = dict(
            ImageOrientationPatient=list(iop),
            PixelSpacing=[0.8, 0.6],
            RescaleSlope=slope,
            RescaleIntercept=intercept,
            InstanceNumber=len(positions) - int(k),
        )
        if with_ipp:
            tags["ImagePositionPatient"] = [float(v) for v in positions[k]]
        if thickness is not None:
            tags["SliceThickness"] = thickness
        shift = 500 if np.dtype(dtype).kind == "u" else 0  # unsigned: keep values >= 0
        ds = _dataset((_pixels(int(k)) + shift).astype(dtype), series=series, **tags)
        ds.save_as(folder / f"IM{f:04d}", enforce_file_format=True)
    return series


def test_series_order_spacing_and_float_rescale(tmp_path):
    """Coronal slices: rows along +x, columns along -z, so the normal r x c is +y."""
    iop = (1, 0, 0, 0, 0, -1)
    positions = [(-5.0, 10.0 + 2.5 * k, 40.0) for k in range(5)]
    d = tmp_path / "series"
    _write_series(d, positions, iop=iop, slope=0.5, intercept=-100.0)
    (d / "README.txt").write_text("not dicom")
    assert detect_format(d) == "dicom"
    vol = load_volume(d)
    assert vol.data.shape == (5, ROWS, COLS)
    assert vol.data.dtype == np.float32
    for k in range(5):
        assert np.array_equal(vol.data[k], 0.5 * _pixels(k).astype(np.float32) - 100.0)
    assert vol.spacing == pytest.approx((0.6, 0.8, 2.5))  # dx = PixelSpacing[1]
    assert vol.origin == (-5.0, 10.0, 40.0)
    assert vol.meta["ordered_by"] == "ImagePositionPatient"
    assert vol.meta["units"] == "HU" and vol.meta["modality"] == "CT"
    assert vol.meta["files_skipped"] == 1
    assert np.allclose(np.array(vol.meta["direction"])[:, 2], [0, 1, 0])
    assert "Secret" not in repr(vol.meta)  # no patient identifiers copied


def test_oblique_series_uses_projection_on_normal(tmp_path):
    """Columns tilted 30 deg: the normal is (0, -sin 30, cos 30); step 3 mm along it.

    The z coordinates differ by 3 cos 30 = 2.598 mm, so a reader that used z would be wrong.
    """
    t = math.radians(30)
    c = (0.0, math.cos(t), math.sin(t))
    n = np.array([0.0, -math.sin(t), math.cos(t)])
    positions = [tuple(np.array([1.0, 2.0, 3.0]) + 3.0 * k * n) for k in range(4)]
    _write_series(tmp_path / "obl", positions, iop=(1, 0, 0) + c)
    vol = read_dicom(tmp_path / "obl")
    assert vol.spacing[2] == pytest.approx(3.0)
    for k in range(4):
        assert np.array_equal(vol.data[k], _pixels(k))
    assert vol.data.dtype == np.int16


def test_integer_rescale_gives_exact_int16_hu(tmp_path):
    positions = [(0.0, 0.0, -1.0 * k) for k in range(3)]  # descending z on purpose
    _write_series(tmp_path / "ct", positions, slope=1, intercept=-1024, dtype=np.uint16)
    vol = read_dicom(tmp_path / "ct")
    assert vol.data.dtype == np.int16
    # sorted by increasing position: the last written position (z = -2) comes first
    for idx, k in enumerate((2, 1, 0)):
        assert np.array_equal(vol.data[idx], _pixels(k).astype(np.int64) + 500 - 1024)
    assert vol.origin == (0.0, 0.0, -2.0)


def test_fallback_to_instance_number_and_slice_thickness(tmp_path):
    positions = [(0.0, 0.0, float(k)) for k in range(4)]
    _write_series(tmp_path / "noipp", positions, with_ipp=False, thickness=1.25)
    vol = read_dicom(tmp_path / "noipp")
    assert vol.meta["ordered_by"] == "InstanceNumber"
    assert vol.spacing[2] == 1.25
    for idx in range(4):  # InstanceNumber = 4 - k, so InstanceNumber order is k = 3, 2, 1, 0
        assert np.array_equal(vol.data[idx], _pixels(3 - idx))


def test_single_slice_path_reads_its_series(tmp_path):
    _write_series(tmp_path / "s", [(0.0, 0.0, 2.0 * k) for k in range(3)])
    one = sorted((tmp_path / "s").iterdir())[0]
    assert detect_format(one) == "dicom"
    vol = load_volume(one)
    assert vol.data.shape == (3, ROWS, COLS) and vol.spacing[2] == pytest.approx(2.0)


def test_several_series_need_series_uid(tmp_path):
    d = tmp_path / "mixed"
    a = _write_series(d, [(0.0, 0.0, float(k)) for k in range(3)])
    for f in list(d.iterdir()):
        f.rename(d / ("a_" + f.name))
    _write_series(d, [(0.0, 0.0, float(k)) for k in range(2)])
    with pytest.raises(DicomSeriesError, match="several series"):
        read_dicom(d)
    assert read_dicom(d, series_uid=a).data.shape[0] == 3


def test_missing_slice_and_duplicate_positions(tmp_path):
    _write_series(tmp_path / "gap", [(0.0, 0.0, z) for z in (0.0, 1.0, 2.0, 4.0, 5.0)])
    with pytest.raises(DicomSeriesError, match="non-uniform slice spacing"):
        read_dicom(tmp_path / "gap")
    with pytest.warns(NonUniformSpacingWarning, match="resampled linearly to 6 slices"):
        vol = read_dicom(tmp_path / "gap", allow_nonuniform=True)
    # resampled to the median step (1 mm) from z = 0 to 5: the missing z = 3 is the mean of
    # its neighbours (slices k = 2 and 3, values 1000 k + ...), the others are the originals
    assert vol.spacing[2] == pytest.approx(1.0)
    assert vol.data.shape == (6, ROWS, COLS)
    assert vol.meta["slice_positions"] == [0.0, 1.0, 2.0, 4.0, 5.0]
    assert vol.meta["resampled"]["slices_out"] == 6
    for z, k in ((0, 0), (1, 1), (2, 2), (4, 3), (5, 4)):
        assert np.array_equal(vol.data[z], _pixels(k))
    assert np.array_equal(vol.data[3], _pixels(2) + 500)
    _write_series(tmp_path / "dup", [(0.0, 0.0, z) for z in (0.0, 1.0, 1.0)])
    with pytest.raises(DicomSeriesError, match="share one"):
        read_dicom(tmp_path / "dup")


def test_folder_without_dicom_files(tmp_path):
    d = tmp_path / "empty"
    d.mkdir()
    (d / "notes.txt").write_text("hello")
    (d / "fake.dcm").write_bytes(b"\0" * 300)
    with pytest.raises(DicomSeriesError, match="no DICOM image files") as e:
        load_volume(d)
    assert "empty" in str(e.value) and "2 files" in str(e.value)


def test_multiframe_file_with_functional_groups(tmp_path):
    """Frames stored out of order; positions per frame, spacing/rescale in shared groups."""
    stored = [2, 0, 3, 1]
    frames = np.stack([_pixels(k) for k in stored])
    ds = _dataset(frames, series=generate_uid(), NumberOfFrames=len(stored))
    shared = Dataset()
    pm, po, pv = Dataset(), Dataset(), Dataset()
    pm.PixelSpacing = [0.9, 0.7]
    pm.SliceThickness = 1.5
    po.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    pv.RescaleSlope, pv.RescaleIntercept, pv.RescaleType = 2, 10, "HU"
    shared.PixelMeasuresSequence = Sequence([pm])
    shared.PlaneOrientationSequence = Sequence([po])
    shared.PixelValueTransformationSequence = Sequence([pv])
    ds.SharedFunctionalGroupsSequence = Sequence([shared])
    per = []
    for k in stored:
        fg, pp = Dataset(), Dataset()
        pp.ImagePositionPatient = [0.0, 0.0, 1.5 * k - 3.0]
        fg.PlanePositionSequence = Sequence([pp])
        per.append(fg)
    ds.PerFrameFunctionalGroupsSequence = Sequence(per)
    p = tmp_path / "multi.dcm"
    ds.save_as(p, enforce_file_format=True)
    vol = load_volume(p)
    assert vol.data.shape == (4, ROWS, COLS)
    for k in range(4):
        assert np.array_equal(vol.data[k], 2 * _pixels(k).astype(np.int64) + 10)
    assert vol.spacing == pytest.approx((0.7, 0.9, 1.5))
    assert vol.origin == (0.0, 0.0, -3.0)


def test_cli_series_uid_and_allow_nonuniform(tmp_path, capsys):
    """The flags the DICOM messages name exist on the command line and reach the reader."""
    from sharecast.cli import main

    d = tmp_path / "mixed"
    a = _write_series(d, [(0.0, 0.0, float(k)) for k in range(3)])
    for f in list(d.iterdir()):
        f.rename(d / ("a_" + f.name))
    _write_series(d, [(0.0, 0.0, float(k)) for k in range(2)])
    assert main(["info", str(d)]) == 2
    assert "--series-uid UID" in capsys.readouterr().err
    assert main(["info", str(d), "--series-uid", a]) == 0
    assert f"{COLS} x {ROWS} x 3" in capsys.readouterr().out

    _write_series(tmp_path / "gap", [(0.0, 0.0, z) for z in (0.0, 1.0, 2.0, 4.0, 5.0)])
    assert main(["info", str(tmp_path / "gap")]) == 2
    assert "--allow-nonuniform" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "gap"), "--allow-nonuniform"]) == 0
    # resampled to uniform spacing: z = 0, 1, 2, 4, 5 become 6 slices at 1 mm
    assert f"{COLS} x {ROWS} x 6" in capsys.readouterr().out
