"""The owner's pre ray-projection step in one call (DESIGN §1 steps 2–5; paper section 4.1).

``classify(volume, tf)`` computes, per voxel ``v`` (arrays ``[z, y, x]``):

1. ``∇f`` by central differences in world units and ``|∇f|`` (:mod:`._gradient`);
2. base colour ``c(v)`` and opacity ``A_v = clamp(a(v)·(1 − w(v) + w(v)·G(|∇f|)), 0, 1)``
   from the transfer function (:mod:`._transfer`), after mapping a HU/MR preset onto the
   volume's values (:mod:`._mapping`);
3. the shaded colour ``C_v`` (Phong, light fixed in the volume frame, :mod:`._shading`),
   an integer 0..255 per channel — the secrets that the schemes share.

:class:`SlabClassifier` (``classify_slabs``) hands the same result out slab by slab
(bounded memory, for streamed sharing), with the opacity's 8-bit wire form
(:func:`opacity_u8`).  It works in z-slabs of about ``slab_voxels`` voxels (float32,
the gradient of each slab using its neighbour planes), so memory stays near the size of
the output plus a few slabs. Integer volumes are classified through look-up tables indexed
by value (exactly the values the piecewise-linear functions give at those integers); other
dtypes through ``numpy.interp``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..volume import Volume
from ._errors import ClassifyError
from ._gradient import REL_EPS, gradient_block, gradient_magnitude
from ._highlight import Highlight
from ._mapping import value_mapping
from ._presets import apply_highlights, get_preset
from ._shading import Phong, quantize, shade, unit_light
from ._transfer import TransferFunction, TransferFunctionError, _interp
from ._types import RGBAVolume

__all__ = [
    "classify",
    "classify_slabs",
    "ClassifiedSlab",
    "SlabClassifier",
    "opacity_u8",
    "value_range",
    "DEFAULT_LIGHT",
]

#: Default light direction (towards the light) in the volume frame, x, y, z.
DEFAULT_LIGHT = (1.0, 1.0, 1.0)
_LUT_MAX = 1 << 20  # integer volumes spanning at most this many values use look-up tables


def _resolve(
    volume: Volume,
    tf: TransferFunction | str,
    mapping: str,
    lesion_range: Sequence[float] | None,
    highlight: Sequence[Highlight],
) -> TransferFunction:
    if isinstance(tf, str):
        return get_preset(
            tf, volume, mapping=mapping, lesion_range=lesion_range, highlight=highlight
        )
    if not isinstance(tf, TransferFunction):
        raise TypeError(f"tf must be a TransferFunction or a preset name, got {type(tf).__name__}")
    if lesion_range is not None:
        raise TransferFunctionError(
            "lesion_range applies only to the preset 'colour-coded'; "
            "paint a TransferFunction with its with_range()"
        )
    if tf.units != "data":
        m = value_mapping(volume, tf.units, mapping)
        tf = tf.remapped(m.scale, m.offset)
    return apply_highlights(tf, highlight)


def opacity_u8(alpha: np.ndarray) -> np.ndarray:
    """The 8-bit opacity a share volume carries: ``round(255·A)`` (half to even, in
    float64), so that ``u8 / 255`` in float32 is what every renderer then uses."""
    out: np.ndarray = np.rint(np.asarray(alpha, dtype=np.float64) * 255.0).astype(np.uint8)
    return out


@dataclass(frozen=True)
class ClassifiedSlab:
    """Rows ``z0 … z1 − 1`` of the classified volume: ``rgb`` uint8 ``(z1 − z0, ny, nx, 3)``,
    ``alpha`` float32 and its 8-bit wire form ``alpha_u8`` (:func:`opacity_u8`)."""

    z0: int
    z1: int
    rgb: np.ndarray
    alpha: np.ndarray

    @property
    def alpha_u8(self) -> np.ndarray:
        return opacity_u8(self.alpha)


def value_range(data: np.ndarray, *, slab_voxels: int = 1 << 22) -> tuple[Any, Any]:
    """``(min, max)`` of ``data`` read z-slab by z-slab (a memory-mapped volume is never
    read whole into memory)."""
    nz, ny, nx = data.shape
    step = max(1, slab_voxels // max(1, ny * nx))
    lo = hi = None
    for z0 in range(0, nz, step):
        v = data[z0 : z0 + step]
        a, b = v.min(), v.max()
        if not (np.isfinite(a) and np.isfinite(b)):
            return a, b  # NaN or infinity: the caller refuses the volume
        lo = a if lo is None or a < lo else lo
        hi = b if hi is None or b > hi else hi
    return lo, hi


class SlabClassifier:
    """The classification of one volume, z-slab by z-slab (what :func:`classify` does, with
    the output handed out per slab instead of kept).

    ``classify_slab(z0, z1)`` returns a :class:`ClassifiedSlab`, bit-identical to rows
    ``z0:z1`` of :func:`classify` for any slab boundaries (the z gradient of a slab reads
    its neighbour planes ``z0 − 1`` and ``z1``); iterating yields slabs of ``slab`` planes.
    Memory: the slab's output and its float32 temporaries (about 60 bytes per voxel of
    the slab), never the whole volume.  Arguments as :func:`classify`.
    """

    def __init__(
        self,
        volume: Volume,
        tf: TransferFunction | str,
        *,
        shading: bool = True,
        light: Sequence[float] = DEFAULT_LIGHT,
        phong: Phong | None = None,
        mapping: str = "auto",
        lesion_range: Sequence[float] | None = None,
        highlight: Sequence[Highlight] = (),
        slab: int = 64,
    ) -> None:
        if not isinstance(volume, Volume):
            raise TypeError(
                f"volume must be a sharecast.volume.Volume, got {type(volume).__name__}"
            )
        self.phong = Phong() if phong is None else phong
        self.lvec = unit_light(light)
        if slab < 1:
            raise ClassifyError(f"slab must be >= 1 planes, got {slab}")
        self.slab = int(slab)
        if volume.data.dtype.kind not in "biuf":
            raise TypeError(
                f"volume data must be numeric (bool, int, float), got {volume.data.dtype}"
            )
        if volume.data.dtype.kind == "b":
            volume = replace(volume, data=volume.data.view(np.uint8))
        self.volume = volume
        data = volume.data
        self.f = f = _resolve(volume, tf, mapping, lesion_range, tuple(highlight))
        if data.size == 0:
            raise ClassifyError("cannot classify an empty volume")
        vmin, vmax = value_range(data)
        if not (np.isfinite(vmin) and np.isfinite(vmax)):
            raise ClassifyError("volume data contain NaN or infinity; fill or mask them first")
        self.vmin = vmin
        self.eps = REL_EPS * (float(vmax) - float(vmin)) / min(volume.spacing)
        self.shading = shading
        self.need_grad = shading or f.gradient_opacity is not None
        self.lut = None
        if data.dtype.kind in "iu" and int(vmax) - int(vmin) < _LUT_MAX:
            xs = np.arange(int(vmin), int(vmax) + 1, dtype=np.float64)
            self.lut = (
                (255.0 * f.rgb(xs)).astype(np.float32),
                f.scalar_opacity(xs).astype(np.float32),
                None if f.gradient_weight is None else _interp(xs, f.gradient_weight, 1),
            )

    @property
    def shape(self) -> tuple[int, int, int]:
        nz, ny, nx = self.volume.data.shape
        return (nz, ny, nx)

    def classify_slab(self, z0: int, z1: int) -> ClassifiedSlab:
        """Rows ``z0:z1`` classified and shaded."""
        data, f, lut = self.volume.data, self.f, self.lut
        v = data[z0:z1]
        if lut is not None:
            idx = v.astype(np.intp)
            if int(self.vmin) != 0:
                idx -= int(self.vmin)
            base, a = lut[0][idx], lut[1][idx]
            w = None if lut[2] is None else lut[2][idx]
        else:
            base = (255.0 * f.rgb(v)).astype(np.float32)
            a = f.scalar_opacity(v).astype(np.float32)
            w = None if f.gradient_weight is None else _interp(v, f.gradient_weight, 1)
        if self.need_grad:
            g = gradient_block(data, self.volume.spacing, z0, z1)
            mag = gradient_magnitude(g)
        if f.gradient_opacity is not None:
            fac = _interp(mag, f.gradient_opacity, 1)
            if w is not None:
                fac = 1.0 - w + w * fac
            a = np.clip(a * fac, 0.0, 1.0).astype(np.float32)
        rgb = (
            shade(base, g, mag, self.lvec, self.phong, self.eps) if self.shading else quantize(base)
        )
        return ClassifiedSlab(z0, z1, rgb, np.ascontiguousarray(a, dtype=np.float32))

    def bounds(self) -> list[tuple[int, int]]:
        """The slabs ``(z0, z1)`` of :meth:`__iter__`."""
        nz = self.shape[0]
        return [(z0, min(nz, z0 + self.slab)) for z0 in range(0, nz, self.slab)]

    def __iter__(self) -> Iterator[ClassifiedSlab]:
        for z0, z1 in self.bounds():
            yield self.classify_slab(z0, z1)

    def describe(self) -> tuple[str, dict[str, Any]]:
        """The ``source`` text and ``meta`` of :func:`classify`'s result."""
        phong, lvec = self.phong, self.lvec
        shading_txt = (
            f"phong(ka={phong.ambient:g}, kd={phong.diffuse:g}, ks={phong.specular:g}, "
            f"n={phong.power:g}, {'two' if phong.two_sided else 'one'}-sided, "
            f"light=({lvec[0]:.4g}, {lvec[1]:.4g}, {lvec[2]:.4g}))"
            if self.shading
            else "none"
        )
        src = self.volume.source or "volume"
        return (
            f"{src} | transfer function {self.f.name} | shading {shading_txt}",
            {"transfer_function": self.f.name, "shading": shading_txt},
        )


def classify_slabs(volume: Volume, tf: TransferFunction | str, **kw: Any) -> SlabClassifier:
    """A :class:`SlabClassifier`: iterate it for the classified slabs (keywords as
    :func:`classify`, plus ``slab``: planes per slab, default 64 = one brick)."""
    return SlabClassifier(volume, tf, **kw)


def classify(
    volume: Volume,
    tf: TransferFunction | str,
    *,
    shading: bool = True,
    light: Sequence[float] = DEFAULT_LIGHT,
    phong: Phong | None = None,
    mapping: str = "auto",
    lesion_range: Sequence[float] | None = None,
    highlight: Sequence[Highlight] = (),
    progress: Callable[[float], None] | None = None,
    slab_voxels: int = 1 << 21,
) -> RGBAVolume:
    """Pre-classify and shade a scalar volume into an :class:`RGBAVolume`.

    Args:
        volume: the scalar volume (``data[z, y, x]``, spacing ``(dx, dy, dz)``).
        tf: a :class:`TransferFunction` (mapped onto the data if its units are HU/MR) or a
            preset name / ``.json`` path for :func:`get_preset`.
        shading: Phong-shade (True) or use the base colour ``floor(255·c + 1/2)`` (False).
        light: direction towards the light ``(x, y, z)`` in the volume frame (normalised).
        phong: coefficients; default ``Phong()`` (k_a 0.3, k_d 0.7, k_s 0.2, n 16, two-sided).
        mapping: how a HU/MR preset is mapped onto the values (:func:`value_mapping`).
        lesion_range: ``(lo, hi)`` in the volume's values for the ``colour-coded`` preset
            (default ``volume.meta["lesion_range"]``).
        highlight: value ranges (volume values) painted in their colour over the transfer
            function (:class:`Highlight`, ``--highlight LO:HI[:COLOUR]``).
        progress: called with the fraction done (0 < f <= 1) after each slab.
        slab_voxels: about how many voxels to process at a time.

    Returns:
        ``RGBAVolume`` with ``rgb`` uint8 ``(nz, ny, nx, 3)``, ``alpha`` float32 in [0, 1],
        the volume's spacing and origin, ``source`` naming volume, transfer function and
        shading, and ``meta`` with the same (no patient metadata, no colours).
    """
    if slab_voxels < 1:
        raise ClassifyError(f"slab_voxels must be >= 1, got {slab_voxels}")
    if isinstance(volume, Volume) and volume.data.ndim == 3:
        _, ny, nx = volume.data.shape
    else:
        ny = nx = 1
    sc = SlabClassifier(
        volume,
        tf,
        shading=shading,
        light=light,
        phong=phong,
        mapping=mapping,
        lesion_range=lesion_range,
        highlight=highlight,
        slab=max(1, slab_voxels // max(1, ny * nx)),
    )
    nz = sc.shape[0]
    rgb = np.empty(sc.shape + (3,), dtype=np.uint8)
    alpha = np.empty(sc.shape, dtype=np.float32)
    for z0, z1 in sc.bounds():
        out = sc.classify_slab(z0, z1)
        rgb[z0:z1] = out.rgb
        alpha[z0:z1] = out.alpha
        if progress is not None:
            progress(z1 / nz)
    source, meta = sc.describe()
    return RGBAVolume(
        rgb=rgb,
        alpha=alpha,
        spacing=sc.volume.spacing,
        origin=sc.volume.origin,
        source=source,
        meta=meta,
    )
