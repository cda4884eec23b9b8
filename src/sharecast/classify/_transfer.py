"""Transfer functions: scalar value (and gradient magnitude) → base colour and opacity.

DESIGN §1 step 3 (paper section 4.1, "classification"). Every function is piecewise linear
between control points and **clamped** to its end values outside them (VTK/Slicer behaviour):

* colour ``c(v) ∈ [0, 1]³`` — control points ``(v, r, g, b)``. RGB is stored in **0..1**
  (VTK's convention); JSON may give 0..255 with ``"rgb_scale": 255``;
* scalar opacity ``a(v) ∈ [0, 1]`` — control points ``(v, a)``;
* optional gradient opacity ``G(|∇f|) ∈ [0, 1]`` — control points ``(|∇f|, factor)``, with
  ``|∇f|`` in data units per world unit (VTK's ``SetGradientOpacity``). The simple rule
  "opacity × clamp(|∇f| / g_ref, 0, 1)" is ``gradient_opacity=((0, 0), (g_ref, 1))``;
* optional gradient weight ``w(v) ∈ [0, 1]`` — control points ``(v, w)``: how much the
  gradient opacity applies at value ``v`` (default 1 everywhere, which is VTK's rule).

The voxel opacity is (``w ≡ 1`` gives VTK's ``a(v)·G(|∇f|)``)::

    A_v = clamp( a(v) · (1 − w(v) + w(v) · G(|∇f|)), 0, 1 )

``w`` lets one preset show faint skin *surfaces* (gradient-modulated) next to a lesion or bone
whose homogeneous interior must stay opaque.

``units`` says what the control-point values mean: ``"data"`` (the volume's own values, used
as they are), ``"HU"`` (Hounsfield units) or ``"MR"`` (Slicer's MR scale); the last two are
mapped onto a volume's values by :mod:`sharecast.classify._mapping` before use.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ._errors import TransferFunctionError

__all__ = ["TransferFunction", "TransferFunctionError", "UNITS"]

#: Allowed values of :attr:`TransferFunction.units`.
UNITS = ("data", "HU", "MR")

_FORMAT = "sharecast-transfer-function"
_VERSION = 1


def _points(
    name: str, pts: object, width: int, lo: float | None, hi: float | None, x_min: float | None
) -> tuple[tuple[float, ...], ...]:
    """Validate control points: ``width`` numbers each, strictly increasing first column."""
    try:
        arr = np.asarray(pts, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TransferFunctionError(f"{name}: control points must be numbers ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] < 1:
        raise TransferFunctionError(
            f"{name}: expected a list of at least one point of {width} numbers each, "
            f"got an array of shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise TransferFunctionError(f"{name}: control points must be finite numbers")
    x = arr[:, 0]
    bad = np.nonzero(np.diff(x) <= 0)[0]
    if bad.size:
        i = int(bad[0])
        raise TransferFunctionError(
            f"{name}: control points must be sorted by strictly increasing position; "
            f"point {i + 1} at {x[i + 1]:g} does not come after point {i} at {x[i]:g}"
        )
    if x_min is not None and x[0] < x_min:
        raise TransferFunctionError(f"{name}: positions must be >= {x_min:g}, got {x[0]:g}")
    y = arr[:, 1:]
    if lo is not None and hi is not None and (np.any(y < lo) or np.any(y > hi)):
        j = int(np.nonzero(np.any((y < lo) | (y > hi), axis=1))[0][0])
        raise TransferFunctionError(
            f"{name}: point {j} at {x[j]:g} has value(s) {y[j].tolist()} outside [{lo:g}, {hi:g}]"
        )
    return tuple(tuple(float(v) for v in row) for row in arr)


#: Control points: tuples of the same width, sorted by their first number.
Points = tuple[tuple[float, ...], ...]


def _interp(x: np.ndarray, pts: tuple[tuple[float, ...], ...], col: int) -> np.ndarray:
    xp = np.fromiter((p[0] for p in pts), dtype=np.float64, count=len(pts))
    fp = np.fromiter((p[col] for p in pts), dtype=np.float64, count=len(pts))
    return np.asarray(np.interp(x, xp, fp), dtype=np.float64)


@dataclass(frozen=True)
class TransferFunction:
    """Piecewise-linear colour, opacity and (optional) gradient opacity.

    Attributes:
        color: control points ``(v, r, g, b)``, RGB in 0..1, sorted by ``v``.
        opacity: control points ``(v, a)``, ``a`` in 0..1, sorted by ``v``.
        gradient_opacity: control points ``(|∇f|, G)``, ``|∇f| >= 0``, ``G`` in 0..1, or
            ``None`` for no gradient modulation.
        gradient_weight: control points ``(v, w)``, ``w`` in 0..1, or ``None`` (w ≡ 1).
        units: ``"data"``, ``"HU"`` or ``"MR"``: the meaning of the positions ``v``.
        name: short name (used in ``RGBAVolume.source``).
        description: free text (where the numbers came from).
    """

    color: tuple[tuple[float, float, float, float], ...]
    opacity: tuple[tuple[float, float], ...]
    gradient_opacity: tuple[tuple[float, float], ...] | None = None
    gradient_weight: tuple[tuple[float, float], ...] | None = None
    units: str = "data"
    name: str = "custom"
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "color", _points("color", self.color, 4, 0.0, 1.0, None))
        set_(self, "opacity", _points("opacity", self.opacity, 2, 0.0, 1.0, None))
        if self.gradient_opacity is not None:
            set_(
                self,
                "gradient_opacity",
                _points("gradient_opacity", self.gradient_opacity, 2, 0.0, 1.0, 0.0),
            )
        if self.gradient_weight is not None:
            set_(
                self,
                "gradient_weight",
                _points("gradient_weight", self.gradient_weight, 2, 0.0, 1.0, None),
            )
        if self.units not in UNITS:
            raise TransferFunctionError(f"units must be one of {UNITS}, got {self.units!r}")

    # ---- evaluation -------------------------------------------------------------------
    def rgb(self, values: np.ndarray | float) -> np.ndarray:
        """Base colour ``c(v)``: float64 array ``values.shape + (3,)`` in 0..1."""
        v = np.asarray(values, dtype=np.float64)
        return np.stack([_interp(v, self.color, c) for c in (1, 2, 3)], axis=-1)

    def scalar_opacity(self, values: np.ndarray | float) -> np.ndarray:
        """Scalar opacity ``a(v)`` (no gradient term), float64 in 0..1."""
        return _interp(np.asarray(values, dtype=np.float64), self.opacity, 1)

    def gradient_factor(
        self, values: np.ndarray | float, grad_mag: np.ndarray | float
    ) -> np.ndarray:
        """The gradient term ``1 − w(v) + w(v)·G(|∇f|)`` (1 where there is no modulation)."""
        v = np.asarray(values, dtype=np.float64)
        if self.gradient_opacity is None:
            return np.ones(np.broadcast_shapes(v.shape, np.shape(grad_mag)))
        g = _interp(np.asarray(grad_mag, dtype=np.float64), self.gradient_opacity, 1)
        if self.gradient_weight is None:
            return np.broadcast_to(g, np.broadcast_shapes(v.shape, g.shape)).copy()
        w = _interp(v, self.gradient_weight, 1)
        out: np.ndarray = 1.0 - w + w * g
        return out

    def alpha(
        self, values: np.ndarray | float, grad_mag: np.ndarray | float | None = None
    ) -> np.ndarray:
        """Voxel opacity ``A_v = clamp(a(v)·(1 − w(v) + w(v)·G(|∇f|)), 0, 1)`` (float64).

        ``grad_mag`` is required when the function has a gradient opacity.
        """
        a = self.scalar_opacity(values)
        if self.gradient_opacity is None:
            return a
        if grad_mag is None:
            raise TransferFunctionError(
                f"transfer function {self.name!r} modulates opacity by gradient magnitude: "
                "pass grad_mag"
            )
        out: np.ndarray = np.clip(a * self.gradient_factor(values, grad_mag), 0.0, 1.0)
        return out

    # ---- transformations --------------------------------------------------------------
    def remapped(self, scale: float, offset: float, *, units: str = "data") -> TransferFunction:
        """The same function on the value axis ``v' = scale·v + offset`` (``scale > 0``).

        Gradient-opacity positions scale by ``scale`` too (``|∇f'| = scale·|∇f|``).
        """
        if not (math.isfinite(scale) and scale > 0 and math.isfinite(offset)):
            raise TransferFunctionError(f"need finite scale > 0 and offset, got {scale}, {offset}")

        def mv(pts: Points | None) -> Any:  # same widths as pts
            return None if pts is None else tuple((scale * p[0] + offset, *p[1:]) for p in pts)

        go = self.gradient_opacity
        return replace(
            self,
            color=mv(self.color),
            opacity=mv(self.opacity),
            gradient_weight=mv(self.gradient_weight),
            units=units,
            gradient_opacity=None if go is None else tuple((scale * g, f) for g, f in go),
        )

    def with_range(
        self,
        lo: float,
        hi: float,
        rgb: Sequence[float],
        opacity: float,
        *,
        ramp: float | None = None,
        name: str | None = None,
    ) -> TransferFunction:
        """Paint the value range ``[lo, hi]`` one colour and opacity (e.g. a lesion).

        Inside ``[lo, hi]``: colour ``rgb`` (0..1), opacity ``opacity``, gradient weight 0
        (the painted region is opaque in its interior, not only at its surface). Outside
        ``[lo − ramp, hi + ramp]`` the function is unchanged; in between it ramps linearly.
        ``ramp`` defaults to ``min(1e-3 · span, (hi − lo) / 4)`` where ``span`` is the extent
        of the control points (``1e-3 · span`` if ``hi == lo``).
        """
        lo, hi, opacity = float(lo), float(hi), float(opacity)
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
            raise TransferFunctionError(f"range must be finite with lo <= hi, got [{lo}, {hi}]")
        if ramp is None:
            xs = [p[0] for p in self.color + self.opacity]
            span = max(max(xs) - min(xs), abs(lo), abs(hi), 1.0)
            ramp = 1e-3 * span if hi == lo else min(1e-3 * span, (hi - lo) / 4)
        if not (math.isfinite(ramp) and ramp > 0):
            raise TransferFunctionError(f"ramp must be > 0, got {ramp}")
        a, b = lo - ramp, hi + ramp

        def paint(
            pts: Points, inside: tuple[float, ...], col_values: Callable[[np.ndarray], np.ndarray]
        ) -> Any:  # points of the same width as pts
            xs = np.array([a, b])
            edge = [tuple(float(c) for c in col_values(xs)[i]) for i in range(2)]
            inner = [(lo, *inside)] + ([(hi, *inside)] if hi > lo else [])
            return tuple(
                [p for p in pts if p[0] < a]
                + [(a, *edge[0])]
                + inner
                + [(b, *edge[1])]
                + [p for p in pts if p[0] > b]
            )

        rgb_t = tuple(float(c) for c in rgb)
        if len(rgb_t) != 3:
            raise TransferFunctionError(f"rgb must have 3 components, got {rgb!r}")
        color = paint(self.color, rgb_t, self.rgb)
        opac = paint(self.opacity, (opacity,), lambda x: self.scalar_opacity(x)[:, None])
        weight = self.gradient_weight
        if self.gradient_opacity is not None:
            base = weight if weight is not None else ((lo, 1.0),)
            weight = paint(base, (0.0,), lambda x: _interp(x, base, 1)[:, None])
        return replace(
            self,
            color=color,
            opacity=opac,
            gradient_weight=weight,
            name=self.name if name is None else name,
        )

    # ---- JSON -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (the JSON schema of :meth:`to_json`)."""
        return {
            "format": _FORMAT,
            "version": _VERSION,
            "name": self.name,
            "units": self.units,
            "description": self.description,
            "rgb_scale": 1,
            "color": [list(p) for p in self.color],
            "opacity": [list(p) for p in self.opacity],
            "gradient_opacity": None
            if self.gradient_opacity is None
            else [list(p) for p in self.gradient_opacity],
            "gradient_weight": None
            if self.gradient_weight is None
            else [list(p) for p in self.gradient_weight],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TransferFunction:
        """Build from :meth:`to_dict`'s form; ``"rgb_scale": 255`` means colours in 0..255."""
        if not isinstance(d, dict):
            raise TransferFunctionError(f"transfer function JSON must be an object, got {type(d)}")
        if d.get("format", _FORMAT) != _FORMAT or d.get("version", _VERSION) != _VERSION:
            raise TransferFunctionError(
                f"unsupported transfer function format {d.get('format')!r} "
                f"version {d.get('version')!r} (expected {_FORMAT!r} version {_VERSION})"
            )
        known = {
            "format",
            "version",
            "name",
            "units",
            "description",
            "rgb_scale",
            "color",
            "opacity",
            "gradient_opacity",
            "gradient_weight",
        }
        unknown = sorted(set(d) - known)
        if unknown:
            raise TransferFunctionError(
                f"unknown transfer function keys {unknown}; known: {sorted(known)}"
            )
        for key in ("color", "opacity"):
            if key not in d:
                raise TransferFunctionError(f"transfer function JSON needs {key!r} points")
        scale = d.get("rgb_scale", 1)
        if scale not in (1, 255):
            raise TransferFunctionError(f"rgb_scale must be 1 or 255, got {scale!r}")
        color = d["color"]
        if scale == 255:
            try:
                color = [[p[0]] + [c / 255.0 for c in p[1:]] for p in color]
            except (TypeError, IndexError):
                raise TransferFunctionError("color: each point must be [v, r, g, b]") from None
        return cls(
            color=color,
            opacity=d["opacity"],
            gradient_opacity=d.get("gradient_opacity"),
            gradient_weight=d.get("gradient_weight"),
            units=d.get("units", "data"),
            name=str(d.get("name", "custom")),
            description=str(d.get("description", "")),
        )

    def to_json(self, *, indent: int | None = 2) -> str:
        """JSON text; :meth:`from_json` reads it back to an equal function."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> TransferFunction:
        """Parse JSON text (see :meth:`to_dict` for the keys)."""
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise TransferFunctionError(f"transfer function is not valid JSON: {exc}") from None
        return cls.from_dict(d)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_json` to ``path``."""
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(self.to_json())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TransferFunction:
        """Read a JSON file written by :meth:`save` (or by hand)."""
        with open(path, encoding="utf-8") as fh:
            return cls.from_json(fh.read())

    @classmethod
    def from_slicer(
        cls,
        scalar_opacity: str,
        color_transfer: str,
        gradient_opacity: str | None = None,
        **kw: Any,
    ) -> TransferFunction:
        """Build from 3D Slicer's ``presets.xml`` / ``.vp`` strings (``"n x1 y1 x2 y2 …"``).

        ``n`` counts the numbers that follow: pairs ``(x, a)`` for opacity, quadruples
        ``(x, r, g, b)`` for colour. A gradient opacity that is 1 everywhere (Slicer's usual
        ``"4 0 1 255 1"``) is dropped (no modulation).
        """

        def parse(s: str, width: int, what: str) -> Any:  # points; the constructor checks them
            try:
                nums = [float(t) for t in s.split()]
            except ValueError:
                raise TransferFunctionError(f"{what}: not a list of numbers: {s!r}") from None
            n = int(nums[0]) if nums else -1
            if n != len(nums) - 1 or n % width or n == 0:
                raise TransferFunctionError(
                    f"{what}: count {nums[0] if nums else None} does not match "
                    f"{len(nums) - 1} numbers in groups of {width}"
                )
            return [nums[1 + i : 1 + i + width] for i in range(0, n, width)]

        go = None if gradient_opacity is None else parse(gradient_opacity, 2, "gradientOpacity")
        if go is not None and all(p[1] == 1.0 for p in go):
            go = None
        return cls(
            color=parse(color_transfer, 4, "colorTransfer"),
            opacity=parse(scalar_opacity, 2, "scalarOpacity"),
            gradient_opacity=go,
            **kw,
        )
