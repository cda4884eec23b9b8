"""``read_dicom(..., lazy=True)``: a series decoded slice by slice, equal to the whole read
(values, type, orientation, rescale), and the streamed ``share`` on it."""

from __future__ import annotations

import numpy as np
import pytest

from sharecast.classify import classify, classify_slabs, opacity_u8
from sharecast.schemes.stream import classified_slabs
from sharecast.volume import load_volume
from sharecast.volume.dicom_io import read_dicom
from sharecast.volume.dicom_lazy import LazyDicomSlices
from sharecast.volume.orientation import right_handed

pydicom = pytest.importorskip("pydicom")
from pydicom.dataset import Dataset, FileMetaDataset  # noqa: E402
from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian, generate_uid  # noqa: E402

NZ, ROWS, COLS = 21, 18, 26


def _ct_slice(k: int) -> np.ndarray:
    """Stored values of slice k (uint16, 0..~2000): a ball of tissue and bone in air."""
    r, c = np.mgrid[0:ROWS, 0:COLS]
    d = np.sqrt(
        ((r - ROWS / 2) / ROWS) ** 2 + ((c - COLS / 3) / COLS) ** 2 + ((k - NZ / 2) / NZ) ** 2
    )
    v = np.where(d < 0.35, 1064, 24) + np.where(d < 0.18, 900, 0) + (7 * r + 3 * c + k) % 17
    return v.astype(np.uint16)


def _write(folder, *, iop, per_slice=False):
    folder.mkdir()
    series = generate_uid()
    n = np.cross(np.array(iop[:3], float), np.array(iop[3:], float))
    for f, k in enumerate(np.random.default_rng(3).permutation(NZ)):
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
        ds.Rows, ds.Columns = ROWS, COLS
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.BitsAllocated = ds.BitsStored = 16
        ds.HighBit = 15
        ds.PixelRepresentation = 0
        ds.ImageOrientationPatient = list(iop)
        ds.PixelSpacing = [0.7, 0.5]
        ds.ImagePositionPatient = [float(v) for v in (np.array([3.0, -2.0, 9.0]) + 1.25 * k * n)]
        ds.InstanceNumber = int(k) + 1
        ds.RescaleSlope = 1 + (int(k) % 2) if per_slice else 1
        ds.RescaleIntercept = -1024
        ds.PixelData = _ct_slice(int(k)).tobytes()
        ds.save_as(folder / f"IM{f:04d}", enforce_file_format=True)


@pytest.mark.parametrize(
    ("iop", "per_slice"),
    [((1, 0, 0, 0, 1, 0), False), ((-1, 0, 0, 0, 1, 0), False), ((1, 0, 0, 0, 0, -1), True)],
)
def test_lazy_dicom_slabs_equal_the_whole_read(tmp_path, monkeypatch, iop, per_slice) -> None:
    import sharecast.volume.dicom_lazy as dl

    d = tmp_path / "series"
    _write(d, iop=iop, per_slice=per_slice)
    whole = read_dicom(d)
    lazy = load_volume(d, lazy=True)
    assert isinstance(lazy.data, LazyDicomSlices)
    assert lazy.data.shape == whole.data.shape and lazy.data.dtype == whole.data.dtype
    assert (lazy.spacing, lazy.origin, lazy.direction) == (
        whole.spacing,
        whole.origin,
        whole.direction,
    )
    assert {k: v for k, v in lazy.meta.items() if k != "lazy"} == whole.meta
    np.testing.assert_array_equal(np.asarray(lazy.data), whole.data)
    decoded: list[object] = []
    real = dl._decode
    monkeypatch.setattr(dl, "_decode", lambda ds: decoded.append(ds) or real(ds))
    for z0, z1 in ((0, 4), (4, 11), (11, NZ), (5, 5)):
        decoded.clear()
        slab = lazy.data[z0:z1]
        assert len(decoded) == z1 - z0  # only the slices the slab needs
        assert slab.dtype == whole.data.dtype
        np.testing.assert_array_equal(slab, whole.data[z0:z1])
    np.testing.assert_array_equal(lazy.data[7], whole.data[7])
    np.testing.assert_array_equal(lazy.data[-1, 2:5, ::3], whole.data[-1, 2:5, ::3])
    np.testing.assert_array_equal(lazy.data[2:9:3, :, 1], whole.data[2:9:3, :, 1])
    # the orientation the renderer needs: index x reversed for a left-handed frame
    rw, rl = right_handed(whole), right_handed(lazy)
    assert isinstance(rl.data, LazyDicomSlices)
    assert (rl.origin, rl.direction, rl.meta.get("index_x_reversed")) == (
        rw.origin,
        rw.direction,
        rw.meta.get("index_x_reversed"),
    )
    np.testing.assert_array_equal(rl.data[3:8], rw.data[3:8])
    # the streamed classification on it equals the whole-volume one
    monkeypatch.setattr(dl, "_decode", real)
    ref = classify(rw, "ct-bone")
    rows = list(classified_slabs(classify_slabs(rl, "ct-bone"), 8, sub_planes=3))
    np.testing.assert_array_equal(np.concatenate([r.secrets for r in rows]), ref.rgb)
    np.testing.assert_array_equal(np.concatenate([r.alpha_u8 for r in rows]), opacity_u8(ref.alpha))


def test_share_command_streams_a_dicom_series(tmp_path) -> None:
    from sharecast.cli import main
    from sharecast.schemes import files as share_files

    d = tmp_path / "series"
    _write(d, iop=(-1, 0, 0, 0, 1, 0))
    for mode in ("dense", "streamed"):
        extra = ["--dense"] if mode == "dense" else []
        args = ["share", str(d), "-o", str(tmp_path / mode), "--brick-size", "16", *extra]
        assert main(args) == 0
    a = share_files.read_volume(tmp_path / "dense" / "share_2" / "share.bin")
    b = share_files.read_volume(tmp_path / "streamed" / "share_2" / "share.bin")
    assert a.shape == b.shape == (NZ, ROWS, COLS)
    assert (a.origin, a.spacing) == (b.origin, b.spacing)
    np.testing.assert_array_equal(opacity_u8(b.alpha), opacity_u8(a.alpha))
    assert opacity_u8(b.alpha).any()
