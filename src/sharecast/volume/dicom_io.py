"""DICOM series (a folder of single-frame slices) and multi-frame files via pydicom.

Ordering: with ``n = r x c`` the slice normal from ImageOrientationPatient (``r`` the row
direction = increasing column index, ``c`` the column direction), each slice's position is
``s = IPP . n`` and slices are sorted by increasing ``s``. Without positions the order is
InstanceNumber. Duplicate positions (several echoes / time points) are an error.

Geometry (patient LPS frame, in mm): ``dx = PixelSpacing[1]`` (between columns),
``dy = PixelSpacing[0]`` (between rows), ``dz`` = the (uniform) step of ``s``; without
positions SpacingBetweenSlices, then SliceThickness. ``origin`` = IPP of the first slice;
``direction`` (and ``meta["direction"]``) holds the columns ``r, c, n``: the patient
orientation, LPS as DICOM defines it. Non-uniform slice steps (a missing slice) raise
:class:`DicomSeriesError`; with ``allow_nonuniform`` the stack is resampled linearly along
``n`` to the median step from the first to the last position (what 3D Slicer's
acquisition-geometry regularisation does), with a :class:`NonUniformSpacingWarning` and
``meta["resampled"]``.

Values: ``v = RescaleSlope * stored + RescaleIntercept`` per slice (integers kept exact when
both are integers, e.g. CT ``1, -1024`` gives int16 HU). Only technical tags go into
``meta`` -- no patient identifiers.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._common import PathLike, apply_rescale, read_head, to_native, xyz
from ._types import Volume
from .errors import DicomSeriesError, NonUniformSpacingWarning, UnsupportedFormatError

_UNIFORM_RTOL = 0.01  # relative tolerance on slice steps and in-plane spacing


@dataclass
class _Slice:
    ds: Any
    frame: int | None  # frame index inside a multi-frame file, None for single-frame
    ipp: np.ndarray | None
    iop: np.ndarray | None
    pixel_spacing: tuple[float, float] | None
    slope: float
    intercept: float
    instance: int | None

    def pixels(self) -> np.ndarray:
        arr: np.ndarray = self.ds.pixel_array
        return arr if self.frame is None else arr[self.frame]


def _floats(value: Any, n: int) -> np.ndarray | None:
    if value is None:
        return None
    try:
        arr = np.asarray([float(v) for v in value], dtype=float)
    except (TypeError, ValueError):
        return None
    return arr if arr.shape == (n,) and np.all(np.isfinite(arr)) else None


def _fg(ds: Any, frame: int, seq: str, attr: str) -> Any:
    """Attribute from the per-frame, then shared functional groups of a multi-frame file."""
    for groups, idx in (
        ("PerFrameFunctionalGroupsSequence", frame),
        ("SharedFunctionalGroupsSequence", 0),
    ):
        g = ds.get(groups)
        if g is not None and len(g) > idx:
            items = getattr(g[idx], seq, None)
            if items and attr in items[0]:
                return items[0].get(attr)
    return ds.get(attr)


def _slices_of(ds: Any) -> list[_Slice]:
    nframes = int(ds.get("NumberOfFrames", 1) or 1)
    if nframes <= 1:
        ps = _floats(ds.get("PixelSpacing"), 2)
        return [
            _Slice(
                ds,
                None,
                _floats(ds.get("ImagePositionPatient"), 3),
                _floats(ds.get("ImageOrientationPatient"), 6),
                None if ps is None else (ps[0], ps[1]),
                float(ds.get("RescaleSlope", 1.0) or 1.0),
                float(ds.get("RescaleIntercept", 0.0) or 0.0),
                int(ds.InstanceNumber) if "InstanceNumber" in ds else None,
            )
        ]
    out = []
    for f in range(nframes):
        ps = _floats(_fg(ds, f, "PixelMeasuresSequence", "PixelSpacing"), 2)
        slope = _fg(ds, f, "PixelValueTransformationSequence", "RescaleSlope")
        inter = _fg(ds, f, "PixelValueTransformationSequence", "RescaleIntercept")
        ipp = _floats(_fg(ds, f, "PlanePositionSequence", "ImagePositionPatient"), 3)
        if ipp is not None and "PerFrameFunctionalGroupsSequence" not in ds:
            ipp = None  # a legacy multi-frame file states one position for all frames
        out.append(
            _Slice(
                ds,
                f,
                ipp,
                _floats(_fg(ds, f, "PlaneOrientationSequence", "ImageOrientationPatient"), 6),
                None if ps is None else (ps[0], ps[1]),
                1.0 if slope is None else float(slope),
                0.0 if inter is None else float(inter),
                f + 1,
            )
        )
    return out


def _read_files(p: Path, series_uid: str | None, lazy: bool = False) -> tuple[list[Any], int]:
    import pydicom
    from pydicom.errors import InvalidDicomError

    # lazy: headers only (pixel data deferred, decoded later slice by slice from the file)
    kw: dict[str, Any] = {"defer_size": "64 KB"} if lazy else {}

    files = sorted(f for f in p.iterdir() if f.is_file())
    datasets, skipped = [], 0
    for f in files:
        if read_head(f, 132)[128:132] != b"DICM":
            skipped += 1
            continue
        try:
            ds = pydicom.dcmread(f, **kw)
        except (InvalidDicomError, EOFError, OSError, ValueError) as exc:
            raise DicomSeriesError(f, f"unreadable DICOM file: {exc}") from None
        if "PixelData" not in ds:
            skipped += 1  # DICOMDIR, structured reports, presentation states ...
            continue
        datasets.append(ds)
    if not datasets:
        subdirs = [d.name for d in p.iterdir() if d.is_dir()]
        hint = f"; sub-folders {subdirs[:5]} may hold the series" if subdirs else ""
        raise DicomSeriesError(
            p,
            f"no DICOM image files in folder{hint}",
            expected="files with a 'DICM' preamble and PixelData",
            found=f"{len(files)} files, none usable",
        )
    groups: dict[str, list[Any]] = {}
    for ds in datasets:
        groups.setdefault(str(ds.get("SeriesInstanceUID", "")), []).append(ds)
    if series_uid is not None:
        if series_uid not in groups:
            raise DicomSeriesError(
                p, "requested series not in folder", expected=series_uid, found=sorted(groups)
            )
        return groups[series_uid], skipped
    if len(groups) > 1:
        found = [
            f"{uid} ({len(g)} files, {g[0].get('SeriesDescription', '')!s})"
            for uid, g in groups.items()
        ]
        raise DicomSeriesError(
            p,
            "folder holds several series; choose one with --series-uid UID (series_uid= in Python)",
            expected="one series",
            found=found,
        )
    return datasets, skipped


def _uniform(values: list[Any], what: str, where: Path) -> Any:
    first = values[0]
    for v in values[1:]:
        if (first is None) != (v is None) or (
            first is not None and not np.allclose(v, first, rtol=_UNIFORM_RTOL, atol=1e-4)
        ):
            raise DicomSeriesError(
                where,
                f"{what} differs between slices",
                expected=first if first is None else list(np.ravel(first)),
                found=v if v is None else list(np.ravel(v)),
            )
    return first


def _assemble(
    slices: list[_Slice], where: Path, allow_nonuniform: bool, skipped: int, lazy: bool = False
) -> Volume:
    ds0 = slices[0].ds
    if int(ds0.get("SamplesPerPixel", 1)) != 1:
        raise UnsupportedFormatError(
            where,
            "colour DICOM images are not supported",
            expected="SamplesPerPixel 1",
            found=ds0.get("SamplesPerPixel"),
        )
    _uniform([(int(s.ds.Rows), int(s.ds.Columns)) for s in slices], "image size", where)
    iop = _uniform([s.iop for s in slices], "ImageOrientationPatient", where)
    ps = _uniform([s.pixel_spacing for s in slices], "PixelSpacing", where)
    if iop is not None:
        r, c = iop[:3] / np.linalg.norm(iop[:3]), iop[3:] / np.linalg.norm(iop[3:])
        n = np.cross(r, c)
        n = n / np.linalg.norm(n)
    else:
        r, c, n = np.eye(3)
    dmat = np.column_stack([r, c, n])
    meta: dict[str, Any] = {}
    ipps = [s.ipp for s in slices]
    instances = [s.instance for s in slices]
    if all(v is not None for v in ipps):
        pos = np.array([float(np.dot(v, n)) for v in ipps if v is not None])
        order = np.argsort(pos, kind="stable")
        meta["ordered_by"] = "ImagePositionPatient"
        key = pos[order]
    elif all(v is not None for v in instances):
        inst = np.array(instances, dtype=float)
        order = np.argsort(inst, kind="stable")
        meta["ordered_by"] = "InstanceNumber"
        key = inst[order]
    else:
        raise DicomSeriesError(
            where,
            "cannot order slices",
            expected="ImagePositionPatient or InstanceNumber on every slice",
            found="neither",
        )
    dup = np.nonzero(np.diff(key) <= (1e-4 if meta["ordered_by"] != "InstanceNumber" else 0))[0]
    if dup.size:
        raise DicomSeriesError(
            where,
            f"{dup.size} pair(s) of slices share one "
            f"{meta['ordered_by']} (several echoes, phases or acquisitions?)",
            expected="distinct slice positions",
            found=float(key[dup[0]]),
        )
    ordered = [slices[i] for i in order]
    resample_to: np.ndarray | None = None
    if meta["ordered_by"] == "ImagePositionPatient" and len(ordered) > 1:
        steps = np.diff(key)
        dz = float(np.median(steps))
        if not np.allclose(steps, dz, rtol=_UNIFORM_RTOL, atol=1e-3):
            if not allow_nonuniform:
                raise DicomSeriesError(
                    where,
                    "non-uniform slice spacing (missing slice?); --allow-nonuniform "
                    "(allow_nonuniform=True in Python) resamples to uniform steps",
                    expected=f"steps of {dz:.4g} mm",
                    found=f"{steps.min():.4g}..{steps.max():.4g} mm",
                )
            n_out = int(round((key[-1] - key[0]) / dz)) + 1
            resample_to = key[0] + dz * np.arange(n_out)
            warnings.warn(
                f"{where}: non-uniform slice steps {steps.min():.4g}..{steps.max():.4g} mm; "
                f"resampled linearly to {n_out} slices {dz:.4g} mm apart",
                NonUniformSpacingWarning,
                stacklevel=3,
            )
            meta["resampled"] = {
                "slices_in": len(ordered),
                "slices_out": n_out,
                "step_mm": dz,
                "method": "linear along the slice normal",
            }
        meta["slice_positions"] = [float(v) for v in key]
    else:
        dz_tag = ds0.get("SpacingBetweenSlices") or ds0.get("SliceThickness")
        dz = float(dz_tag) if dz_tag else 1.0
        meta["spacing_z_from"] = (
            "SpacingBetweenSlices/SliceThickness" if dz_tag else "default, ASSUMED 1"
        )
    slopes = np.array([s.slope for s in ordered])
    inters = np.array([s.intercept for s in ordered])
    lazy = lazy and resample_to is None and all(s.frame is None for s in ordered)
    try:
        if lazy:  # slice by slice (one pass now for the stored range)
            from .dicom_lazy import LazyDicomSlices

            lz = LazyDicomSlices(
                [s.ds for s in ordered], slopes, inters, shape=(int(ds0.Rows), int(ds0.Columns))
            )
            stored_dtype = lz.stored_dtype
        else:
            stack = np.stack([s.pixels() for s in ordered])
            stored_dtype = stack.dtype
    except Exception as exc:  # pydicom raises several types for missing codecs
        ts = getattr(getattr(ds0, "file_meta", None), "TransferSyntaxUID", None)
        name = getattr(ts, "name", ts)
        raise UnsupportedFormatError(
            where,
            f"cannot decode DICOM pixel data: {exc}",
            expected="uncompressed or a supported codec",
            found=f"transfer syntax {name}",
        ) from None
    data: Any
    if np.all(slopes == slopes[0]) and np.all(inters == inters[0]):
        data = lz if lazy else apply_rescale(stack, slopes[0], inters[0])
        meta.update(rescale_slope=float(slopes[0]), rescale_intercept=float(inters[0]))
    elif lazy:
        data = lz
        meta["rescale_per_slice"] = True
    else:
        data = (stack.astype(np.float64) * slopes[:, None, None] + inters[:, None, None]).astype(
            np.float32
        )
        meta["rescale_per_slice"] = True
    if resample_to is not None:
        data = _resample_slices(data, key, resample_to)
    modality = str(ds0.get("Modality", ""))
    rtype = ds0.get("RescaleType")
    units = str(rtype) if rtype else ("HU" if modality == "CT" else None)
    dy, dx = ps if ps is not None else (1.0, 1.0)
    first_ipp = ordered[0].ipp
    if first_ipp is None:  # legacy multi-frame: one top-level position, that of frame 1
        first_ipp = _floats(ordered[0].ds.get("ImagePositionPatient"), 3)
    origin = xyz(first_ipp) if first_ipp is not None else (0.0, 0.0, 0.0)
    meta.update(
        {
            "format": "dicom",
            "modality": modality,
            "units": units,
            "direction": np.column_stack([r, c, n]).tolist(),
            "n_slices": len(ordered),
            "stored_dtype": stored_dtype.str,
            "files_skipped": skipped,
            "pixel_spacing_from": "PixelSpacing" if ps is not None else "default, ASSUMED 1",
        }
    )
    for tag, key_ in (("WindowCenter", "window_center"), ("WindowWidth", "window_width")):
        v = ds0.get(tag)
        if v is not None:
            meta[key_] = float(v[0] if hasattr(v, "__len__") and not isinstance(v, str) else v)
    if lazy:
        meta["lazy"] = "DICOM slices decoded on demand"
    return Volume(
        data=data if lazy else to_native(np.ascontiguousarray(data)),
        spacing=(float(dx), float(dy), dz),
        origin=origin,
        source=f"DICOM {modality} series {where.name} ({len(ordered)} slices)",
        meta=meta,
        direction=None if iop is None else tuple(tuple(float(v) for v in row) for row in dmat),
    )


def _resample_slices(data: np.ndarray, pos: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Linear interpolation of the slice stack ``data[k]`` at positions ``pos[k]`` (sorted)
    onto ``target``: ``v = (1 − w)·data[k] + w·data[k+1]``, ``w = (t − pos[k]) /
    (pos[k+1] − pos[k])``. Integer data are rounded back to their type, floats stay float32."""
    k = np.clip(np.searchsorted(pos, target, side="right") - 1, 0, len(pos) - 2)
    w = np.clip((target - pos[k]) / (pos[k + 1] - pos[k]), 0.0, 1.0)
    out = np.empty((len(target),) + data.shape[1:], dtype=np.float64)
    for i, (kk, ww) in enumerate(zip(k, w, strict=True)):
        out[i] = (1.0 - ww) * data[kk] + ww * data[kk + 1]
    if data.dtype.kind in "iu":
        return np.round(out).astype(data.dtype)
    return out.astype(np.float32)


def read_dicom(
    path: PathLike,
    *,
    series_uid: str | None = None,
    allow_nonuniform: bool = False,
    lazy: bool = False,
) -> Volume:
    """Read a DICOM series folder (or one multi-frame file) into a :class:`Volume`.

    A single-frame file names its series: the series is read from the file's folder.

    Args:
        path: folder of slices, a multi-frame file, or one slice of a series.
        series_uid: SeriesInstanceUID to pick when the folder holds several series.
        allow_nonuniform: accept uneven slice steps, resampled to the median step (with a
            :class:`NonUniformSpacingWarning`).
        lazy: a series of single-frame slices (uniform steps) gets as ``data`` a
            :class:`~sharecast.volume.dicom_lazy.LazyDicomSlices` that decodes only the
            slices an index ``data[z0:z1]`` asks for (the same values and type as the
            whole read; one pass over the slices at open finds the stored range);
            multi-frame files and resampled series are read whole.
    """
    import pydicom

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"DICOM path not found: {p}")
    if p.is_file():
        try:
            ds = pydicom.dcmread(p)
        except Exception as exc:
            raise DicomSeriesError(p, f"unreadable DICOM file: {exc}") from None
        if int(ds.get("NumberOfFrames", 1) or 1) > 1:
            return _assemble(_slices_of(ds), p, allow_nonuniform, 0)
        uid = series_uid or str(ds.get("SeriesInstanceUID", ""))
        datasets, skipped = _read_files(p.parent, uid, lazy)
        return _assemble(
            [s for d in datasets for s in _slices_of(d)], p.parent, allow_nonuniform, skipped, lazy
        )
    datasets, skipped = _read_files(p, series_uid, lazy)
    multi = [d for d in datasets if int(d.get("NumberOfFrames", 1) or 1) > 1]
    if multi and len(datasets) > 1:
        raise DicomSeriesError(
            p,
            "folder mixes multi-frame and other image files",
            expected="one multi-frame file or single-frame slices",
            found=f"{len(multi)} multi-frame of {len(datasets)}",
        )
    return _assemble(
        [s for d in datasets for s in _slices_of(d)], p, allow_nonuniform, skipped, lazy
    )


@dataclass(frozen=True)
class SeriesInfo:
    """One series of a DICOM folder, as ``sharecast info DIR`` lists it (no patient data)."""

    uid: str
    modality: str
    description: str
    slices: int
    rows: int
    columns: int
    pixel_spacing: tuple[float, float] | None
    slice_step: float | None

    def line(self) -> str:
        """``UID  MODALITY  n slices  RxC  spacing  "description"``."""
        ps = (
            f"{self.pixel_spacing[1]:.4g} x {self.pixel_spacing[0]:.4g}"
            if self.pixel_spacing
            else "?"
        )
        dz = f"{self.slice_step:.4g}" if self.slice_step is not None else "?"
        return (
            f"{self.uid}  {self.modality or '?':<3} {self.slices:>4} slices  "
            f"{self.columns}x{self.rows}  spacing {ps} x {dz} mm  {self.description!r}"
        )


def list_series(path: PathLike) -> list[SeriesInfo]:
    """The image series in a DICOM folder (headers only, pixel data not read), by UID.

    ``slice_step`` is the median step of ImagePositionPatient along the slice normal (None
    with fewer than two positioned slices); spacing ``PixelSpacing`` (row, column).
    """
    import pydicom
    from pydicom.errors import InvalidDicomError

    p = Path(path)
    if not p.is_dir():
        raise DicomSeriesError(p, "not a folder", expected="a DICOM series folder", found="a file")
    groups: dict[str, list[Any]] = {}
    for f in sorted(x for x in p.iterdir() if x.is_file()):
        if read_head(f, 132)[128:132] != b"DICM":
            continue
        try:
            ds = pydicom.dcmread(f, stop_before_pixels=True)
        except (InvalidDicomError, EOFError, OSError, ValueError):
            continue
        if "Rows" not in ds:
            continue
        groups.setdefault(str(ds.get("SeriesInstanceUID", "")), []).append(ds)
    out = []
    for uid, dss in groups.items():
        d0 = dss[0]
        nframes = sum(int(d.get("NumberOfFrames", 1) or 1) for d in dss)
        ps = _floats(d0.get("PixelSpacing"), 2)
        iop = _floats(d0.get("ImageOrientationPatient"), 6)
        step = None
        ipps = [_floats(d.get("ImagePositionPatient"), 3) for d in dss]
        if iop is not None and len(dss) > 1 and all(v is not None for v in ipps):
            n = np.cross(iop[:3], iop[3:])
            pos = np.sort([float(np.dot(v, n)) for v in ipps if v is not None])
            step = float(np.median(np.diff(pos)))
        out.append(
            SeriesInfo(
                uid=uid,
                modality=str(d0.get("Modality", "")),
                description=str(d0.get("SeriesDescription", "")),
                slices=nframes,
                rows=int(d0.Rows),
                columns=int(d0.Columns),
                pixel_spacing=None if ps is None else (float(ps[0]), float(ps[1])),
                slice_step=step,
            )
        )
    return out
