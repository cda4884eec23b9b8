"""What the schemes share: block-wise sharing, input checks, opacity consensus, results."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..classify import RGBAVolume
from ..render import Geometry, PreparedOpacity
from ._params import SchemeParams
from ._types import IncompatibleShares, InsufficientShares, Recovery, ShareImage, ShareVolume

#: voxels shared per block, so share creation of a 256³ volume stays within memory
BLOCK_VOXELS = 1 << 20


def split_blocks(
    rgba: RGBAVolume,
    params: SchemeParams,
    split: Callable[[np.ndarray], np.ndarray],
    *,
    dtype: np.dtype[Any],
    channels: int,
    volume_id: str,
    progress: Callable[[float], None] | None,
) -> list[ShareVolume]:
    """Share ``rgba.rgb`` block by block: ``split(rgb (m, 3) uint8) -> (n, m, channels)``.

    Returns the n share volumes (share p at x = p, opacity copied into each); only one
    block of random coefficients is in memory at a time.
    """
    nvox = rgba.alpha.size
    flat = rgba.rgb.reshape(nvox, 3)
    out = [np.empty((nvox, channels), dtype=dtype) for _ in range(params.n)]
    for b0 in range(0, nvox, BLOCK_VOXELS):
        b1 = min(nvox, b0 + BLOCK_VOXELS)
        s = split(flat[b0:b1])
        for p in range(params.n):
            out[p][b0:b1] = s[p].reshape(b1 - b0, channels)
        if progress:
            progress(b1 / nvox)
    shape = rgba.alpha.shape
    return [
        ShareVolume(
            params,
            p + 1,
            out[p].reshape(shape + (channels,)),
            rgba.alpha,
            rgba.spacing,
            rgba.origin,
            volume_id,
        )
        for p in range(params.n)
    ]


def check_images(
    images: Sequence[ShareImage], params: SchemeParams | None = None
) -> tuple[SchemeParams, list[ShareImage]]:
    """Images sorted by x, after checking they belong together and number at least k."""
    imgs = [im for im in images if im is not None]
    if not imgs:
        raise InsufficientShares("no share images to recover from")
    p = params or imgs[0].params
    xs = [im.x for im in imgs]
    if len(set(xs)) != len(xs):
        raise IncompatibleShares(f"duplicate share indices among {sorted(xs)}")
    shape = imgs[0].values.shape
    for im in imgs:
        if im.params != p:
            raise IncompatibleShares(
                f"share {im.x} has parameters {im.params.describe()}, expected {p.describe()}"
            )
        if im.values.shape != shape:
            raise IncompatibleShares(
                f"share {im.x} has shape {im.values.shape}, share {imgs[0].x} {shape}"
            )
        if not (1 <= im.x <= p.n):
            raise IncompatibleShares(f"share index {im.x} outside 1..{p.n}")
        if im.opacity is not None and im.opacity.shape != shape[:2]:
            raise IncompatibleShares(
                f"share {im.x}: opacity shape {im.opacity.shape} != {shape[:2]}"
            )
    if len(imgs) < p.k:
        raise InsufficientShares(
            f"{len(imgs)} share image(s) ({sorted(xs)}) but k = {p.k} are needed to recover"
        )
    return p, sorted(imgs, key=lambda im: im.x)


def opacity_consensus(images: Sequence[ShareImage]) -> tuple[np.ndarray, dict[int, int], int]:
    """Pixel opacity from the images that carry one, compared across them.

    Opacity is identical in every honest share image, so any difference is tampering.
    With three or more opacity images the per-pixel majority wins and the outvoted
    shares are counted as wrong; with two that differ, the pixels are unresolved.
    Returns ``(opacity uint8 (H, W), wrong counts by x, unresolved pixels)``.
    """
    with_op = [im for im in images if im.opacity is not None]
    if not with_op:
        raise InsufficientShares("no share image carries the opacity: ask one datacenter for it")
    stack = np.stack([im.opacity for im in with_op if im.opacity is not None])
    first = stack[0]
    wrong: dict[int, int] = {}
    if len(with_op) == 1 or (stack == first).all():
        return first, wrong, 0
    if len(with_op) == 2:
        diff = int((stack[0] != stack[1]).sum())
        return first, wrong, diff
    # per-pixel majority (mode) over the opacity images
    m = len(with_op)
    votes = (stack[:, None] == stack[None, :]).sum(axis=1)  # (m, H, W)
    best = votes.argmax(axis=0)
    major = np.take_along_axis(stack, best[None], axis=0)[0]
    top = votes.max(axis=0)
    unresolved = int((top * 2 <= m).sum())
    for im, row in zip(with_op, stack, strict=True):
        c = int((row != major).sum())
        if c:
            wrong[im.x] = c
    return major, wrong, unresolved


def prepared_for(sv: ShareVolume, prepared: PreparedOpacity | None) -> PreparedOpacity:
    """The share volume's prepared opacity (built when not given)."""
    if prepared is not None:
        if prepared.geometry.shape != sv.shape:
            raise ValueError("prepared opacity belongs to another volume")
        return prepared
    return PreparedOpacity.build(sv.alpha, Geometry(sv.shape, sv.spacing, sv.origin))


def opacity_u8(alpha: np.ndarray) -> np.ndarray:
    """round(255·A) as uint8 (the wire's opacity)."""
    return np.clip(np.floor(alpha * 255.0 + 0.5), 0, 255).astype(np.uint8)


def finish_recovery(
    rgb: np.ndarray,
    opacity: np.ndarray,
    used: tuple[int, ...],
    wrong: dict[int, int],
    op_wrong: dict[int, int],
    unresolved: int,
    *,
    checked: bool,
    verify: bool,
    notes: Sequence[str] = (),
) -> Recovery:
    """The :class:`Recovery` every scheme returns, from what its decoder found.

    ``wrong``/``op_wrong``: per-share wrong counts from the colour and opacity checks;
    ``unresolved``: inconsistent values that could not be corrected; ``notes``: the
    scheme's own remarks, after the standard one for an unchecked recovery.
    """
    wrong = merge_wrong(wrong, op_wrong)
    named = tuple(x for x, c in wrong.items() if c)
    tampered = bool(named) or unresolved > 0
    msg = list(notes)
    if not checked:
        msg.insert(
            0, "only k shares used: nothing could be checked" if verify else "verification off"
        )
    return Recovery(
        rgb,
        opacity,
        used,
        wrong,
        named,
        bool(named) and unresolved == 0,
        tampered,
        checked and unresolved == 0,
        unresolved,
        "; ".join(msg),
    )


def merge_wrong(*dicts: dict[int, int]) -> dict[int, int]:
    """Sum per-share wrong counts."""
    out: dict[int, int] = {}
    for d in dicts:
        for x, c in d.items():
            if c:
                out[x] = out.get(x, 0) + int(c)
    return dict(sorted(out.items()))
