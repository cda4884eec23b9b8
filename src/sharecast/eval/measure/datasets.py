"""Section 1 — the data sets (paper Table 1) as read and classified."""

from __future__ import annotations

from ...render import max_samples_per_ray
from ..datasets import Dataset, bits_per_voxel
from ..results import DatasetInfo


def dataset_info(ds: Dataset) -> DatasetInfo:
    vol, rgba = ds.volume, ds.rgba
    nz, ny, nx = vol.shape
    step = ds.geometry.default_step()
    return DatasetInfo(
        name=ds.name,
        label=ds.label,
        short=ds.short,
        paper_name=ds.spec.paper_name,
        file=str(ds.path or ""),
        fallback=ds.fallback,
        dims=(nx, ny, nz),
        dtype=str(vol.data.dtype),
        bits_per_voxel=bits_per_voxel(vol),
        bytes=int(vol.data.nbytes),
        value_range=(float(vol.data.min()), float(vol.data.max())),
        spacing=tuple(float(v) for v in vol.spacing),
        preset=ds.preset_name,
        opaque_voxels=float((rgba.alpha > 0).mean()),
        rgba_bytes=int(rgba.rgb.nbytes + rgba.alpha.nbytes),
        note=ds.spec.note,
        step=float(step),
        max_samples_per_ray=int(max_samples_per_ray(ds.geometry, step)),
    )
