"""Test helpers for the datacenter's lazily loaded bricks: the views the brick tests render,
through a datacenter's cache and from the dense share volume."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from sharecast.classify import RGBAVolume, classify
from sharecast.render import Camera, ViewOptions, orbit
from sharecast.schemes import render_share
from sharecast.volume import shepp_logan_phantom


def embedded_phantom(shape: tuple[int, int, int], at: tuple[int, int, int]) -> RGBAVolume:
    """The 40³ colour-coded phantom placed at voxel ``at`` (z, y, x) of an empty grid of
    ``shape`` (absent bricks around it), its opacity rounded to k/255 (what the sparse wire
    format carries), spacing (1, 1.1, 0.9)."""
    ph = classify(shepp_logan_phantom(40), "colour-coded")
    rgb = np.zeros((*shape, 3), np.uint8)
    alpha = np.zeros(shape, np.float32)
    box = tuple(slice(a, a + 40) for a in at)
    rgb[box] = ph.rgb
    a8 = np.rint(ph.alpha.astype(np.float64) * 255).astype(np.uint8)
    alpha[box] = a8.astype(np.float32) / np.float32(255)
    return RGBAVolume(rgb, alpha, spacing=(1.0, 1.1, 0.9))


def cams(rgba) -> Iterator[Camera]:
    """A perspective and a parallel view from two sides, 40 × 36."""
    for az, el, proj in ((30.0, 15.0, "perspective"), (250.0, -30.0, "parallel")):
        yield orbit(
            rgba.alpha.shape, rgba.spacing, rgba.origin, azimuth=az, elevation=el,
            width=40, height=36, projection=proj,
        )  # fmt: skip


def dc_frames(dc, rgba, crops: Sequence[ViewOptions]) -> list[np.ndarray]:
    """Share images of volume "vol" from datacenter ``dc``'s cache, per camera and crop."""
    out = []
    for cam in cams(rgba):
        for opts in crops:
            item, lock = dc.cache.frame("vol", opts)
            try:
                out.append(render_share(item.sv, cam, prepared=item.prepared, options=opts).values)
            finally:
                lock.release()
    return out


def dense_frames(sv, rgba, crops: Sequence[ViewOptions]) -> list[np.ndarray]:
    """The same share images from the dense share volume ``sv``."""
    return [render_share(sv, cam, options=o).values for cam in cams(rgba) for o in crops]
