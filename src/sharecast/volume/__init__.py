"""Volumes: the :class:`Volume` type, readers for real formats, phantoms, summaries.

``load_volume(path, **opts)`` reads raw / gzip'd raw (with sidecar or file-name
geometry), NRRD, NIfTI, DICOM series and multi-frame files, MetaImage (``.mha``/``.mhd``),
VTK XML ImageData (``.vti``), ``.npy``/``.npz`` and legacy VTK STRUCTURED_POINTS into one
:class:`Volume` (``data[z, y, x]``, spacing/origin in x, y, z order, and the voxel-to-
patient orientation ``direction`` in LPS when the file states one; see :mod:`._types`).
``load_volume(path, lazy=True)`` memory-maps the payload read-only where the format allows
(raw, ``.npy``, uncompressed unscaled NIfTI, raw-encoded NRRD) and decodes a DICOM series
slice by slice on demand (:class:`.dicom_lazy.LazyDicomSlices`), so a streamed reader (the
owner's ``share``) touches one slab at a time; the others are read whole.
Importing this package loads numpy only; each reader imports its third-party parser
(pydicom, nibabel, pynrrd, SimpleITK) when it is first used.

Public API (``__all__``):

* :class:`Volume` — the one volume type;
* :func:`load_volume` — read any supported file or DICOM folder (the per-format readers
  are in :mod:`.raw`, :mod:`.nrrd_io`, :mod:`.nifti_io`, :mod:`.dicom_io`,
  :mod:`.metaimage_io`, :mod:`.vti_io`, :mod:`.numpy_io`, :mod:`.vtk_io`; format
  detection in :mod:`.load`; the series of a DICOM folder: :func:`.dicom_io.list_series`);
* :mod:`.orientation` — axis letters, the ``info`` orientation line, :func:`right_handed`;
* :func:`shepp_logan_phantom` — the embedded 3-D head phantom (:mod:`.phantom`);
* :mod:`.bricks` — :class:`~.bricks.BrickGrid`, how volumes are cut into bricks and which
  bricks are present (public: from the opacity);
* :func:`format_description` — the summary ``sharecast info`` prints (:mod:`.describe`);
* the error tree of :mod:`sharecast.volume.errors`, below :class:`sharecast.SharecastError`:
  :class:`VolumeError`, :class:`VolumeFormatError`, :class:`UnsupportedFormatError`,
  :class:`UnknownDtypeError`, :class:`HeaderError`, :class:`MissingMetadataError`,
  :class:`SizeMismatchError`, :class:`TruncatedFileError`, :class:`DicomSeriesError`,
  :class:`UnsupportedOptionError`; and :class:`NonUniformSpacingWarning`.
"""

from ._types import Volume
from .describe import format_description
from .errors import (
    DicomSeriesError,
    HeaderError,
    MissingMetadataError,
    NonUniformSpacingWarning,
    SizeMismatchError,
    TruncatedFileError,
    UnknownDtypeError,
    UnsupportedFormatError,
    UnsupportedOptionError,
    VolumeError,
    VolumeFormatError,
)
from .load import load_volume
from .phantom import shepp_logan_phantom

__all__ = [
    "DicomSeriesError",
    "HeaderError",
    "MissingMetadataError",
    "NonUniformSpacingWarning",
    "SizeMismatchError",
    "TruncatedFileError",
    "UnknownDtypeError",
    "UnsupportedFormatError",
    "UnsupportedOptionError",
    "Volume",
    "VolumeError",
    "VolumeFormatError",
    "format_description",
    "load_volume",
    "shepp_logan_phantom",
]
