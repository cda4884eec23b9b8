"""Writers of one volume with a known LPS transform in every oriented format (tests only).

Each ``write_*(folder, arr_zyx, spacing, origin, D)`` writes ``arr_zyx`` (``[z, y, x]``)
with voxel-to-LPS map ``P = origin + D · diag(spacing) · (i, j, k)`` using the format's own
library (nibabel, pynrrd, SimpleITK, pydicom) or, for ``.vti``, the XML VTK writes; the
reader under test must give back exactly that transform.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

LPS_TO_RAS = np.diag([-1.0, -1.0, 1.0])


def rotation(ax: float = 0.0, ay: float = 0.0, az: float = 0.0) -> np.ndarray:
    """R = Rz(az) · Ry(ay) · Rx(ax), degrees."""
    a, b, c = (math.radians(v) for v in (ax, ay, az))
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return rz @ ry @ rx


def write_nifti(folder: Path, arr, spacing, origin, d, name: str = "v.nii.gz") -> Path:
    import nibabel as nib

    aff = np.eye(4)
    aff[:3, :3] = LPS_TO_RAS @ (np.asarray(d) * np.asarray(spacing)[None, :])
    aff[:3, 3] = LPS_TO_RAS @ np.asarray(origin)
    img = nib.Nifti1Image(np.asarray(arr).transpose(2, 1, 0), aff)
    img.header.set_xyzt_units("mm")
    p = folder / name
    nib.save(img, str(p))
    return p


def write_nrrd(
    folder: Path, arr, spacing, origin, d, name: str = "v.nrrd", space: str = "LPS"
) -> Path:
    import nrrd

    flip = np.eye(3) if space == "LPS" else LPS_TO_RAS
    vecs = flip @ (np.asarray(d) * np.asarray(spacing)[None, :])  # columns = axis vectors
    header = {
        "space": "left-posterior-superior" if space == "LPS" else "right-anterior-superior",
        "space directions": vecs.T,  # one row per axis
        "space origin": flip @ np.asarray(origin, dtype=float),
        "kinds": ["domain"] * 3,
        "encoding": "raw",
    }
    p = folder / name
    nrrd.write(str(p), np.asarray(arr), header, index_order="C")
    return p


def write_mha(folder: Path, arr, spacing, origin, d, name: str = "v.mha") -> Path:
    import SimpleITK as sitk

    img = sitk.GetImageFromArray(np.asarray(arr))
    img.SetSpacing([float(s) for s in spacing])
    img.SetOrigin([float(o) for o in origin])
    img.SetDirection([float(v) for v in np.asarray(d).reshape(-1)])
    p = folder / name
    sitk.WriteImage(img, str(p))
    return p


def write_vti(
    folder: Path, arr, spacing, origin, d, name: str = "v.vti", *, direction: bool = True
) -> Path:
    """Appended raw, uncompressed, little-endian, UInt32 header (VTK's XML layout)."""
    a = np.ascontiguousarray(arr)
    nz, ny, nx = a.shape
    dt = {"u1": "UInt8", "i2": "Int16", "u2": "UInt16", "f4": "Float32"}[a.dtype.str[1:]]
    blob = np.uint32(a.nbytes).tobytes() + a.astype(a.dtype.newbyteorder("<")).tobytes()
    dirattr = (
        ' Direction="' + " ".join(f"{v:.17g}" for v in np.asarray(d).reshape(-1)) + '"'
        if direction
        else ""
    )
    xml = (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt32">\n'
        f'  <ImageData WholeExtent="0 {nx - 1} 0 {ny - 1} 0 {nz - 1}" '
        f'Origin="{" ".join(f"{v:.17g}" for v in origin)}" '
        f'Spacing="{" ".join(f"{v:.17g}" for v in spacing)}"{dirattr}>\n'
        f'    <Piece Extent="0 {nx - 1} 0 {ny - 1} 0 {nz - 1}">\n'
        '      <PointData Scalars="values">\n'
        f'        <DataArray type="{dt}" Name="values" format="appended" offset="0"/>\n'
        "      </PointData>\n      <CellData/>\n    </Piece>\n  </ImageData>\n"
        '  <AppendedData encoding="raw">\n   _'
    ).encode()
    p = folder / name
    p.write_bytes(xml + blob + b"\n  </AppendedData>\n</VTKFile>\n")
    return p


def write_dicom(folder: Path, arr, spacing, origin, d, name: str = "dicom") -> Path:
    """One CT slice per k: IOP = the first two columns of D, IPP = origin + k·dz·D[:, 2]
    (D must be a rotation, as in DICOM n = r × c)."""
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian, generate_uid

    dd = np.asarray(d, dtype=float)
    assert np.allclose(np.cross(dd[:, 0], dd[:, 1]), dd[:, 2]), "DICOM needs n = r x c"
    out = folder / name
    out.mkdir()
    series = generate_uid()
    a = np.asarray(arr).astype(np.int16)
    for k in range(a.shape[0]):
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
        ds.SeriesDescription = "oriented"
        ds.Rows, ds.Columns = a.shape[1], a.shape[2]
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.BitsAllocated = ds.BitsStored = 16
        ds.HighBit = 15
        ds.PixelRepresentation = 1
        ds.ImageOrientationPatient = [f"{v:.6f}" for v in (*dd[:, 0], *dd[:, 1])]
        ipp = np.asarray(origin) + k * spacing[2] * dd[:, 2]
        ds.ImagePositionPatient = [f"{v:.6f}" for v in ipp]
        ds.PixelSpacing = [spacing[1], spacing[0]]  # row spacing (dy), column spacing (dx)
        ds.InstanceNumber = k + 1
        ds.RescaleSlope, ds.RescaleIntercept = 1, 0
        ds.PixelData = a[k].tobytes()
        ds.save_as(out / f"IM{k:04d}.dcm", enforce_file_format=True)
    return out


WRITERS = {
    "nifti": write_nifti,
    "nrrd": write_nrrd,
    "nrrd-ras": lambda f, *a: write_nrrd(f, *a, name="ras.nrrd", space="RAS"),
    "metaimage": write_mha,
    "vti": write_vti,
    "dicom": write_dicom,
}
