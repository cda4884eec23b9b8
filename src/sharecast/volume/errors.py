"""The one exception tree of :mod:`sharecast.volume`.

Every reader raises one of these (never a bare ``ValueError`` from numpy or a
third-party parser) and every message names the file, what was expected and
what was found. The tree hangs below :class:`sharecast.SharecastError`::

    VolumeError(SharecastError, ValueError)  a volume that cannot be made or read
    ├── VolumeFormatError                    the file cannot be read as a volume
    │   ├── UnsupportedFormatError           format not recognised, or a variant not supported
    │   ├── UnknownDtypeError                a data-type name that no reader knows
    │   ├── HeaderError                      header / sidecar / metadata malformed or inconsistent
    │   │   └── MissingMetadataError         metadata needed to read the file is absent (raw dims)
    │   ├── SizeMismatchError                payload size differs from dims x itemsize
    │   │   └── TruncatedFileError           payload shorter than the header promises
    │   └── DicomSeriesError                 a DICOM folder without a usable, consistent series
    └── UnsupportedOptionError(TypeError)    a reader option the file's format does not take

A missing path raises the built-in :class:`FileNotFoundError`. Because the base
class derives from :class:`ValueError`, ``except ValueError`` keeps working for
callers that do not care about the details.
"""

from __future__ import annotations

import os
from typing import Any

from ..errors import SharecastError


class VolumeError(SharecastError, ValueError):
    """Base of the volume errors: a volume that cannot be made (bad data, spacing,
    phantom size) or read (:class:`VolumeFormatError`)."""


class VolumeFormatError(VolumeError):
    """A file that cannot be read as a volume.

    Attributes:
        path: the file (or folder) concerned, as a string ("" if none).
        problem: what is wrong, in words.
        expected: what the reader expected (``None`` if not applicable).
        found: what it found instead (``None`` if not applicable).
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None,
        problem: str,
        *,
        expected: Any = None,
        found: Any = None,
    ) -> None:
        self.path = "" if path is None else os.fspath(path)
        self.problem = problem
        self.expected = expected
        self.found = found
        msg = f"{self.path}: {problem}" if self.path else problem
        if expected is not None or found is not None:
            msg += f" (expected {expected}, found {found})"
        super().__init__(msg)


class UnsupportedFormatError(VolumeFormatError):
    """The format is not recognised, or this variant of it is not supported."""


class UnknownDtypeError(VolumeFormatError):
    """A data-type name that is not one of the accepted spellings."""


class HeaderError(VolumeFormatError):
    """A header, sidecar or metadata field is malformed or inconsistent."""


class MissingMetadataError(HeaderError):
    """Metadata needed to read the file (e.g. the dims of a raw file) is not available."""


class SizeMismatchError(VolumeFormatError):
    """The payload size differs from what the dims and data type require."""


class TruncatedFileError(SizeMismatchError):
    """The payload is shorter than the header promises."""


class DicomSeriesError(VolumeFormatError):
    """A DICOM folder holds no usable series, several series, or an inconsistent one."""


class UnsupportedOptionError(VolumeError, TypeError):
    """A reader option (``dims=``, ``series_uid=`` ...) that the file's format does not take.

    Also a :class:`TypeError`, as for an unexpected keyword argument.
    """


class NonUniformSpacingWarning(UserWarning):
    """A DICOM series with uneven slice steps was resampled (``allow_nonuniform``)."""


__all__ = [
    "DicomSeriesError",
    "NonUniformSpacingWarning",
    "HeaderError",
    "MissingMetadataError",
    "SizeMismatchError",
    "TruncatedFileError",
    "UnknownDtypeError",
    "UnsupportedFormatError",
    "UnsupportedOptionError",
    "VolumeError",
    "VolumeFormatError",
]
