"""``load_volume``: one entry point that picks the reader from the file itself.

Detection, first match wins:

* a directory -> ``dicom`` (series folder);
* magic bytes: ``\\x93NUMPY`` -> ``npy``; ``PK\\x03\\x04`` -> ``npz``; ``NRRD000`` -> ``nrrd``;
  ``# vtk DataFile`` -> ``vtk``; ``<VTKFile`` (after an optional ``<?xml ...?>``) ->
  ``vti``; a first line ``ObjectType =`` or ``NDims =`` -> ``metaimage``; ``DICM`` at
  byte 128 -> ``dicom`` (a multi-frame file, or one slice standing for its series);
  ``n+1``/``ni1`` at byte 344 or ``n+2`` at byte 4 -> ``nifti``;
* gzip (``1f 8b``): named ``*.nii.gz`` -> ``nifti``; else ``raw`` (gzip'd raw), except that a
  gzip'd NIfTI under another name is refused with a hint to rename it;
* extension: ``.nii .hdr .img`` -> ``nifti``, ``.nrrd .nhdr`` -> ``nrrd``, ``.mha .mhd`` ->
  ``metaimage``, ``.vti`` -> ``vti``, ``.vtk``, ``.npy``,
  ``.npz``, ``.dcm .dicom .ima`` -> ``dicom``, ``.raw .bin`` (``.gz``) -> ``raw``; the reader
  then checks the header itself and says what is wrong with it.

Anything else raises :class:`~sharecast.volume.errors.UnsupportedFormatError`.
"""

from __future__ import annotations

import dataclasses
import gzip
import inspect
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ._common import PathLike, read_head, vec3
from ._types import Volume
from .dicom_io import read_dicom
from .errors import UnsupportedFormatError, UnsupportedOptionError
from .metaimage_io import read_metaimage
from .nifti_io import read_nifti
from .nrrd_io import read_nrrd
from .numpy_io import read_npy, read_npz
from .raw import read_raw
from .vti_io import read_vti
from .vtk_io import read_vtk

READERS: dict[str, Callable[..., Volume]] = {
    "raw": read_raw,
    "nrrd": read_nrrd,
    "nifti": read_nifti,
    "dicom": read_dicom,
    "npy": read_npy,
    "npz": read_npz,
    "vtk": read_vtk,
    "metaimage": read_metaimage,
    "vti": read_vti,
}

_EXTENSIONS = {
    ".nii": "nifti",
    ".nii.gz": "nifti",
    ".hdr": "nifti",
    ".img": "nifti",
    ".nrrd": "nrrd",
    ".nhdr": "nrrd",
    ".vtk": "vtk",
    ".vti": "vti",
    ".mha": "metaimage",
    ".mhd": "metaimage",
    ".npy": "npy",
    ".npz": "npz",
    ".dcm": "dicom",
    ".dicom": "dicom",
    ".ima": "dicom",
    ".raw": "raw",
    ".bin": "raw",
    ".raw.gz": "raw",
    ".bin.gz": "raw",
}


def _is_nifti(head: bytes) -> bool:
    return (len(head) >= 348 and head[344:348] in (b"n+1\x00", b"ni1\x00")) or (
        len(head) >= 8 and head[4:8] in (b"n+2\x00", b"ni2\x00")
    )


def _ext(p: Path) -> str:
    suffixes = [s.lower() for s in p.suffixes]
    if len(suffixes) >= 2 and suffixes[-1] == ".gz":
        return suffixes[-2] + ".gz"
    return suffixes[-1] if suffixes else ""


def detect_format(path: PathLike) -> str:
    """Name of the reader for ``path`` (a key of :data:`READERS`); see the module docstring."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"volume not found: {p}")
    if p.is_dir():
        return "dicom"
    head = read_head(p, 512)
    if head.startswith(b"\x93NUMPY"):
        return "npy"
    if head.startswith(b"PK\x03\x04"):
        return "npz"
    if head.startswith(b"NRRD000"):
        return "nrrd"
    if head.startswith(b"# vtk DataFile"):
        return "vtk"
    stripped = head.lstrip()
    if stripped.startswith(b"<?xml"):
        stripped = stripped[stripped.find(b"?>") + 2 :].lstrip()
    if stripped.startswith(b"<VTKFile") and b'"ImageData"' in head:
        return "vti"
    first = stripped.split(b"\n", 1)[0].replace(b" ", b"").lower()
    if first.startswith((b"objecttype=", b"ndims=")):
        return "metaimage"
    if head[128:132] == b"DICM":
        return "dicom"
    if _is_nifti(head):
        return "nifti"
    ext = _ext(p)
    if head[:2] == b"\x1f\x8b":
        if ext == ".nii.gz":
            return "nifti"
        try:
            with gzip.open(p, "rb") as g:
                inner = g.read(512)
        except (OSError, EOFError, zlib.error):
            inner = b""
        if _is_nifti(inner):
            raise UnsupportedFormatError(
                p,
                "gzip'd NIfTI must be named *.nii.gz",
                expected="name ending .nii.gz",
                found=p.name,
            )
        return "raw"
    if ext in _EXTENSIONS:
        return _EXTENSIONS[ext]
    raise UnsupportedFormatError(
        p,
        "unknown volume format",
        expected="raw(.gz)/.bin, NRRD, NIfTI, MetaImage .mha/.mhd, VTK .vti or legacy .vtk, "
        "DICOM folder or file, .npy/.npz",
        found=f"extension {ext or 'none'!r}, first bytes {head[:8]!r}",
    )


def load_volume(path: PathLike, *, format: str | None = None, **opts: Any) -> Volume:
    """Read any supported volume file (or DICOM folder) into a :class:`Volume`.

    Args:
        path: the file, or a DICOM series folder.
        format: force a reader (``"raw"``, ``"nrrd"``, ``"nifti"``, ``"dicom"``, ``"npy"``,
            ``"npz"``, ``"vtk"``, ``"metaimage"``, ``"vti"``) instead of detecting it.
        **opts: passed to the reader (e.g. ``dims=``, ``dtype=``, ``endian=`` for raw,
            ``series_uid=`` for DICOM). ``lazy=True`` asks for a memory-mapped, read-only
            ``data`` where the format allows (raw, ``.npy``, uncompressed unscaled NIfTI,
            raw-encoded NRRD), a DICOM series decoded slice by slice on demand
            (:class:`~sharecast.volume.dicom_lazy.LazyDicomSlices`); other formats
            (gzip'd, compressed, multi-frame DICOM, VTK, …) are read whole.
            ``spacing=`` and ``origin=`` are accepted for every format and override what
            the file states (recorded in ``meta``).

    Raises:
        FileNotFoundError: ``path`` does not exist.
        VolumeFormatError: (a subclass of) when the file cannot be read; see
            :mod:`sharecast.volume.errors`.
        UnsupportedOptionError: an option the chosen reader does not accept (also a
            ``TypeError``).
    """
    fmt = format.lower() if format else detect_format(path)
    if fmt not in READERS:
        raise UnsupportedFormatError(
            path, "unknown format name", expected=sorted(READERS), found=format
        )
    reader = READERS[fmt]
    params = inspect.signature(reader).parameters
    override = {k: opts.pop(k) for k in ("spacing", "origin") if k in opts and k not in params}
    bad = sorted(set(opts) - set(params) - {"lazy"})
    if bad:
        ok = sorted(k for k in params if k != "path") + ["spacing", "origin"]
        flags = ", ".join("--" + k.replace("_", "-") for k in bad)
        raise UnsupportedOptionError(
            f"option(s) {bad} ({flags} on the command line) not accepted for {fmt} files; "
            f"accepted: {sorted(set(ok))}"
        )
    lazy = bool(opts.pop("lazy", False))
    if lazy and "lazy" in params:
        opts["lazy"] = True
    vol = reader(path, **opts)
    if override:
        changes: dict[str, Any] = {}
        meta = dict(vol.meta)
        for k, v in override.items():
            if v is None:
                continue
            changes[k] = vec3(v, k, path, positive=(k == "spacing"))
            meta[f"{k}_overridden"] = {"file": getattr(vol, k), "used": changes[k]}
        if changes:
            vol = dataclasses.replace(vol, meta=meta, **changes)
    return vol
