"""Tampered share images and the two ways a client can notice (paper 7.1.2, Fig. 9).

Two adversaries:

* :func:`randomize` — a datacenter returns garbage in a region: its share values there are
  replaced by uniformly random values of the share's own range ([0, q) for SR-MPVR,
  [0, max) for SR-MSSS, [0, 65535·10^g] for SR-RSS), from ``os.urandom``;
* :func:`consistent_shift` — **every** datacenter adds the shares of the same colour
  offset δ (the homomorphic attack the paper describes): the share polynomial F(x) gains
  the polynomial of δ with no random part — SR-MPVR: δ·10^(d+f) to every share (mod q);
  SR-MSSS: δ to every share; SR-RSS: 10^g·(δ_R x^t + δ_G x^(t+1) + δ_B x^(t+2)) to share x —
  so every k-subset recovers the same shifted colour and no subset comparison can tell
  (δ is scaled by the public pixel opacity and rounded to integers, so it stays exact).

Two clients: :func:`subset_recoveries` is the paper's — recover from every k-subset and
compare the images; ``sharecast.schemes.recover`` with all n shares is sharecast's
(Reed–Solomon correction for SR-MPVR, residual checks for the others).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..schemes import ShareImage, get_scheme, recover


def central_region(height: int, width: int, fraction: float = 1.0 / 3.0) -> tuple[slice, slice]:
    """The centred rectangle covering ``fraction`` of each image side."""
    h = max(1, int(round(height * fraction)))
    w = max(1, int(round(width * fraction)))
    r0 = (height - h) // 2
    c0 = (width - w) // 2
    return slice(r0, r0 + h), slice(c0, c0 + w)


def randomize(im: ShareImage, region: tuple[slice, slice]) -> ShareImage:
    """``im`` with its values in ``region`` replaced by random values of the share's range."""
    vals = im.values.copy()
    sub = vals[region]
    vals[region] = get_scheme(im.params.scheme).random_values(im, sub.shape)
    return replace(im, values=vals)


def consistent_shift(
    images: Sequence[ShareImage], region: tuple[slice, slice], delta_rgb: tuple[int, int, int]
) -> list[ShareImage]:
    """Every image plus the shares of a colour offset inside ``region``.

    The offset at a pixel is δ'_c = round(δ_c·A) (A = the public pixel opacity, so the
    tint follows the tissue as a real colour change of associated colours would), an
    integer, added as the shares of a polynomial with no random part (module docstring):
    exactly consistent, so every k-subset recovers the same shifted colour.
    """
    out = []
    ref = next((im.opacity for im in images if im.opacity is not None), None)
    if ref is None:
        raise ValueError("no share image carries the opacity")
    sel = np.zeros(ref.shape, dtype=bool)
    sel[region] = True
    a = ref.astype(np.float64) / 255.0
    dlt = [np.where(sel, np.floor(int(dc) * a + 0.5), 0.0).astype(np.int64) for dc in delta_rgb]
    for im in images:
        vals = get_scheme(im.params.scheme).add_colour_offset(im, dlt)
        out.append(replace(im, values=vals))
    return out


@dataclass(frozen=True)
class SubsetComparison:
    """The paper's check: the images recovered from every k-subset, compared."""

    subsets: tuple[tuple[int, ...], ...]
    distinct: int  # how many different images they give
    first_rgb: np.ndarray  # the image from the first subset (1, 2, …, k)

    @property
    def detected(self) -> bool:
        return self.distinct > 1


def subset_recoveries(images: Sequence[ShareImage]) -> SubsetComparison:
    """Recover from every k-subset of ``images`` (no verification) and count the distinct
    images (paper 7.1.2: tampering shows as reconstructions that disagree)."""
    imgs = sorted(images, key=lambda im: im.x)
    k = imgs[0].params.k
    seen: list[np.ndarray] = []
    subsets = []
    first = None
    for sub in itertools.combinations(imgs, k):
        rgb = recover(list(sub), verify=False).rgb
        subsets.append(tuple(im.x for im in sub))
        if first is None:
            first = rgb
        if not any(np.array_equal(rgb, s) for s in seen):
            seen.append(rgb)
    if first is None:
        raise ValueError(f"need at least k = {k} share images, got {len(imgs)}")
    return SubsetComparison(tuple(subsets), len(seen), first)
