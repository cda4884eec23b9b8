"""Every failure raises a specific VolumeFormatError subclass naming the file and the mismatch."""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest

from sharecast.volume import (
    HeaderError,
    MissingMetadataError,
    SizeMismatchError,
    TruncatedFileError,
    UnknownDtypeError,
    UnsupportedFormatError,
    VolumeFormatError,
    load_volume,
)
from sharecast.volume.raw import read_raw


def _raises(cls, path, *args, match=None, **kw):
    with pytest.raises(cls, match=match) as e:
        load_volume(path, *args, **kw)
    assert isinstance(e.value, VolumeFormatError) and isinstance(e.value, ValueError)
    assert path.name in str(e.value)
    return e.value


def test_truncated_raw(tmp_path):
    p = tmp_path / "t_4x4x4_uint16_le.raw"
    p.write_bytes(b"\0" * (4 * 4 * 4 * 2 - 3))
    e = _raises(TruncatedFileError, p)
    assert e.expected == "128 bytes" and e.found == "125 bytes"


def test_raw_too_long_suggests_header_bytes(tmp_path):
    p = tmp_path / "t_4x4x4_uint8.raw"
    p.write_bytes(b"\0" * (64 + 10))
    e = _raises(SizeMismatchError, p, match="header_bytes=10")
    assert not isinstance(e, TruncatedFileError)
    assert load_volume(p, header_bytes=10).dims == (4, 4, 4)


def test_dims_mismatch_from_keywords(tmp_path):
    p = tmp_path / "v.raw"
    p.write_bytes(b"\0" * 1000)
    e = _raises(SizeMismatchError, p, dims=(10, 10, 11), dtype="uint8")
    assert "1100" in str(e) and "1000" in str(e)


def test_truncated_gzip_raw(tmp_path):
    p = tmp_path / "t_8x8x8_uint8.raw.gz"
    p.write_bytes(gzip.compress(bytes(range(256)) * 2)[:-12])
    _raises(TruncatedFileError, p, match="gzip")


def test_unknown_dtype_string(tmp_path):
    p = tmp_path / "v.raw"
    p.write_bytes(b"\0" * 8)
    e = _raises(UnknownDtypeError, p, dims=(2, 2, 2), dtype="uint12")
    assert "'uint12'" in str(e) and "uint16" in str(e)


def test_endianness_conflict_and_bad_endian(tmp_path):
    p = tmp_path / "v.raw"
    p.write_bytes(b"\0" * 16)
    _raises(HeaderError, p, dims=(2, 2, 2), dtype=">u2", endian="little", match="disagree")
    _raises(HeaderError, p, dims=(2, 2, 2), dtype="u2", endian="middle", match="endianness")


def test_raw_without_dims(tmp_path):
    p = tmp_path / "anon.raw"
    p.write_bytes(b"\0" * 8)
    e = _raises(MissingMetadataError, p, match="dims and dtype")
    assert "anon.raw.json" in str(e)


def test_bad_sidecars(tmp_path):
    p = tmp_path / "v.raw"
    p.write_bytes(b"\0" * 8)
    side = tmp_path / "v.raw.json"
    side.write_text("{not json")
    with pytest.raises(HeaderError, match="not valid JSON") as e:
        read_raw(p)
    assert "v.raw.json" in str(e.value)
    side.write_text(json.dumps({"dims": [2, 2, 2], "dtype": "uint8", "spcing": [1, 1, 1]}))
    with pytest.raises(HeaderError, match="unknown sidecar keys"):
        read_raw(p)
    side.write_text(json.dumps({"dims": [2, 2], "dtype": "uint8"}))
    with pytest.raises(HeaderError, match="invalid dims"):
        read_raw(p)
    side.write_text(json.dumps({"dims": [2, 2, 2], "dtype": "uint8", "spacing": [1, 0, 1]}))
    with pytest.raises(HeaderError, match="invalid spacing"):
        read_raw(p)


def test_unknown_extension(tmp_path):
    p = tmp_path / "scan.xyz"
    p.write_bytes(b"hello world")
    e = _raises(UnsupportedFormatError, p, match="unknown volume format")
    assert "'.xyz'" in str(e)
    _raises(UnsupportedFormatError, p, format="mha", match="unknown format name")


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_volume(tmp_path / "nope.raw")


def test_corrupt_nrrd_header(tmp_path):
    p = tmp_path / "bad.nrrd"
    p.write_bytes(
        b"NRRD0004\ntype: int16\ndimension: 3\nsizes: 2 2 x\nencoding: raw\n\n" + b"\0" * 16
    )
    _raises(HeaderError, p, match="corrupt NRRD header")
    q = tmp_path / "nomagic.nrrd"
    q.write_bytes(b"NRRX0004\ntype: int16\n\n")
    _raises(HeaderError, q, match="bad magic")
    r = tmp_path / "nosizes.nrrd"
    r.write_bytes(b"NRRD0004\ntype: int16\ndimension: 3\nencoding: raw\n\n")
    _raises(HeaderError, r)


def test_truncated_nrrd_and_vector_nrrd(tmp_path):
    import nrrd

    p = tmp_path / "t.nrrd"
    nrrd.write(str(p), np.zeros((4, 3, 2), np.int16), {"encoding": "raw"}, index_order="C")
    blob = p.read_bytes()
    p.write_bytes(blob[:-6])
    _raises(TruncatedFileError, p)
    q = tmp_path / "vec.nrrd"
    nrrd.write(
        str(q),
        np.zeros((3, 4, 4, 4), np.float32),
        {"kinds": ["vector", "domain", "domain", "domain"]},
        index_order="F",
    )
    _raises(UnsupportedFormatError, q, match="multi-component")


def test_truncated_and_bad_nifti(tmp_path):
    import nibabel as nib

    p = tmp_path / "t.nii"
    nib.save(nib.Nifti1Image(np.zeros((4, 4, 4), np.int16), np.eye(4)), str(p))
    p.write_bytes(p.read_bytes()[:-10])
    _raises(TruncatedFileError, p)
    q = tmp_path / "t.nii.gz"
    nib.save(nib.Nifti1Image(np.zeros((8, 8, 8), np.float32), np.eye(4)), str(q))
    q.write_bytes(q.read_bytes()[:-10])
    _raises(TruncatedFileError, q)
    r = tmp_path / "bad.nii"
    r.write_bytes(b"\0" * 400)
    _raises(HeaderError, r)
    s = tmp_path / "4d.nii"
    nib.save(nib.Nifti1Image(np.zeros((4, 4, 4, 2), np.int16), np.eye(4)), str(s))
    _raises(UnsupportedFormatError, s, match="single 3-D volume")


def test_vtk_errors(tmp_path):
    head = (
        b"# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\n"
        b"DIMENSIONS 4 4 4\nSPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 64\n"
    )
    p = tmp_path / "short.vtk"
    p.write_bytes(head + b"SCALARS s short\nLOOKUP_TABLE default\n" + b"\0" * 100)
    e = _raises(TruncatedFileError, p)
    assert "128 bytes" in str(e) and "100 bytes" in str(e)
    q = tmp_path / "grid.vtk"
    q.write_bytes(b"# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n")
    _raises(UnsupportedFormatError, q, match="STRUCTURED_POINTS")
    r = tmp_path / "type.vtk"
    r.write_bytes(head + b"SCALARS s bit\n" + b"\0" * 8)
    _raises(UnknownDtypeError, r)
    s = tmp_path / "count.vtk"
    s.write_bytes(head.replace(b"POINT_DATA 64", b"POINT_DATA 63") + b"SCALARS s char\n")
    _raises(HeaderError, s, match="POINT_DATA count")
    t = tmp_path / "ascii.vtk"
    t.write_bytes(head.replace(b"BINARY", b"ASCII") + b"SCALARS s float\n1 2 3\n")
    _raises(TruncatedFileError, t, match="ASCII")


def test_numpy_errors(tmp_path):
    p = tmp_path / "t.npy"
    np.save(p, np.zeros((8, 8, 8)))
    p.write_bytes(p.read_bytes()[:-100])
    _raises(TruncatedFileError, p)
    q = tmp_path / "2d.npy"
    np.save(q, np.zeros((8, 8)))
    _raises(UnsupportedFormatError, q, match="not 3-D")
    r = tmp_path / "obj.npy"
    np.save(r, np.array([[[None]]], dtype=object), allow_pickle=True)
    _raises(UnsupportedFormatError, r, match="pickle")
    s = tmp_path / "two.npz"
    np.savez(s, a=np.zeros((2, 2, 2)), b=np.ones((2, 2, 2)))
    _raises(HeaderError, s, match="which array")
    t = tmp_path / "cut.npz"
    np.savez(t, data=np.zeros((8, 8, 8)))
    t.write_bytes(t.read_bytes()[:200])
    _raises(TruncatedFileError, t)


def test_unknown_nrrd_type(tmp_path):
    p = tmp_path / "ty.nrrd"
    p.write_bytes(
        b"NRRD0004\ntype: int12\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n" + b"\0" * 16
    )
    e = _raises(UnknownDtypeError, p)
    assert "'int12'" in str(e)


def test_gzipped_nifti_with_wrong_name(tmp_path):
    import nibabel as nib

    good = tmp_path / "v.nii.gz"
    nib.save(nib.Nifti1Image(np.zeros((4, 4, 4), np.int16), np.eye(4)), str(good))
    bad = tmp_path / "v.raw.gz"
    bad.write_bytes(good.read_bytes())
    _raises(UnsupportedFormatError, bad, match="must be named")
