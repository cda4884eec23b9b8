"""``--crop`` and ``--mask``: share-time withholding for ``share``, ``publish``, ``render``
and ``exposure`` (:mod:`sharecast.classify._withhold`; SECURITY.md).

Both name voxels in the **file's own index frame** — the dims ``sharecast info`` prints, x
fastest, as 3D Slicer's IJK — whatever the renderer does with the axes (a file whose
orientation is a reflection is rendered with index x reversed; the crop box and the mask
are reversed with it).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from ..classify import CropBox, RGBAVolume, SlabClassifier, WithheldSlabs
    from ..volume import Volume


def _crop_type(text: str) -> CropBox:
    from ..classify import CropBox, WithholdError

    try:
        return CropBox.parse(text)
    except WithholdError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_withhold_args(p: argparse.ArgumentParser) -> None:
    """``--crop X0:X1,Y0:Y1,Z0:Z1`` and ``--mask LABELFILE``."""
    g = p.add_argument_group(
        "withholding",
        "Voxels not needed are withheld before sharing: a withheld voxel gets opacity 0 and "
        "colour 0 (--mask) or is cut away (--crop), so no datacenter sees its opacity (the "
        "anatomy, the face) or its colour. Indices are the file's own (as `sharecast info` "
        "prints the dims).",
    )
    g.add_argument(
        "--crop",
        type=_crop_type,
        default=None,
        metavar="X0:X1,Y0:Y1,Z0:Z1",
        help="keep only the voxels x0 <= i < x1, y0 <= j < y1, z0 <= k < z1 (voxel indices; "
        "an empty bound is the edge, e.g. ':,:,40:'); the shared grid is the box",
    )
    g.add_argument(
        "--mask",
        type=Path,
        default=None,
        metavar="LABELFILE",
        help="a label volume of the same grid (any format `sharecast info` reads): voxels "
        "labelled 0 get opacity 0 and colour 0 before sharing",
    )


def load_mask(path: Path, volume: Volume) -> np.ndarray:
    """The keep-mask (``label != 0``, shape ``(nz, ny, nx)``) of label file ``path`` for
    ``volume`` as :func:`load_from_args` returned it (maybe with index x reversed)."""
    import numpy as np

    keep: np.ndarray = np.asarray(label_data(path, volume)) != 0
    return keep


def label_data(path: Path, volume: Volume, *, lazy: bool = False) -> np.ndarray:
    """The labels of ``path`` in ``volume``'s index frame, shape ``(nz, ny, nx)``
    (checked to share its grid); ``lazy``: memory-mapped where the format allows (then a
    view, read slab by slab)."""
    import numpy as np

    from ..classify import WithholdError
    from ..volume import load_volume
    from ..volume.orientation import right_handed

    lab = load_volume(str(path), lazy=True) if lazy else load_volume(str(path))
    if lab.dims != volume.dims:
        raise WithholdError(
            f"--mask {path}: dims {'x'.join(map(str, lab.dims))} differ from the volume's "
            f"{'x'.join(map(str, volume.dims))}"
        )
    if lab.direction is not None and volume.direction is not None:
        lab = right_handed(lab)  # reversed exactly when the volume was (same geometry)
        same = (
            np.allclose(lab.direction_matrix, volume.direction_matrix, atol=1e-4)
            and np.allclose(lab.spacing, volume.spacing, rtol=1e-4)
            and np.allclose(lab.origin, volume.origin, atol=1e-3 * min(volume.spacing))
        )
        if not same:
            raise WithholdError(
                f"--mask {path}: its orientation, spacing or origin differ from the volume's "
                "(resample the labels onto the volume's grid first)"
            )
        data = lab.data
    elif volume.meta.get("index_x_reversed"):
        data = lab.data[:, :, ::-1]
    else:
        data = lab.data
    return data


def withhold_from_args(args: argparse.Namespace, volume: Volume, rgba: RGBAVolume) -> RGBAVolume:
    """``rgba`` with ``--mask`` and ``--crop`` applied (itself without them)."""
    from ..classify import withhold

    crop: CropBox | None = getattr(args, "crop", None)
    mask_path: Path | None = getattr(args, "mask", None)
    if crop is None and mask_path is None:
        return rgba
    keep = None if mask_path is None else load_mask(mask_path, volume)
    if crop is not None and volume.meta.get("index_x_reversed"):
        crop = crop.flipped_x(volume.dims[0])
    out = withhold(rgba, keep=keep, crop=crop, direction=volume.direction)
    kept = int((out.alpha > 0).sum())
    if getattr(args, "quiet", False):
        return out
    print(
        f"withheld: {rgba.alpha.size - out.alpha.size} voxels cut away, "
        f"{int((rgba.alpha > 0).sum()) - kept} visible voxels withheld in all, "
        f"{kept} visible voxels shared"
    )
    return out


def withheld_slabs_from_args(
    args: argparse.Namespace, volume: Volume, classifier: SlabClassifier
) -> WithheldSlabs | None:
    """``--mask`` and ``--crop`` slab by slab (the label file read lazily), or None
    without them: what :func:`withhold_from_args` does, in bounded memory."""
    from ..classify import WithheldSlabs

    crop: CropBox | None = getattr(args, "crop", None)
    mask_path: Path | None = getattr(args, "mask", None)
    if crop is None and mask_path is None:
        return None
    keep = None if mask_path is None else label_data(mask_path, volume, lazy=True)
    if crop is not None and volume.meta.get("index_x_reversed"):
        crop = crop.flipped_x(volume.dims[0])
    return WithheldSlabs(classifier, keep=keep, crop=crop, direction=volume.direction)
