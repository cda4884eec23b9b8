"""The owner's pre ray-projection step in one call (DESIGN §1 steps 2–5; paper section 4.1).

``classify(volume, tf)`` computes, per voxel ``v`` (arrays ``[z, y, x]``):

1. ``∇f`` by central differences in world units and ``|∇f|`` (:mod:`._gradient`);
2. base colour ``c(v)`` and opacity ``A_v = clamp(a(v)·(1 − w(v) + w(v)·G(|∇f|)), 0, 1)``
   from the transfer function (:mod:`._transfer`), after mapping a HU/MR preset onto the
   volume's values (:mod:`._mapping`);
3. the shaded colour ``C_v`` (Phong, light fixed in the volume frame, :mod:`._shading`),
   an integer 0..255 per channel — the secrets that the schemes share.

It works in z-slabs of about ``slab_voxels`` voxels (float32, the gradient of each slab using
its neighbour planes), so memory stays near the size of the output plus a few slabs. Integer
volumes are classified through look-up tables indexed by value (exactly the values the
piecewise-linear functions give at those integers); other dtypes through ``numpy.interp``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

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

__all__ = ["classify", "DEFAULT_LIGHT"]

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
    if not isinstance(volume, Volume):
        raise TypeError(f"volume must be a sharecast.volume.Volume, got {type(volume).__name__}")
    phong = Phong() if phong is None else phong
    lvec = unit_light(light)
    if slab_voxels < 1:
        raise ClassifyError(f"slab_voxels must be >= 1, got {slab_voxels}")
    if volume.data.dtype.kind not in "biuf":
        raise TypeError(f"volume data must be numeric (bool, int, float), got {volume.data.dtype}")
    if volume.data.dtype.kind == "b":
        volume = replace(volume, data=volume.data.view(np.uint8))
    data = volume.data
    f = _resolve(volume, tf, mapping, lesion_range, tuple(highlight))
    nz, ny, nx = data.shape
    rgb = np.empty((nz, ny, nx, 3), dtype=np.uint8)
    alpha = np.empty((nz, ny, nx), dtype=np.float32)
    if data.size == 0:
        raise ClassifyError("cannot classify an empty volume")
    vmin, vmax = data.min(), data.max()
    if not (np.isfinite(vmin) and np.isfinite(vmax)):
        raise ClassifyError("volume data contain NaN or infinity; fill or mask them first")
    eps = REL_EPS * (float(vmax) - float(vmin)) / min(volume.spacing)
    need_grad = shading or f.gradient_opacity is not None

    lut = None
    if data.dtype.kind in "iu" and int(vmax) - int(vmin) < _LUT_MAX:
        xs = np.arange(int(vmin), int(vmax) + 1, dtype=np.float64)
        lut = (
            (255.0 * f.rgb(xs)).astype(np.float32),
            f.scalar_opacity(xs).astype(np.float32),
            None if f.gradient_weight is None else _interp(xs, f.gradient_weight, 1),
        )

    step = max(1, slab_voxels // max(1, ny * nx))
    for z0 in range(0, nz, step):
        z1 = min(nz, z0 + step)
        v = data[z0:z1]
        if lut is not None:
            idx = v.astype(np.intp)
            if int(vmin) != 0:
                idx -= int(vmin)
            base, a = lut[0][idx], lut[1][idx]
            w = None if lut[2] is None else lut[2][idx]
        else:
            base = (255.0 * f.rgb(v)).astype(np.float32)
            a = f.scalar_opacity(v).astype(np.float32)
            w = None if f.gradient_weight is None else _interp(v, f.gradient_weight, 1)
        if need_grad:
            g = gradient_block(data, volume.spacing, z0, z1)
            mag = gradient_magnitude(g)
        if f.gradient_opacity is not None:
            fac = _interp(mag, f.gradient_opacity, 1)
            if w is not None:
                fac = 1.0 - w + w * fac
            a = np.clip(a * fac, 0.0, 1.0).astype(np.float32)
        alpha[z0:z1] = a
        rgb[z0:z1] = shade(base, g, mag, lvec, phong, eps) if shading else quantize(base)
        if progress is not None:
            progress(z1 / nz)

    shading_txt = (
        f"phong(ka={phong.ambient:g}, kd={phong.diffuse:g}, ks={phong.specular:g}, "
        f"n={phong.power:g}, {'two' if phong.two_sided else 'one'}-sided, "
        f"light=({lvec[0]:.4g}, {lvec[1]:.4g}, {lvec[2]:.4g}))"
        if shading
        else "none"
    )
    src = volume.source or "volume"
    return RGBAVolume(
        rgb=rgb,
        alpha=alpha,
        spacing=volume.spacing,
        origin=volume.origin,
        source=f"{src} | transfer function {f.name} | shading {shading_txt}",
        meta={"transfer_function": f.name, "shading": shading_txt},
    )
