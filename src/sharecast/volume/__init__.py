"""Volumes: the :class:`Volume` type, readers for real formats, phantoms, summaries.

``load_volume(path, **opts)`` reads raw / gzip'd raw (with sidecar or file-name
geometry), NRRD, NIfTI, DICOM series and multi-frame files, ``.npy``/``.npz`` and legacy
VTK STRUCTURED_POINTS into one :class:`Volume` (``data[z, y, x]``, spacing/origin in
x, y, z order). Errors are the tree in :mod:`sharecast.volume.errors`.
"""

from ._types import Volume
from .describe import describe, format_description
from .dicom_io import read_dicom
from .errors import (
    DicomSeriesError,
    HeaderError,
    MissingMetadataError,
    SizeMismatchError,
    TruncatedFileError,
    UnknownDtypeError,
    UnsupportedFormatError,
    VolumeFormatError,
)
from .load import READERS, detect_format, load_volume
from .nifti_io import read_nifti
from .nrrd_io import read_nrrd
from .numpy_io import read_npy, read_npz
from .phantom import LESION_RANGE, shepp_logan_phantom
from .raw import parse_raw_name, read_raw
from .vtk_io import read_vtk

__all__ = [
    "LESION_RANGE",
    "READERS",
    "DicomSeriesError",
    "HeaderError",
    "MissingMetadataError",
    "SizeMismatchError",
    "TruncatedFileError",
    "UnknownDtypeError",
    "UnsupportedFormatError",
    "Volume",
    "VolumeFormatError",
    "describe",
    "detect_format",
    "format_description",
    "load_volume",
    "parse_raw_name",
    "read_dicom",
    "read_nifti",
    "read_npy",
    "read_npz",
    "read_nrrd",
    "read_raw",
    "read_vtk",
    "shepp_logan_phantom",
]
