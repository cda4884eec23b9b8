"""What the schemes share: block-wise sharing, input checks, binding, opacity consensus,
and the result with its guarantee (policy: :mod:`._guarantee`)."""

from __future__ import annotations

import hashlib
import secrets
import struct
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..classify import RGBAVolume
from ..render import DEFAULT_OPTIONS, Camera, Geometry, PreparedOpacity, ViewOptions
from ..sharing import ResidualCheckResult
from ._guarantee import Guarantee, Level, resolve_correction
from ._params import SchemeParams
from ._types import IncompatibleShares, InsufficientShares, Recovery, ShareImage, ShareVolume


def new_sharing_nonce() -> str:
    """A fresh random sharing nonce: 32 hex digits (128 bits, CSPRNG)."""
    return secrets.token_hex(16)


def view_digest(
    camera: Camera, step: float | None = None, options: ViewOptions | None = None
) -> str:
    """BLAKE2b-128 (32 hex digits) of the view a share image is rendered for.

    Covers eye, target, up, width, height, projection, fov_y, parallel_scale, the
    requested sampling step (``None``: the volume's default) and the view-time controls
    (:meth:`ViewOptions.digest`; ``None`` means the defaults), packed as IEEE doubles and
    integers — the same bytes on the client (the camera it asks for) and the datacenter
    (the camera it parsed from the request), so a share image of another view is refused.
    """
    d = camera.to_dict()
    h = hashlib.blake2b(digest_size=16, person=b"sharecast-view")
    vec = [*d["eye"], *d["target"], *d["up"], d["fov_y"], d["parallel_scale"]]
    h.update(struct.pack("<11d", *(float(v) for v in vec)))
    h.update(struct.pack("<II", int(d["width"]), int(d["height"])))
    h.update(str(d["projection"]).encode())
    h.update(b"\x00" if step is None else b"\x01" + struct.pack("<d", float(step)))
    h.update((options if options is not None else DEFAULT_OPTIONS).digest().encode())
    return h.hexdigest()


#: voxels shared per block, so share creation of a 256³ volume stays within memory
BLOCK_VOXELS = 1 << 20


def element_ids(ids: np.ndarray, channels: int) -> np.ndarray:
    """Global numbers of the (voxel, channel) elements of voxels ``ids``: v·C + c."""
    v = np.asarray(ids, dtype=np.int64)
    if channels == 1:
        return v
    out: np.ndarray = (v[:, None] * channels + np.arange(channels, dtype=np.int64)).reshape(-1)
    return out


def split_blocks(
    rgba: RGBAVolume,
    params: SchemeParams,
    split: Callable[[np.ndarray, np.ndarray], np.ndarray],
    *,
    dtype: np.dtype[Any],
    channels: int,
    volume_id: str,
    progress: Callable[[float], None] | None,
) -> list[ShareVolume]:
    """Share ``rgba.rgb`` block by block: ``split(rgb (m, 3) uint8, ids (m,)) -> (n, m,
    channels)``, ``ids`` the voxels' C-order numbers (the scheme's
    :meth:`~sharecast.schemes.Scheme.share_secrets`).

    Returns the n share volumes (share p at x = p, opacity copied into each, one fresh
    sharing nonce in all); only one block of random coefficients is in memory at a time.
    """
    nonce = new_sharing_nonce()
    nvox = rgba.alpha.size
    flat = rgba.rgb.reshape(nvox, 3)
    out = [np.empty((nvox, channels), dtype=dtype) for _ in range(params.n)]
    for b0 in range(0, nvox, BLOCK_VOXELS):
        b1 = min(nvox, b0 + BLOCK_VOXELS)
        s = split(flat[b0:b1], np.arange(b0, b1, dtype=np.int64))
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
            nonce,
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
    check_binding(imgs)
    if len(imgs) < p.k:
        raise InsufficientShares(
            f"{len(imgs)} share image(s) ({sorted(xs)}) but k = {p.k} are needed to recover"
        )
    return p, sorted(imgs, key=lambda im: im.x)


def check_binding(images: Sequence[ShareImage]) -> None:
    """Refuse share images bound to different volumes, sharings or views.

    Not tampering: the images do not belong to one recovery (a user error), so nobody is
    blamed.  Raises :class:`IncompatibleShares` naming the field and the shares.
    """
    if not images:
        return
    ref = images[0]
    for what, attr in (
        ("volume", "volume_id"),
        ("sharing (sharing nonce)", "sharing_nonce"),
        ("view (camera and step)", "view_hash"),
    ):
        groups: dict[str, list[int]] = {}
        for im in images:
            groups.setdefault(getattr(im, attr), []).append(im.x)
        if len(groups) > 1:
            desc = "; ".join(
                f"share(s) {xs}: {val[:16] + ('…' if len(val) > 16 else '') if val else 'none'}"
                for val, xs in groups.items()
            )
            raise IncompatibleShares(
                f"share images of different {what.split(' ')[0]}s cannot be combined "
                f"({attr} differs: {desc}); give share images rendered from one "
                f"{what} (share {ref.x} sets the reference)"
            )


def opacity_consensus(
    images: Sequence[ShareImage], t: int | None = None, k: int = 1
) -> tuple[np.ndarray, dict[int, int], int]:
    """Pixel opacity from the images that carry one, compared across them.

    Opacity is identical in every honest share image, so any difference is tampering:
    a repetition code over the m images with an opacity.  At a pixel where at most ``t``
    images disagree with the others (``t`` the recovery's correction radius, default
    ⌊(m − 1)/2⌋, and at most m − k so that k − 1 colluders plus t never outvote the
    honest images), the majority wins and the outvoted shares are counted as wrong; where
    more disagree, the pixel is unresolved (detected).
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
    m = len(with_op)
    radius = (m - 1) // 2 if t is None else min(int(t), (m - 1) // 2, max(0, m - k))
    # per-pixel majority (mode) over the opacity images
    votes = (stack[:, None] == stack[None, :]).sum(axis=1)  # (m, H, W)
    best = votes.argmax(axis=0)
    major = np.take_along_axis(stack, best[None], axis=0)[0]
    top = votes.max(axis=0)
    bad = m - top > radius  # more than t images disagree with the most common value
    unresolved = int((bad & (top < m)).sum())
    for im, row in zip(with_op, stack, strict=True):
        c = int(((row != major) & ~bad).sum())
        if c:
            wrong[im.x] = c
    return major, wrong, unresolved


def prepared_for(sv: ShareVolume, prepared: PreparedOpacity | None) -> PreparedOpacity:
    """The share volume's prepared opacity (built when not given)."""
    if prepared is not None:
        if prepared.geometry.shape != sv.shape:
            raise ValueError("prepared opacity belongs to another volume")
        return prepared
    if sv.grid_shape is not None:
        raise ValueError("a bricked share volume renders only with its prepared opacity")
    return PreparedOpacity.build(sv.alpha, Geometry(sv.shape, sv.spacing, sv.origin))


def opacity_u8(alpha: np.ndarray) -> np.ndarray:
    """round(255·A) as uint8 (the wire's opacity)."""
    out: np.ndarray = np.clip(np.floor(alpha * 255.0 + 0.5), 0, 255).astype(np.uint8)
    return out


def outside_range(y: np.ndarray, hi: Sequence[float] | Sequence[int]) -> np.ndarray:
    """bool (m, ...): ``not (0 <= y[j] <= hi[j])`` for share rows y (m, ...), one bound per
    row (per share number x: the largest value an honest share image at x can hold).

    Written as the negation of the range test so that NaN and ±inf are outside: a value no
    honest datacenter sends is marked wrong, never compared (a NaN would pass ``y > hi``)."""
    h = np.asarray(hi).reshape((len(hi),) + (1,) * (y.ndim - 1))
    out: np.ndarray = ~((y >= 0) & (y <= h))
    return out


def range_findings(
    xs: Sequence[int], invalid: np.ndarray, what: str
) -> tuple[dict[int, int], list[str]]:
    """Per-share counts of the values ``invalid`` (m, ...) marks, and the remark that names
    them (``what``: the range, in words).  A value outside the range honest share images
    take proves that its datacenter sent something other than its share image, so naming
    it never blames an honest datacenter."""
    counts = invalid.reshape(len(xs), -1).sum(axis=1)
    found = {int(x): int(c) for x, c in zip(xs, counts, strict=True) if c}
    if not found:
        return {}, []
    return found, [
        f"share(s) {sorted(found)} sent {int(counts.sum())} value(s) outside {what}, "
        "which no honest share image holds"
    ]


def bound_share_image(
    params: SchemeParams,
    sv: ShareVolume,
    values: np.ndarray,
    opacity: np.ndarray | None,
    *,
    camera: Camera,
    step: float | None,
    options: ViewOptions | None,
    view_id: str,
) -> ShareImage:
    """Datacenter p's share image of ``sv`` for one view, bound (issue 9.5) to its volume
    id, its sharing (the share volume's sharing nonce) and its view
    (:func:`view_digest` of camera, step and view options); ``opacity`` uint8 or None."""
    return ShareImage(
        params,
        sv.x,
        values,
        opacity,
        sv.volume_id,
        view_id,
        sv.sharing_nonce,
        view_digest(camera, step, options),
    )


def correction_for(r: int, k: int, correct: int | None, verify: bool) -> tuple[int, bool]:
    """``(t, assumed)`` for a recovery from r images (:func:`._guarantee.resolve_correction`;
    0 when nothing is checked)."""
    if not verify or r <= k:
        return 0, False
    try:
        return resolve_correction(r, k, correct)
    except ValueError as exc:
        raise IncompatibleShares(str(exc)) from None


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
    k: int,
    t: int = 0,
    assumed: bool = False,
    corrected_values: int = 0,
    notes: Sequence[str] = (),
    remarks: Sequence[str] = (),
    caveat: str = "",
) -> Recovery:
    """The :class:`Recovery` every scheme returns, from what its decoder found.

    ``wrong``/``op_wrong``: per-share wrong counts from the colour and opacity checks
    (values corrected around, with radius ``t``); ``unresolved``: inconsistent values that
    could not be corrected; ``corrected_values``: values where some share was corrected;
    ``notes``: the scheme's own remarks (in ``message``); ``remarks``: why values are
    unresolved (in the guarantee's text); ``caveat``: how far an accepted image may be off
    (:meth:`Guarantee.checked`).
    """
    wrong = merge_wrong(wrong, op_wrong)
    named = tuple(x for x, c in wrong.items() if c)
    tampered = bool(named) or unresolved > 0
    msg = list(notes)
    if not checked:
        msg.insert(
            0, "only k shares used: nothing could be checked" if verify else "verification off"
        )
    if checked:
        g = Guarantee.checked(
            len(used),
            k,
            t,
            assumed=assumed,
            named=named,
            corrected_values=max(corrected_values, max(wrong.values(), default=0)),
            unresolved=unresolved,
            remarks=tuple(remarks),
            caveat=caveat,
        )
    elif unresolved:  # nothing cross-checked, but a value no honest share gives (range)
        why = "; ".join(remarks) or "inconsistent opacity"
        g = Guarantee(
            Level.DETECTED,
            len(used),
            k,
            0,
            0,
            f"TAMPERING DETECTED: {unresolved} value(s) impossible for honest shares ({why}); "
            "the image must not be trusted",
        )
    else:
        g = Guarantee.unchecked(len(used), k, verify=verify)
    return Recovery(
        rgb,
        opacity,
        used,
        wrong,
        named,
        g.level == "corrected",
        tampered,
        g.level == "verified",
        unresolved,
        "; ".join(msg),
        g,
    )


def merge_wrong(*dicts: dict[int, int]) -> dict[int, int]:
    """Sum per-share wrong counts."""
    out: dict[int, int] = {}
    for d in dicts:
        for x, c in d.items():
            if c:
                out[x] = out.get(x, 0) + int(c)
    return dict(sorted(out.items()))


def tolerance_caveat(
    res: ResidualCheckResult, rows: Sequence[int], scale: float, offset: float = 0.0
) -> str:
    """What the residual tolerance leaves open in an accepted real-valued image, in words
    (SR-MSSS: row 0, scale 1, offset ε = 2^−10; SR-RSS: rows t..t+2, scale 10^g).

    Colour channel = ⌊a_row / scale + offset⌋ clipped to 0..255.  B_row ≥ |a_row − a_row of
    the honest shares| is the residual check's shift bound
    (:meth:`~sharecast.sharing.ResidualCheckResult.coefficient_bound`, derived in
    :mod:`sharecast.sharing._residual`): where ⌊a/scale + offset ± B/scale⌋ (clipped) differ,
    shares moved within their tolerance could have moved that channel by up to
    L = ⌊a/s + o + B/s⌋ − ⌊a/s + o − B/s⌋ levels; everywhere else the channel is the one the
    honest shares give.  The exact bound is computed only where the one-pass cap
    (:meth:`~sharecast.sharing.ResidualCheckResult.coefficient_bound_cap`) leaves a floor
    open.  Returns "" when no accepted value is in doubt."""
    accepted = ~res.ambiguous
    n, levels, top = 0, 0, 0.0
    for row in rows:
        c = res.coefficients[row] / scale + offset
        cap = res.coefficient_bound_cap(row) / scale
        maybe = accepted & ~(
            np.clip(np.floor(c - cap), 0, 255) == np.clip(np.floor(c + cap), 0, 255)
        )
        if not maybe.any():
            continue
        b = res.coefficient_bound(row, maybe) / scale
        cm = c[maybe]
        lo = np.clip(np.floor(cm - b), 0, 255)
        hi = np.clip(np.floor(cm + b), 0, 255)
        doubt = ~(hi == lo)  # NaN (never expected) counts as doubt
        if doubt.any():
            n += int(doubt.sum())
            levels = max(levels, int(np.nan_to_num(hi - lo, nan=255.0)[doubt].max()))
            top = max(top, float(np.nan_to_num(b[doubt], nan=np.inf).max()))
    if not n:
        return ""
    return (
        f"{n} colour value(s) lie within the share tolerance (±{top:.2g} level) of a level "
        f"boundary: each may be up to {levels} level(s) from the honest shares' colour, "
        "every other value is exactly theirs"
    )
