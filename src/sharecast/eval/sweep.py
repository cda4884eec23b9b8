"""Quality against data overhead (paper Fig. 10): one point per parameter choice.

* **SR-MPVR over (d, f)** — the overhead depends on d + f only (b = ⌈log2 q⌉, q the
  smallest prime above (255 + ε_max)·10^(d+f)); the paper plots the best PSNR at each
  overhead. Shamir sharing is linear mod q, so the image the client recovers from any k
  shares is Σ_i O_i^(f) Σ_v D_v^(d) C_v mod q decoded — the same for every n, k and every
  draw of the random coefficients. Each point is therefore computed from the colours
  themselves (:func:`mpvr_point`), which costs one render instead of k; :func:`mpvr_check`
  verifies bit for bit, in the same run, that a real (3, 5) share → render → recover gives
  the same image. Points below Theorem 1's bound are measured on purpose, so the mod-q
  kernel is called directly (``render_share`` refuses a view whose rays are longer than
  eq. 15 allows).
* **SR-RSS over g** — real (3, 4, 5) shares (their values do not depend on g), rendered
  and rounded at each g, recovered from every 4-subset.
* **SR-MSSS float32 / float64** — real (3, 5) shares at each share-image precision,
  recovered from every 3-subset.

Overheads come from the measured bytes of k share images (:mod:`.overhead`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np

from ..field import max_samples_eq15
from ..render import Camera, PreparedOpacity, RenderedImage, max_samples_per_ray
from ..render.shares import render_mod_q
from ..schemes import MPVRParams, ShareImage, ShareVolume, get_scheme, recover, render_share
from ..schemes._common import opacity_u8
from ..schemes.mpvr import decode_fixed_point, fixed_point_values
from .metrics import ImageQuality, compare_images
from .overhead import FrameBytes, measure_frame


@dataclass(frozen=True)
class SweepPoint:
    """One parameter choice: measured bytes and the image quality it gives."""

    scheme: str
    label: str
    setting: dict[str, int]
    frame: FrameBytes
    quality: ImageQuality  # the paper's subset: shares 1..k
    worst: ImageQuality  # the worst k-subset (the same as quality for SR-MPVR)
    theorem1: bool | None = None  # SR-MPVR: every ray within eq. 15's sample bound
    over_limit: int = 0  # SR-MPVR: recovered values above (255 + ε_max)·10^(d+f)

    @property
    def overhead(self) -> float:
        return self.frame.overhead

    def to_dict(self) -> dict[str, object]:
        return {
            "scheme": self.scheme,
            "label": self.label,
            "setting": self.setting,
            "frame": self.frame.to_dict(),
            "overhead": self.overhead,
            "quality": self.quality.to_dict(),
            "worst": self.worst.to_dict(),
            "theorem1": self.theorem1,
            "over_limit": self.over_limit,
        }


def mpvr_point(
    rgb: np.ndarray,
    prep: PreparedOpacity,
    cam: Camera,
    plain: RenderedImage,
    d: int,
    f: int,
    *,
    k: int = 3,
    n: int = 5,
) -> tuple[SweepPoint, np.ndarray]:
    """SR-MPVR (k, n) at (d, f) from the colours themselves; bytes of k share images at its b.

    ``rgb`` is the colour volume (nz, ny, nx, 3).  Any k honest shares recover exactly the
    decoded fixed-point composite of the colours (:func:`~sharecast.schemes.mpvr.
    fixed_point_values`), so one render replaces k; :func:`mpvr_check` confirms it with real
    shares in the same run.
    """
    pk = get_scheme("mpvr").params(k, n, d=d, f=f)
    assert isinstance(pk, MPVRParams)
    c, a = fixed_point_values(rgb, prep, cam, pk)
    out, over = decode_fixed_point(c, pk)
    q = compare_images(out, plain.rgb, plain.alpha)
    op = opacity_u8(a)
    frame = measure_frame([ShareImage(pk, x, c, op) for x in range(1, k + 1)])
    cmax = max_samples_eq15(d, f)
    steps = max_samples_per_ray(prep.geometry, prep.geometry.default_step())
    point = SweepPoint(
        "mpvr",
        f"d={d}, f={f}",
        {"d": d, "f": f, "q": pk.q},
        frame,
        q,
        q,
        theorem1=bool(cmax >= 0 and steps <= cmax),
        over_limit=over,
    )
    return point, out


def _mpvr_image(sv: ShareVolume, prep: PreparedOpacity, cam: Camera) -> ShareImage:
    p = sv.params
    assert isinstance(p, MPVRParams)
    c, a = render_mod_q(sv.values, prep, cam, q=p.q, d=p.d, f=p.f, tau=p.tau)
    return ShareImage(p, sv.x, c, opacity_u8(a), sv.volume_id)


def mpvr_check(
    shares: list[ShareVolume], prep: PreparedOpacity, cam: Camera, expected_rgb: np.ndarray
) -> bool:
    """Whether real shares (any k of them) recover exactly ``expected_rgb``."""
    p = shares[0].params
    imgs = [_mpvr_image(sv, prep, cam) for sv in shares[: p.k]]
    return bool(np.array_equal(recover(imgs, verify=False).rgb, expected_rgb))


def _subset_qualities(
    imgs: list[ShareImage], plain: RenderedImage
) -> tuple[ImageQuality, ImageQuality]:
    """Quality from shares 1..k and from the worst k-subset (lowest PSNR)."""
    k = imgs[0].params.k
    first = worst = None
    for sub in itertools.combinations(imgs, k):
        q = compare_images(recover(list(sub), verify=False).rgb, plain.rgb, plain.alpha)
        if first is None:
            first = q
        if worst is None or _worse(q, worst):
            worst = q
    return first, worst  # type: ignore[return-value]


def _worse(a: ImageQuality, b: ImageQuality) -> bool:
    return (a.psnr_db, -a.max_error) < (b.psnr_db, -b.max_error)


def rss_point(
    shares: list[ShareVolume], prep: PreparedOpacity, cam: Camera, plain: RenderedImage, g: int
) -> SweepPoint:
    """SR-RSS with share images rounded to g decimals, every 4-subset recovered."""
    p = shares[0].params.with_(g=g)
    imgs = [render_share(replace(sv, params=p), cam, prepared=prep) for sv in shares]
    first, worst = _subset_qualities(imgs, plain)
    frame = measure_frame(imgs[: p.k])
    return SweepPoint("rss", f"g={g}", {"g": g}, frame, first, worst)


def msss_point(
    shares: list[ShareVolume],
    prep: PreparedOpacity,
    cam: Camera,
    plain: RenderedImage,
    precision: int,
) -> SweepPoint:
    """SR-MSSS with float32 or float64 share images, every k-subset recovered."""
    p = shares[0].params.with_(precision=precision)
    imgs = [render_share(replace(sv, params=p), cam, prepared=prep) for sv in shares]
    first, worst = _subset_qualities(imgs, plain)
    frame = measure_frame(imgs[: p.k])
    return SweepPoint("msss", f"float{precision}", {"precision": precision}, frame, first, worst)


def best_per_overhead(points: list[SweepPoint]) -> list[SweepPoint]:
    """The best point (highest PSNR, then lowest max error) at each distinct overhead."""
    best: dict[float, SweepPoint] = {}
    for pt in points:
        key = round(pt.overhead, 9)
        cur = best.get(key)
        if cur is None or _worse(cur.quality, pt.quality):
            best[key] = pt
    return [best[k] for k in sorted(best)]
