"""View-time rendering controls: one typed, canonically serialisable object.

Everything here is decided from public data only — the camera's pixel grid, the grid
geometry and the public per-voxel opacity — so the plain renderer and every share renderer
apply it identically and recovery stays exact (DESIGN §1). Nothing needs re-sharing.

:class:`ViewOptions` holds

* ``crop`` — an axis-aligned box ``(x0, x1, y0, y1, z0, z1)`` in the renderer's grid frame
  (world units, ``origin + spacing·index``; :mod:`sharecast.render.views`): each ray's
  segment is clipped to it (ray–slab intersection, like the volume box itself);
* ``clip`` — up to six :class:`ClipPlane` half-spaces ``(p − point)·normal ≥ 0`` (grid
  frame) that are kept; each ray's segment is clipped to their intersection;
* ``opacity_scale`` ``s`` and ``opacity_curve`` ``g`` — the sample opacity becomes
  ``A'_s = min(1, s·g(A_s))`` with ``g`` piecewise linear through the given points
  (``g(0) = 0`` is required, so empty-space skipping stays exact; identity when empty).
  It changes the compositing weights ``O_i = A'_{s_i} T_i`` identically everywhere; the
  number of samples per ray is unchanged, so SR-MPVR's Theorem 1 bound (eq. 15) still holds
  (Σ O_i ≤ 1 for any A' ∈ [0, 1]);
* ``jitter`` — the per-pixel ray-start offset (on by default): sample i of the ray of
  pixel (column c, row r) sits at ``t_i = (i + j(c, r))·step`` with
  ``j = fmix32(c·0x9E3779B1 + r·0x85EBCA77 mod 2^32) / 2^32 ∈ [0, 1)`` (MurmurHash3's
  finaliser), which breaks the wood-grain rings and moiré of a fixed ray start;
* ``tau`` — the termination threshold (stop once T < τ); ``None``: the renderer's or
  scheme's default (0.5·10^−f, where SR-MPVR's termination is exact). Any τ is decided
  from the same float transmittance in every renderer, so the recovered image equals the
  plain render *at the same τ*; :data:`INTERACTIVE_TAU` is VTK's 255/32768;
* ``preset`` — which of a publication's preset sharings to view (``""``: the first; one
  sharing per preset, listed in the signed manifest, ``Manifest.for_preset``). The
  renderers ignore it; it is part of the canonical form so a share image bound to its view
  names the preset.

:meth:`ViewOptions.to_dict` is the canonical form (JSON types only, defaults included,
floats as Python floats) and :meth:`ViewOptions.digest` its SHA-256 over
``json.dumps(to_dict(), sort_keys=True, separators=(",", ":"))`` — what binds a share
image to its view settings. :meth:`ViewOptions.from_dict` validates (``ValueError``).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

#: VTK's early ray termination: remaining transparency below 255/32768 (interactive frames).
INTERACTIVE_TAU = 255.0 / 32768.0
#: At most this many clip planes (3D Slicer's / OpenGL's six).
MAX_CLIP_PLANES = 6
#: At most this many points on an opacity curve.
MAX_CURVE_POINTS = 64
#: Largest opacity scale accepted.
MAX_OPACITY_SCALE = 1e6


def _finite(v: object, what: str) -> float:
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {v!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{what} must be finite, got {v!r}")
    return x


def _vec3(v: object, what: str) -> tuple[float, float, float]:
    if isinstance(v, str | bytes) or not isinstance(v, Sequence) or len(v) != 3:
        raise ValueError(f"{what} must be three numbers, got {v!r}")
    x, y, z = (_finite(c, what) for c in v)
    return (x, y, z)


@dataclass(frozen=True)
class ClipPlane:
    """The half-space ``(p − point)·normal ≥ 0`` that is kept (grid frame, world units)."""

    point: tuple[float, float, float]
    normal: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _vec3(self.point, "clip plane point"))
        n = _vec3(self.normal, "clip plane normal")
        if not any(c != 0.0 for c in n):
            raise ValueError("clip plane normal must not be zero")
        object.__setattr__(self, "normal", n)

    def to_dict(self) -> dict[str, list[float]]:
        return {"point": list(self.point), "normal": list(self.normal)}

    @classmethod
    def from_dict(cls, d: object) -> ClipPlane:
        if isinstance(d, ClipPlane):
            return d
        if isinstance(d, Mapping):
            if set(d) != {"point", "normal"}:
                raise ValueError(f"a clip plane has keys point and normal, got {sorted(d)}")
            return cls(d["point"], d["normal"])
        if isinstance(d, Sequence) and not isinstance(d, str | bytes) and len(d) == 6:
            return cls(tuple(d[:3]), tuple(d[3:]))
        raise ValueError(f"a clip plane is {{point, normal}} or six numbers, got {d!r}")

    @classmethod
    def parse(cls, text: str) -> ClipPlane:
        """``"PX,PY,PZ:NX,NY,NZ"`` (point, normal) as on the command line."""
        try:
            p, n = text.split(":")
            return cls(
                tuple(float(v) for v in p.split(",")),  # type: ignore[arg-type]
                tuple(float(v) for v in n.split(",")),  # type: ignore[arg-type]
            )
        except ValueError as e:
            raise ValueError(f"clip plane must be PX,PY,PZ:NX,NY,NZ, got {text!r} ({e})") from None


def _curve(points: object) -> tuple[tuple[float, float], ...]:
    if isinstance(points, str | bytes) or not isinstance(points, Sequence):
        raise ValueError(f"opacity curve must be a list of [a, g] points, got {points!r}")
    pts: list[tuple[float, float]] = []
    for pt in points:
        if isinstance(pt, str | bytes) or not isinstance(pt, Sequence) or len(pt) != 2:
            raise ValueError(f"an opacity curve point is [a, g], got {pt!r}")
        pts.append((_finite(pt[0], "curve a"), _finite(pt[1], "curve g")))
    if not pts:
        return ()
    if len(pts) < 2 or len(pts) > MAX_CURVE_POINTS:
        raise ValueError(f"an opacity curve needs 2..{MAX_CURVE_POINTS} points, got {len(pts)}")
    xs = [p[0] for p in pts]
    if xs[0] != 0.0 or xs[-1] != 1.0 or any(b <= a for a, b in zip(xs, xs[1:], strict=False)):
        raise ValueError("opacity curve: a must rise strictly from 0 to 1")
    if pts[0][1] != 0.0:
        raise ValueError("opacity curve must map 0 to 0 (empty space stays empty)")
    if any(not (0.0 <= p[1] <= 1.0) for p in pts):
        raise ValueError("opacity curve values g must lie in [0, 1]")
    return tuple(pts)


@dataclass(frozen=True)
class ViewOptions:
    """Per-view rendering controls (module docstring); all public, all optional."""

    crop: tuple[float, float, float, float, float, float] | None = None
    clip: tuple[ClipPlane, ...] = ()
    opacity_scale: float = 1.0
    opacity_curve: tuple[tuple[float, float], ...] = ()
    jitter: bool = True
    tau: float | None = None
    preset: str = ""

    def __post_init__(self) -> None:
        if self.crop is not None:
            c = self.crop
            if isinstance(c, str | bytes) or not isinstance(c, Sequence) or len(c) != 6:
                raise ValueError(f"crop must be six numbers x0, x1, y0, y1, z0, z1, got {c!r}")
            box = tuple(_finite(v, "crop") for v in c)
            for ax, (lo, hi) in zip("xyz", zip(box[0::2], box[1::2], strict=True), strict=True):
                if not lo <= hi:
                    raise ValueError(f"crop {ax}: need {ax}0 <= {ax}1, got {lo} > {hi}")
            object.__setattr__(self, "crop", box)
        planes = tuple(ClipPlane.from_dict(p) for p in self.clip)
        if len(planes) > MAX_CLIP_PLANES:
            raise ValueError(f"at most {MAX_CLIP_PLANES} clip planes, got {len(planes)}")
        object.__setattr__(self, "clip", planes)
        s = _finite(self.opacity_scale, "opacity scale")
        if not 0.0 <= s <= MAX_OPACITY_SCALE:
            raise ValueError(f"opacity scale must be in [0, {MAX_OPACITY_SCALE:g}], got {s}")
        object.__setattr__(self, "opacity_scale", s)
        object.__setattr__(self, "opacity_curve", _curve(self.opacity_curve))
        if not isinstance(self.jitter, bool):
            raise ValueError(f"jitter must be true or false, got {self.jitter!r}")
        if self.tau is not None:
            t = _finite(self.tau, "tau")
            if not 0.0 <= t < 1.0:
                raise ValueError(f"tau must be in [0, 1), got {t}")
            object.__setattr__(self, "tau", t)
        if not isinstance(self.preset, str) or len(self.preset) > 200:
            raise ValueError(f"preset must be a name, got {self.preset!r}")

    # -- serialisation ------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The canonical form: every field, JSON types only."""
        return {
            "crop": None if self.crop is None else list(self.crop),
            "clip": [p.to_dict() for p in self.clip],
            "opacity_scale": self.opacity_scale,
            "opacity_curve": [list(p) for p in self.opacity_curve],
            "jitter": self.jitter,
            "tau": self.tau,
            "preset": self.preset,
        }

    def canonical_json(self) -> str:
        """``json.dumps(to_dict(), sort_keys=True, separators=(",", ":"))``."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)

    def digest(self) -> str:
        """SHA-256 (hex) of :meth:`canonical_json`: equal options, equal digest."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> ViewOptions:
        """Parse and validate (``ValueError``); missing keys take the defaults."""
        if d is None:
            return cls()
        if not isinstance(d, Mapping):
            raise ValueError(f"view options must be an object, got {type(d).__name__}")
        known = {"crop", "clip", "opacity_scale", "opacity_curve", "jitter", "tau", "preset"}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown view option(s): {', '.join(sorted(unknown))}")
        clip = d.get("clip", ())
        if isinstance(clip, str | bytes) or not isinstance(clip, Sequence):
            raise ValueError("clip must be a list of planes")
        return cls(
            crop=d.get("crop"),
            clip=tuple(ClipPlane.from_dict(p) for p in clip),
            opacity_scale=d.get("opacity_scale", 1.0),
            opacity_curve=d.get("opacity_curve", ()),
            jitter=d.get("jitter", True),
            tau=d.get("tau"),
            preset=d.get("preset", ""),
        )

    def with_(self, **changes: Any) -> ViewOptions:
        """A copy with some fields changed (validated)."""
        return replace(self, **changes)

    # -- what the renderers apply -------------------------------------------------------

    @property
    def adjusts_opacity(self) -> bool:
        return self.opacity_scale != 1.0 or bool(self.opacity_curve)

    def resolve_tau(self, default: float) -> float:
        """``tau`` if set, else ``default``."""
        return default if self.tau is None else self.tau

    def index_box(self, shape: tuple[int, int, int], spacing: Any, origin: Any) -> np.ndarray:
        """The crop box in voxel-index space intersected with the grid's box of voxel
        centres: float64 (2, 3) ``[[lo_x, lo_y, lo_z], [hi_x, hi_y, hi_z]]``."""
        nz, ny, nx = shape
        lo = np.zeros(3)
        hi = np.array([nx - 1.0, ny - 1.0, nz - 1.0])
        if self.crop is not None:
            sp = np.asarray(spacing, dtype=np.float64)
            org = np.asarray(origin, dtype=np.float64)
            c = np.asarray(self.crop, dtype=np.float64)
            lo = np.maximum(lo, (c[0::2] - org) / sp)
            hi = np.minimum(hi, (c[1::2] - org) / sp)
        return np.ascontiguousarray(np.stack([lo, hi]))

    def index_planes(self, spacing: Any, origin: Any) -> np.ndarray:
        """The clip planes in voxel-index space, float64 (m, 4) rows ``(a_x, a_y, a_z, b)``
        keeping ``a·idx + b ≥ 0``: with world ``p = origin + spacing ⊙ idx``,
        ``a = normal ⊙ spacing`` and ``b = normal·(origin − point)``."""
        sp = np.asarray(spacing, dtype=np.float64)
        org = np.asarray(origin, dtype=np.float64)
        out = np.zeros((len(self.clip), 4))
        for i, p in enumerate(self.clip):
            n = np.asarray(p.normal, dtype=np.float64)
            out[i, :3] = n * sp
            out[i, 3] = float(n @ (org - np.asarray(p.point, dtype=np.float64)))
        return out

    def curve_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a_k, g_k, slope_k)`` of the opacity curve (empty: identity); slope_k =
        (g_{k+1} − g_k)/(a_{k+1} − a_k), so ``g(a) = g_k + (a − a_k)·slope_k``."""
        if not self.opacity_curve:
            e = np.zeros(0)
            return e, e, e
        pts = np.asarray(self.opacity_curve, dtype=np.float64)
        slope = np.diff(pts[:, 1]) / np.diff(pts[:, 0])
        return (
            np.ascontiguousarray(pts[:, 0]),
            np.ascontiguousarray(pts[:, 1]),
            np.ascontiguousarray(slope),
        )


#: Today's defaults: no crop, no clip, no opacity change, jitter on, the default τ.
DEFAULT_OPTIONS = ViewOptions()
#: No view-time control at all (the fixed ray start): what ``cast_rays`` does without options.
PLAIN_OPTIONS = ViewOptions(jitter=False)


def parse_crop(text: str) -> tuple[float, float, float, float, float, float]:
    """``"X0:X1,Y0:Y1,Z0:Z1"`` (grid frame, world units) as on the command line."""
    try:
        parts = [tuple(float(v) for v in a.split(":")) for a in text.split(",")]
        if len(parts) != 3 or any(len(p) != 2 for p in parts):
            raise ValueError("three ranges")
    except ValueError:
        raise ValueError(f"crop must be X0:X1,Y0:Y1,Z0:Z1, got {text!r}") from None
    (x0, x1), (y0, y1), (z0, z1) = parts
    return (x0, x1, y0, y1, z0, z1)


def parse_curve(text: str) -> tuple[tuple[float, float], ...]:
    """``"A0:G0,A1:G1,…"`` (opacity in → opacity out) as on the command line."""
    try:
        pts = [tuple(float(v) for v in p.split(":")) for p in text.split(",")]
        if any(len(p) != 2 for p in pts):
            raise ValueError("pairs")
    except ValueError:
        raise ValueError(f"opacity curve must be A:G,A:G,..., got {text!r}") from None
    return tuple((p[0], p[1]) for p in pts)
