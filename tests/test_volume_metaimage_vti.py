"""The MetaImage (SimpleITK) and VTK XML ImageData readers: encodings, detection, errors.

VTI files are written by VTK itself (``vtkXMLImageDataWriter``) in every encoding when VTK
is installed (the ``bench`` extra), else by the test's own writer (appended raw) only.
"""

from __future__ import annotations

import base64
import zlib

import numpy as np
import pytest
from oriented_files import rotation, write_vti

from sharecast.volume import HeaderError, UnsupportedFormatError, load_volume
from sharecast.volume.load import detect_format

NX, NY, NZ = 9, 6, 5


def _array(dtype="int16") -> np.ndarray:
    k, j, i = np.mgrid[0:NZ, 0:NY, 0:NX]
    return (50 * k + 7 * j + i).astype(dtype)


# ---------------------------------------------------------------- MetaImage
@pytest.mark.parametrize(
    "name,compress,dtype",
    [
        ("a.mha", False, "int16"),
        ("b.mha", True, "float32"),
        ("c.mhd", False, "uint16"),
        ("d.mhd", True, "uint8"),
    ],
)
def test_metaimage_round_trip(tmp_path, name, compress, dtype):
    sitk = pytest.importorskip("SimpleITK")
    arr = _array(dtype)
    img = sitk.GetImageFromArray(arr)
    img.SetSpacing((0.5, 0.25, 3.0))
    img.SetOrigin((1.0, -2.0, 3.5))
    d = rotation(10, 20, 30)
    img.SetDirection(d.reshape(-1).tolist())
    p = tmp_path / name
    sitk.WriteImage(img, str(p), compress)
    assert detect_format(p) == "metaimage"
    vol = load_volume(p)
    assert vol.data.dtype == np.dtype(dtype) and np.array_equal(vol.data, arr)
    assert vol.spacing == (0.5, 0.25, 3.0) and vol.origin == (1.0, -2.0, 3.5)
    np.testing.assert_allclose(vol.direction_matrix, d, atol=1e-12)
    assert vol.meta["format"] == "metaimage"


def test_metaimage_refuses_2d_vector_and_garbage(tmp_path):
    sitk = pytest.importorskip("SimpleITK")
    sitk.WriteImage(sitk.GetImageFromArray(np.zeros((4, 5), np.uint8)), str(tmp_path / "f.mha"))
    with pytest.raises(UnsupportedFormatError, match="not 3-D"):
        load_volume(tmp_path / "f.mha")
    vec = sitk.GetImageFromArray(np.zeros((3, 4, 5, 3), np.uint8), isVector=True)
    sitk.WriteImage(vec, str(tmp_path / "v.mha"))
    with pytest.raises(UnsupportedFormatError, match="multi-component"):
        load_volume(tmp_path / "v.mha")
    (tmp_path / "g.mha").write_text("hello\n")
    with pytest.raises(HeaderError, match="MetaImage"):
        load_volume(tmp_path / "g.mha")
    (tmp_path / "t.mhd").write_text(
        "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_SHORT\n"
        "ElementDataFile = missing.raw\n"
    )
    with pytest.raises(HeaderError, match="unreadable"):
        load_volume(tmp_path / "t.mhd")


# ---------------------------------------------------------------- VTI
def test_vti_own_writer_appended_raw(tmp_path):
    arr = _array("uint16")
    d = rotation(0, 0, 90)
    p = write_vti(tmp_path, arr, (1.5, 2.0, 0.5), (3.0, 4.0, 5.0), d)
    assert detect_format(p) == "vti"
    vol = load_volume(p)
    assert np.array_equal(vol.data, arr) and vol.spacing == (1.5, 2.0, 0.5)
    assert vol.origin == (3.0, 4.0, 5.0)
    np.testing.assert_allclose(vol.direction_matrix, d, atol=1e-12)


def _hand_vti(body_attr: str, data: str, *, root_extra: str = "", appended: bytes = b"") -> bytes:
    head = (
        f'<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" {root_extra}>'
        f'<ImageData WholeExtent="0 {NX - 1} 0 {NY - 1} 0 {NZ - 1}" Origin="0 0 0" '
        'Spacing="1 1 1"><Piece Extent="0 8 0 5 0 4"><PointData Scalars="s">'
        f'<DataArray type="Int16" Name="s" {body_attr}>{data}</DataArray>'
        "</PointData></Piece></ImageData>"
    ).encode()
    if appended:
        return head + b'<AppendedData encoding="raw">_' + appended + b"</AppendedData></VTKFile>"
    return head + b"</VTKFile>"


def test_vti_hand_written_encodings(tmp_path):
    """ASCII, inline base64 (one stream, uncompressed), inline zlib (header and blocks
    encoded separately), UInt64 headers, a big-endian file, and the errors."""
    arr = _array()
    raw = arr.astype("<i2").tobytes()
    cases = {
        "ascii": _hand_vti('format="ascii"', " ".join(str(v) for v in arr.ravel())),
        "b64": _hand_vti(
            'format="binary"',
            base64.b64encode(np.uint32(len(raw)).tobytes() + raw).decode(),
        ),
    }
    half = len(raw) // 2
    blocks = [zlib.compress(raw[:half]), zlib.compress(raw[half:])]
    for htype, hdt in (("UInt32", "<u4"), ("UInt64", "<u8")):
        hdr = np.array([2, half, len(raw) - half, *map(len, blocks)], dtype=hdt).tobytes()
        cases[f"zlib-{htype}"] = _hand_vti(
            'format="binary"',
            base64.b64encode(hdr).decode() + base64.b64encode(b"".join(blocks)).decode(),
            root_extra=f'header_type="{htype}" compressor="vtkZLibDataCompressor"',
        )
    big = arr.astype(">i2").tobytes()
    cases["big-endian-appended"] = _hand_vti(
        'format="appended" offset="0"',
        "",
        appended=np.array([len(big)], dtype=">u4").tobytes() + big,
    ).replace(b"LittleEndian", b"BigEndian")
    for name, blob in cases.items():
        p = tmp_path / f"{name}.vti"
        p.write_bytes(blob)
        vol = load_volume(p)
        assert np.array_equal(vol.data, arr), name
        assert vol.direction is None
    (tmp_path / "lz4.vti").write_bytes(
        cases["b64"].replace(b"byte_order", b'compressor="vtkLZ4DataCompressor" byte_order')
    )
    with pytest.raises(UnsupportedFormatError, match="compressor"):
        load_volume(tmp_path / "lz4.vti")
    (tmp_path / "cut.vti").write_bytes(cases["b64"][:-200])
    with pytest.raises(HeaderError):
        load_volume(tmp_path / "cut.vti")
    (tmp_path / "poly.vti").write_bytes(b'<VTKFile type="PolyData"><PolyData/></VTKFile>')
    with pytest.raises(UnsupportedFormatError, match="ImageData"):
        load_volume(tmp_path / "poly.vti", format="vti")


@pytest.mark.parametrize(
    "mode,compress",
    [("ascii", False)]
    + [(m, c) for m in ("binary", "appended-raw", "appended-base64") for c in (False, True)],
)
def test_vti_matches_vtk_writer(tmp_path, mode, compress):
    """Independent check: files written by VTK's own XML writer, every encoding."""
    vtk_img = pytest.importorskip("vtkmodules.vtkCommonDataModel")
    xml = pytest.importorskip("vtkmodules.vtkIOXML")
    from vtkmodules.util.numpy_support import numpy_to_vtk

    arr = _array("float32") / 3.0
    img = vtk_img.vtkImageData()
    img.SetDimensions(NX, NY, NZ)
    img.SetSpacing(0.5, 0.75, 2.0)
    img.SetOrigin(-1.0, 2.0, 7.0)
    d = rotation(5, -15, 60)
    img.SetDirectionMatrix(d.reshape(-1).tolist())
    scal = numpy_to_vtk(arr.ravel(), deep=True)
    scal.SetName("density")
    img.GetPointData().SetScalars(scal)
    w = xml.vtkXMLImageDataWriter()
    w.SetInputData(img)
    w.SetFileName(str(tmp_path / "v.vti"))
    if mode == "ascii":
        w.SetDataModeToAscii()
    elif mode == "binary":
        w.SetDataModeToBinary()
    else:
        w.SetDataModeToAppended()
        w.SetEncodeAppendedData(mode == "appended-base64")
    if compress:
        w.SetCompressorTypeToZLib()
        w.SetBlockSize(256)  # several blocks
    else:
        w.SetCompressorTypeToNone()
    assert w.Write() == 1
    vol = load_volume(tmp_path / "v.vti")
    if mode == "ascii":
        np.testing.assert_allclose(vol.data, arr, rtol=1e-6)
    else:
        assert np.array_equal(vol.data, arr)
    assert vol.spacing == (0.5, 0.75, 2.0) and vol.origin == (-1.0, 2.0, 7.0)
    np.testing.assert_allclose(vol.direction_matrix, d, atol=1e-9)
    r = xml.vtkXMLImageDataReader()
    r.SetFileName(str(tmp_path / "v.vti"))
    r.Update()
    assert r.GetOutput().GetDimensions() == vol.dims
