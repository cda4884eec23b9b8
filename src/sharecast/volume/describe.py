"""Summaries of a :class:`Volume` for ``sharecast info``: geometry, value statistics, histogram.

Statistics are over the finite voxel values (NaN/inf are counted separately). Percentiles
use numpy's default linear interpolation between order statistics. The 16-bin histogram
spans ``[min, max]`` (bins half-open except the last, as :func:`numpy.histogram`); its text
bars are log-scaled, ``len = round(width * log(1 + c) / log(1 + c_max))``, because medical
volumes are dominated by air/background.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._types import Volume
from .orientation import axis_codes, orientation_text

PERCENTILES = (1, 5, 25, 50, 75, 95, 99)
HIST_BINS = 16
_SPARK = " ▁▂▃▄▅▆▇█"
_META_KEYS = (
    "format",
    "modality",
    "units",
    "stored_dtype",
    "lesion_range",
    "lesion_center_xyz",
    "provenance",
    "spacing_from",
    "ordered_by",
    "space",
    "rescale_slope",
    "rescale_intercept",
    "scl_slope",
    "scl_inter",
)


def _num(x: Any, dtype: np.dtype) -> float | int:
    return int(x) if dtype.kind in "uib" else float(x)


def describe(volume: Volume) -> dict[str, Any]:
    """Geometry and value statistics of ``volume`` as a JSON-friendly dict.

    Keys: ``source, dims (nx, ny, nz), shape (nz, ny, nx), dtype, n_voxels, nbytes, spacing,
    origin, extent`` (``(n-1) * spacing``, between first and last voxel centres), ``bounds``
    (``[(x_min, x_max), ...]`` of the voxel centres, grid frame), ``patient_bounds`` (the
    same in patient space, LPS: :func:`patient_bounds`), ``min, max, mean, std, nonfinite,
    percentiles`` (``{p: value}`` for ``PERCENTILES``), ``histogram`` (``edges``, ``counts``,
    ``spark``) and ``meta`` (selected entries of ``volume.meta``).
    """
    data = volume.data
    flat = data.reshape(-1)
    if data.dtype.kind == "f":
        finite_mask = np.isfinite(flat)
        nonfinite = int(flat.size - np.count_nonzero(finite_mask))
        vals = flat[finite_mask] if nonfinite else flat
    else:
        nonfinite, vals = 0, flat
    out: dict[str, Any] = {
        "source": volume.source,
        "dims": volume.dims,
        "shape": volume.shape,
        "dtype": str(data.dtype),
        "n_voxels": int(flat.size),
        "nbytes": int(data.nbytes),
        "spacing": volume.spacing,
        "origin": volume.origin,
        "extent": volume.extent,
        "bounds": [(o, o + e) for o, e in zip(volume.origin, volume.extent, strict=True)],
        "patient_bounds": patient_bounds(volume),
        "nonfinite": nonfinite,
        "orientation": axis_codes(volume.direction),
        "orientation_text": orientation_text(volume),
        "direction": None if volume.direction is None else [list(r) for r in volume.direction],
        "meta": {k: volume.meta[k] for k in _META_KEYS if k in volume.meta},
    }
    if vals.size == 0:
        out.update(
            min=None,
            max=None,
            mean=None,
            std=None,
            percentiles={},
            histogram={"edges": [], "counts": [], "spark": ""},
        )
        return out
    lo, hi = vals.min(), vals.max()
    out["min"] = _num(lo, data.dtype)
    out["max"] = _num(hi, data.dtype)
    out["mean"] = float(np.mean(vals, dtype=np.float64))
    out["std"] = float(np.std(vals, dtype=np.float64))
    pct = np.percentile(vals, PERCENTILES)
    out["percentiles"] = {p: float(v) for p, v in zip(PERCENTILES, pct, strict=True)}
    lo_f, hi_f = float(lo), float(hi)
    counts, edges = np.histogram(
        vals, bins=HIST_BINS, range=(lo_f, hi_f if hi_f > lo_f else lo_f + 1.0)
    )
    out["histogram"] = {
        "edges": [float(e) for e in edges],
        "counts": [int(c) for c in counts],
        "spark": _spark(counts),
    }
    return out


def patient_bounds(volume: Volume, space: str = "LPS") -> list[tuple[float, float]]:
    """``[(x_min, x_max), (y_min, y_max), (z_min, z_max)]``: the patient-space (LPS, or RAS:
    x and y negated) bounds, mm, of the volume's 8 corner voxel centres through
    ``P = origin + D·(spacing ⊙ idx)`` (``D = I`` when the orientation is unknown). These
    are the coordinates ``--view-crop`` and ``--clip`` take."""
    nx, ny, nz = volume.dims
    idx = np.array(
        [[(nx - 1) * (c & 1), (ny - 1) * ((c >> 1) & 1), (nz - 1) * ((c >> 2) & 1), 1.0]
         for c in range(8)]
    )  # fmt: skip
    p = (idx @ volume.affine.T)[:, :3]
    if space.upper() == "RAS":
        p = p * np.array([-1.0, -1.0, 1.0])
    return [(float(p[:, a].min()), float(p[:, a].max())) for a in range(3)]


def _log_len(c: int, cmax: int, width: int) -> int:
    if c <= 0 or cmax <= 0:
        return 0
    return max(1, round(width * math.log1p(c) / math.log1p(cmax)))


def _spark(counts: np.ndarray) -> str:
    cmax = int(counts.max()) if counts.size else 0
    return "".join(_SPARK[_log_len(int(c), cmax, len(_SPARK) - 1)] for c in counts)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, tuple | list):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return str(v)


def format_description(volume: Volume, *, bar_width: int = 30) -> str:
    """Human-readable multi-line summary of :func:`describe` (for ``sharecast info``)."""
    d = describe(volume)
    nx, ny, nz = d["dims"]
    lines = [
        f"source      : {d['source'] or '(unknown)'}",
        f"dims        : {nx} x {ny} x {nz} (x, y, z)   array [z, y, x] = {d['shape']}",
        f"dtype       : {d['dtype']}   {d['n_voxels']} voxels, {d['nbytes'] / 2**20:.2f} MiB",
        f"spacing     : {_fmt(d['spacing'])}",
        f"origin      : {_fmt(d['origin'])}",
        f"extent      : {_fmt(d['extent'])}  (first to last voxel centre)",
        f"orientation : {d['orientation_text']}",
    ]
    for space, bounds in (("LPS", d["patient_bounds"]), ("RAS", patient_bounds(volume, "RAS"))):
        lines.append(
            f"bounds {space}  : "
            + "  ".join(
                f"{a} {lo:.6g}..{hi:.6g}" for a, (lo, hi) in zip("xyz", bounds, strict=True)
            )
            + " mm  (voxel centres; --view-crop, --clip"
            + (" with --space RAS)" if space == "RAS" else ")")
            + ("" if volume.orientation_known else "; orientation unknown: index axes as LPS")
        )
    if d["direction"] is not None:
        lines.append(
            "direction   : "
            + "  ".join(
                "(" + ", ".join(f"{v:.4g}" for v in col) + ")"
                for col in zip(*d["direction"], strict=True)
            )
            + "  (index axes x, y, z in LPS)"
        )
    for k, v in d["meta"].items():
        if isinstance(v, dict):
            v = ", ".join(f"{kk}: {vv}" for kk, vv in v.items())
        lines.append(f"{k:<12}: {_fmt(v)}")
    if d["min"] is None:
        lines.append("values      : no finite values")
        return "\n".join(lines)
    lines += [
        f"range       : {_fmt(d['min'])} .. {_fmt(d['max'])}"
        + (f"   ({d['nonfinite']} non-finite)" if d["nonfinite"] else ""),
        f"mean/std    : {d['mean']:.6g} / {d['std']:.6g}",
        "percent.    : " + "  ".join(f"p{p}={v:.6g}" for p, v in d["percentiles"].items()),
        f"histogram   : |{d['histogram']['spark']}|  (16 bins, log scale)",
    ]
    counts, edges = d["histogram"]["counts"], d["histogram"]["edges"]
    cmax = max(counts)
    for i, c in enumerate(counts):
        bar = "█" * _log_len(c, cmax, bar_width)
        lines.append(
            f"  [{edges[i]:>11.5g}, {edges[i + 1]:>11.5g}{']' if i == 15 else ')'} "
            f"{bar:<{bar_width}} {c}"
        )
    return "\n".join(lines)
