"""The report's X-ray section: measurements and a figure for the ``xray`` scheme.

:func:`measure_xray` shares one data set's μ (linear map, or HU when the volume says so),
renders one view from every share, recovers it and measures, in one run:

* the recovered ray sum against the plain float ray sum (max error) beside the proven bound;
* the uniformity of one share volume (chi-square over 64 bins of [0, q), its p-value);
* bits per pixel received (k share images, from the encoded bytes) against k·b;
* render time (alternating rounds, medians): the X-ray share render, the plain float ray
  sum and the SR-MPVR share render of the same view (``ct-bone`` preset).

:func:`xray_figure` draws, per data set, the plain ray sum, one share image (uniform noise
over the box's projection), the recovered ray sum, its transmission and the error.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..classify import classify
from ..render import Geometry, PreparedOpacity, orbit
from ..render.shares import ray_sum
from ..schemes import files as share_files
from ..schemes import get_scheme, render_share
from ..schemes.preview import share_preview
from ..schemes.xray import SCHEME as XRAY
from ..schemes.xray import attenuation, view_bound
from ..schemes.xray import recover as xray_recover
from ..volume import load_volume
from .datasets import DATASETS
from .stats import chi_square_uniform
from .timing import compare


@dataclass
class XRayMeasurement:
    """One data set's X-ray figures (times in seconds, medians)."""

    name: str
    size: int
    max_error: float
    bound: float
    chi2: float
    chi2_p: float
    bits_per_pixel: float
    kb: int
    times: dict[str, float]
    pictures: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict[str, object]:
        """``results.json``: the numbers and the ratios, not the pictures."""
        return {
            "name": self.name,
            "size": self.size,
            "max_error": self.max_error,
            "bound": self.bound,
            "within_bound": self.within_bound,
            "chi2": self.chi2,
            "chi2_p": self.chi2_p,
            "bits_per_pixel": self.bits_per_pixel,
            "kb": self.kb,
            "times": self.times,
            "ratio_plain": self.ratio_plain,
            "ratio_mpvr": self.ratio_mpvr,
        }

    @property
    def within_bound(self) -> bool:
        return self.max_error <= self.bound

    @property
    def ratio_plain(self) -> float:
        """X-ray share render / plain float ray sum."""
        return self.times["xray"] / self.times["plain ray sum"]

    @property
    def ratio_mpvr(self) -> float:
        """X-ray share render / SR-MPVR share render."""
        return self.times["xray"] / self.times["mpvr"]


def measure_xray(name: str, data_dir: Path, *, size: int = 256, runs: int = 3) -> XRayMeasurement:
    """Measure the ``xray`` scheme on data set ``name`` (``cthead``, ``bonsai``, ...)."""
    spec = DATASETS[name]
    vol = load_volume(Path(data_dir) / spec.file, spacing=spec.spacing)
    xr = XRAY
    p = xr.params()
    mv = attenuation(vol, d=p.d, mu_max=p.mu_max)
    geom = Geometry(mv.shape, mv.spacing, mv.origin)
    cam = orbit(geom.shape, geom.spacing, geom.origin, azimuth=spec.azimuth,
                elevation=spec.elevation, width=size, height=size, up=spec.up)  # fmt: skip
    shares = xr.share_volume(mv, p)
    chi2, pval = chi_square_uniform(shares[0].values.reshape(-1), p.q)
    images = [render_share(sv, cam) for sv in shares]
    res = xray_recover(images)
    mu32 = np.ascontiguousarray(mv.mu[..., None], dtype=np.float32)
    plain = ray_sum(mv.mu[..., None], geom, cam)[..., 0]
    assert res.ray_sum is not None
    err = float(np.abs(res.ray_sum - plain).max())
    nbytes = sum(len(share_files.encode_image(im)) for im in images[: p.k])
    rgba = classify(vol, "ct-bone")
    prep = PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
    mp = get_scheme("mpvr")
    msv = mp.share_volume(rgba, mp.params())[0]
    cmp = compare(
        {
            "plain ray sum": lambda: ray_sum(mu32, geom, cam),
            "xray": lambda: render_share(shares[0], cam),
            "mpvr": lambda: render_share(msv, cam, prepared=prep),
        },
        runs=runs,
    )
    pics = {
        "plain": res.picture(),  # replaced below by the same window on the plain sum
        "share": share_preview(images[0]),
        "recovered": res.picture(),
        "transmission": res.picture(transmission=True, colormap="inverted"),
        "error": np.abs(res.ray_sum - plain),
    }
    from ..schemes._xray_view import auto_window, picture

    w, lv = auto_window(res.ray_sum, res.ray_sum > 0)
    pics["plain"] = picture(plain, w, lv)
    return XRayMeasurement(
        name, size, err, view_bound(p, geom), chi2, pval, nbytes * 8 / (size * size),
        p.bits_per_pixel, {n: cmp[n].median for n in cmp.names}, pics,
    )  # fmt: skip


def xray_figure(
    results: list[XRayMeasurement] | tuple[XRayMeasurement, ...], path: Path, *, dpi: int = 110
) -> Path:
    """One row per data set: plain, share, recovered, transmission, |error|."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = [
        ("plain", "plain ray sum ∫μ ds"),
        ("share", "one share image"),
        ("recovered", "recovered (k of n)"),
        ("transmission", "exp(−∫μ ds), inverted"),
        ("error", "|recovered − plain|"),
    ]
    fig, axes = plt.subplots(len(results), len(cols), figsize=(3 * len(cols), 3.2 * len(results)))
    axes = np.atleast_2d(axes)
    for r, row in zip(results, axes, strict=True):
        for ax, (key, cap) in zip(row, cols, strict=True):
            img: Any = r.pictures[key]
            ax.imshow(img, cmap="magma" if img.ndim == 2 else None, interpolation="nearest")
            extra = f", max {r.max_error:.1e} (bound {r.bound:.1e})" if key == "error" else ""
            ax.set_title(f"{r.name}: {cap}{extra}", fontsize=7)
            ax.axis("off")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def xray_markdown(results: list[XRayMeasurement], figure: str) -> str:
    """The report's X-ray section as Markdown (table + figure)."""
    lines = ["## Fully hidden mode: secret-shared X-ray (ray sums)", "", xray_table(results)]
    lines += ["", f"![X-ray: plain, one share, recovered, transmission, error]({figure})", ""]
    return "\n".join(lines)


def xray_table(results: list[XRayMeasurement] | tuple[XRayMeasurement, ...]) -> str:
    """One row per data set: error and bound, uniformity, bits per pixel, render times."""
    lines = [
        "| data set | size | max error | bound | χ² (p) one share | bits/px (k·b) | "
        "X-ray ms | plain ray sum ms | SR-MPVR ms | × plain | × SR-MPVR |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        t = r.times
        lines.append(
            f"| {r.name} | {r.size}² | {r.max_error:.2e} | {r.bound:.2e} | "
            f"{r.chi2:.1f} ({r.chi2_p:.2f}) | {r.bits_per_pixel:.1f} ({r.kb}) | "
            f"{t['xray'] * 1e3:.0f} | {t['plain ray sum'] * 1e3:.0f} | {t['mpvr'] * 1e3:.0f} | "
            f"{r.ratio_plain:.2f} | {r.ratio_mpvr:.2f} |"
        )
    return "\n".join(lines)
