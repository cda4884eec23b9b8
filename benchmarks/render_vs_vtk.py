"""sharecast's plain renderer against VTK's ``vtkFixedPointVolumeRayCastMapper``.

Both renderers get **the same pre-classified volume** (RGB = sharecast's shaded colour C_v,
opacity A_v), the same world step, the same camera and the same image size, and run
alternately (VTK, sharecast, VTK, …; median of ``--runs`` rounds after a warm-up round).
Printed: ms per frame of each, the ratio sharecast / VTK (below
1: sharecast is faster) and the mean absolute difference of the two images (0..255 scale)
as a check that they show the same thing. Images go to ``benchmarks/out/``.

VTK side (CPU ray casting; the render window only displays the finished image), in
:class:`sharecast.eval.vtk_reference.VtkRenderer` (shared with ``sharecast evaluate``):

* headless through EGL (``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``, set before vtk is
  imported; set it to ``vtkOSOpenGLRenderWindow`` yourself to use OSMesa), off-screen;
* input: a 4-component ``unsigned char`` ``vtkImageData`` (R, G, B = C_v, A = round(255·A_v))
  with ``IndependentComponentsOff``: the mapper uses RGB directly and the 4th component
  through the scalar opacity function, here the identity ramp 0..255 → 0..1; shading off
  (the colours are already shaded), linear interpolation;
* sample distance = sharecast's step, ``ScalarOpacityUnitDistance`` = step (so VTK's opacity
  correction ``1 − (1 − a)^(step / unit)`` is the identity, as in sharecast), auto-adjust off,
  image sample distance 1, no geometry intermixing, ``--threads`` threads;
* the space-leaping volume is built single-threaded at set-up (a VTK bug with dependent
  components and several threads skips whole regions: :meth:`VtkRenderer._build_space_leaping`);
* camera: position = eye, focal point = target, view up, view angle = fov_y (vertical), a
  clipping range enclosing the whole volume; black background. Only ``Render()`` is timed.

sharecast side: ``sharecast.render.render(rgba, camera, step=…, prepared=…)``, the
:class:`~sharecast.render.PreparedOpacity` (opacity and skipping grid) built once, outside
the timing, as a datacenter does per volume; the engine limited to ``--threads`` threads
(``sharecast.engine.set_threads``).

The RGBA volume comes from ``sharecast.volume.load_volume`` + ``sharecast.classify.classify``
(bonsai: a data-unit transfer function defined here, CT head: the ``ct-bone`` preset, both
Phong-shaded with the default light).

SR-MPVR: the datacenter's share renderer (``render_mod_q`` on one real share volume of a
(2, 2) sharing, the same loop and opacity data as the plain renderer) at sharecast's exact
termination T < 0.5·10^−6 and at VTK's T < 255/32768 (``mpvr-share`` / ``mpvr-tau=vtk``):
the interactive-frame target is ``mpvr-tau=vtk`` ≤ 1.0× VTK. Termination is decided from
the same float transmittance in both (``sharecast.render.ViewOptions.tau``), so a share
rendered at VTK's τ recovers to the plain render at that τ (within Theorem 1's 1 level).
Both sharecast renderers use the default per-pixel jitter (``ViewOptions.jitter``).

SR-MSSS and SR-RSS: one datacenter's share render of a real share volume (``render_share``:
three int32-valued float channels, one 16-bit channel) at VTK's τ (``msss-tau=vtk``,
``rss-tau=vtk``). X-ray: the secret-shared ray sum of one share of μ (``xray-share``:
fixed point mod q, every sample, no termination) against the plain float ray sum of the
same μ (``raysum-plain``), μ = 0.02·A_v mm⁻¹ from the volume's opacity; its ratio is
``xray-share`` / ``raysum-plain``.

Beside the wall-time table, every candidate's **CPU time** (``time.process_time``: all
threads of the process, so VTK's and the engine's workers alike) is printed as medians and
ratios to VTK: on a loaded shared machine the CPU-time ratio is the steadier figure.

``--profile`` adds sharecast variants to the same alternation (no skipping, VTK's
termination threshold 255/32768, half the samples, one thread, and ray generation alone) to show
where the time goes.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")  # before vtk import
# (sharecast.eval.vtk_reference sets the same default when it is imported)

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import OUT_DIR, common_parser, compare, dump_json, print_table  # noqa: E402

# the VTK side lives in the package (the report uses it too); vtk itself is imported lazily
from sharecast.eval.vtk_reference import VTK_TAU, VtkRenderer, window_kind  # noqa: E402

# Bonsai (uint8): leaves green and translucent, trunk brown, pot opaque grey. Data units.
BONSAI_COLOR = (
    (0.0, 0.10, 0.35, 0.10),
    (50.0, 0.20, 0.60, 0.15),
    (90.0, 0.35, 0.70, 0.20),
    (120.0, 0.55, 0.35, 0.15),
    (200.0, 0.80, 0.60, 0.40),
    (255.0, 0.90, 0.90, 0.85),
)
BONSAI_OPACITY = ((0.0, 0.0), (40.0, 0.0), (60.0, 0.08), (100.0, 0.3), (140.0, 0.7), (255.0, 0.9))


@dataclass(frozen=True)
class Dataset:
    """A shared data set and how to classify it."""

    name: str
    file: str  # relative to the data folder
    dims: tuple[int, int, int]  # x, y, z
    dtype: str  # numpy dtype string, byte order included
    spacing: tuple[float, float, float]
    preset: str | None  # a sharecast.classify preset, or None for the bonsai function above
    azimuth: float = 30.0
    elevation: float = 15.0
    up_axis: str = "z"  # the data set's "up" axis in the volume frame (see view_camera)


DATASETS: dict[str, Dataset] = {
    "bonsai": Dataset(
        "bonsai",
        "bonsai/bonsai_256x256x256_uint8.raw.gz",
        (256, 256, 256),
        "u1",
        (1.0, 1.0, 1.0),
        None,
        azimuth=60.0,
        elevation=15.0,
        up_axis="y",
    ),
    "cthead": Dataset(
        "cthead",
        "cthead/cthead_256x256x113_uint16_be.raw.gz",
        (256, 256, 113),
        ">u2",
        (1.0, 1.0, 2.0),
        "ct-bone",
        azimuth=300.0,
        elevation=10.0,
        up_axis="-z",
    ),  # slice 0 is the top of the head
}


def load_rgba(ds: Dataset, path: Path):
    """The pre-classified (Phong-shaded) volume and a description of how it was made."""
    from sharecast.classify import TransferFunction, classify
    from sharecast.volume import load_volume

    vol = load_volume(path, spacing=ds.spacing)
    want = np.dtype(ds.dtype)
    if vol.dims != ds.dims or (vol.data.dtype.kind, vol.data.dtype.itemsize) != (
        want.kind,
        want.itemsize,
    ):
        raise ValueError(
            f"{path}: read as {vol.dims} {vol.data.dtype}, expected {ds.dims} "
            f"{want} (shared/data/README.md)"
        )
    tf = ds.preset or TransferFunction(
        color=BONSAI_COLOR, opacity=BONSAI_OPACITY, units="data", name="bonsai-bench"
    )
    name = tf if isinstance(tf, str) else tf.name
    return classify(vol, tf), f"sharecast.classify.classify(load_volume({path.name}), {name!r})"


def resample(rgba, n: int):
    """The pre-classified volume on an n³ grid over the same extent (nearest voxel: the
    colours and opacities stay those of the data set), for scaling with volume size."""
    from sharecast.classify import RGBAVolume

    nz, ny, nx = rgba.alpha.shape
    idx = [np.minimum((np.arange(n) * (m / n)).astype(np.int64), m - 1) for m in (nz, ny, nx)]
    sel = np.ix_(*idx)
    sp = tuple(float(s * m / n) for s, m in zip(rgba.spacing, (nx, ny, nz), strict=True))
    return RGBAVolume(
        np.ascontiguousarray(rgba.rgb[sel]),
        np.ascontiguousarray(rgba.alpha[sel]),
        sp,
        rgba.origin,
        rgba.source,
    )


def view_camera(ds: Dataset, rgba, size: int):
    """The benchmark view: :func:`sharecast.render.orbit` about the axis ``ds.up_axis``.

    For ``up_axis = "z"`` this is ``orbit`` itself. For another axis u (``"x"``, ``"y"``,
    ``"-z"``, …) the same rule is applied in the right-handed frame (e1, e2, u) — (x, y, z)
    for u = z, (y, z, x) for u = x, (z, x, y) for u = y, e1 and e2 swapped for −u: direction
    to the eye ``cos θ (sin φ e1 − cos φ e2) + sin θ u``, distance ``ρ / sin(fov/2)`` (the
    bounding sphere fills the view), view up = u.
    """
    import math

    from sharecast.render import look_at, orbit

    shape, sp, org = rgba.alpha.shape, rgba.spacing, rgba.origin
    if ds.up_axis == "z":
        return orbit(
            shape, sp, org, azimuth=ds.azimuth, elevation=ds.elevation, width=size, height=size
        )
    axis = ds.up_axis.lstrip("+-")
    i1, i2, iu = {"x": (1, 2, 0), "y": (2, 0, 1), "z": (0, 1, 2)}[axis]
    e1, e2, u = (np.eye(3)[i] for i in (i1, i2, iu))
    if ds.up_axis.startswith("-"):
        e1, e2, u = e2, e1, -u
    nz, ny, nx = shape
    ext = np.array([nx - 1, ny - 1, nz - 1]) * np.asarray(sp)
    centre = np.asarray(org) + ext / 2.0
    fov = 30.0
    dist = float(np.linalg.norm(ext)) / 2.0 / math.sin(math.radians(fov) / 2.0)
    az, el = math.radians(ds.azimuth), math.radians(ds.elevation)
    dvec = math.cos(el) * (math.sin(az) * e1 - math.cos(az) * e2) + math.sin(el) * u
    return look_at(
        tuple(centre + dist * dvec), tuple(centre), tuple(u), width=size, height=size, fov_y=fov
    )


# ----------------------------------------------------------------------------- renderers


class SharecastRenderer:
    """``render()`` of one pre-classified volume and camera; keeps the last image."""

    def __init__(
        self,
        rgba,
        camera,
        step: float,
        *,
        tau: float | None = None,
        skip: bool = True,
        prepared=None,
    ) -> None:
        from sharecast.render import DEFAULT_TAU, Geometry, PreparedOpacity

        self.rgba, self.camera, self.step = rgba, camera, step
        self.tau = DEFAULT_TAU if tau is None else tau
        self.skip = skip
        self.prepared = prepared or PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
        self.last = None

    def __call__(self) -> None:
        from sharecast.render import render

        self.last = render(
            self.rgba,
            self.camera,
            step=self.step,
            tau=self.tau,
            skip=self.skip,
            prepared=self.prepared,
        )

    def image(self) -> np.ndarray:
        """Visible colour over black: ⌊C⌋, uint8 (H, W, 3), row 0 at the top."""
        if self.last is None:
            self()
        return self.last.rgb


class MPVRShareRenderer:
    """One datacenter's SR-MPVR share render (``render_mod_q``) of a real share volume."""

    def __init__(self, rgba, camera, step: float, *, tau: float | None = None, prepared=None):
        from sharecast.schemes import get_scheme

        mpvr = get_scheme("mpvr")
        self.params = mpvr.params(2, 2)
        self.sv = mpvr.share_volume(rgba, self.params)[0]
        self.camera, self.step, self.prepared = camera, step, prepared
        self.tau = self.params.tau if tau is None else tau

    def __call__(self) -> None:
        from sharecast.render.shares import render_mod_q

        p = self.params
        render_mod_q(
            self.sv.values,
            self.prepared,
            self.camera,
            q=p.q,
            d=p.d,
            f=p.f,
            step=self.step,
            tau=self.tau,
        )


class ShareRenderer:
    """One datacenter's share render (``render_share``) of share 1 of a real share volume."""

    def __init__(self, scheme: str, rgba, camera, step: float, *, tau: float, prepared=None):
        import dataclasses

        from sharecast.render import ViewOptions
        from sharecast.schemes import default_params, share_volume

        self.sv = share_volume(rgba, default_params(scheme))[0]
        self.camera, self.step, self.prepared = camera, step, prepared
        self.options = dataclasses.replace(ViewOptions(), tau=tau)

    def __call__(self) -> None:
        from sharecast.schemes import render_share

        render_share(
            self.sv, self.camera, step=self.step, prepared=self.prepared, options=self.options
        )


class RaySums:
    """The X-ray pair: the plain float ray sum of μ and one datacenter's share ray sum."""

    def __init__(self, rgba, camera, step: float) -> None:
        from sharecast.render import Geometry
        from sharecast.schemes import default_params, share_volume
        from sharecast.schemes.xray import MuVolume

        mu = np.floor(rgba.alpha.astype(np.float64) * 0.02 * 1e5 + 0.5).astype(np.int64)
        self.mv = MuVolume(mu, 5, rgba.spacing, rgba.origin)
        self.mu = (mu / 1e5)[..., None]
        self.geom = Geometry(mu.shape, rgba.spacing, rgba.origin)
        self.sv = share_volume(self.mv, default_params("xray"))[0]
        self.camera, self.step = camera, step

    def plain(self) -> None:
        from sharecast.render.shares import ray_sum

        ray_sum(self.mu, self.geom, self.camera, step=self.step)

    def share(self) -> None:
        from sharecast.schemes import render_share

        render_share(self.sv, self.camera, step=self.step)


class CpuTimed:
    """A candidate that also records the process CPU time of each call (all threads)."""

    def __init__(self, fn: Callable[[], None]) -> None:
        self.fn = fn
        self.cpu: list[float] = []

    def __call__(self) -> None:
        c0 = time.process_time()
        self.fn()
        self.cpu.append(time.process_time() - c0)


# ----------------------------------------------------------------------------- images


def image_difference(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Mean / max absolute difference (0..255) and the share of pixels off by more than 16."""
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))
    return {
        "mean_abs_diff": float(d.mean()),
        "max_abs_diff": float(d.max()),
        "frac_pixels_over_16": float((d.max(axis=-1) > 16).mean()),
    }


def save_side_by_side(path: Path, images: dict[str, np.ndarray]) -> Path:
    """Images in a row with their names above; ``|a − b|·4`` of the first two last."""
    from PIL import Image, ImageDraw

    names = list(images)
    tiles = [images[n] for n in names]
    if len(tiles) >= 2:
        diff = np.abs(tiles[0].astype(np.int16) - tiles[1].astype(np.int16)) * 4
        tiles.append(np.clip(diff, 0, 255).astype(np.uint8))
        names.append(f"|{names[0]} - {names[1]}| x4")
    h, w = tiles[0].shape[:2]
    pad = 18
    canvas = Image.new("RGB", (w * len(tiles), h + pad), (40, 40, 40))
    draw = ImageDraw.Draw(canvas)
    for i, (n, t) in enumerate(zip(names, tiles, strict=True)):
        canvas.paste(Image.fromarray(t, "RGB"), (i * w, pad))
        draw.text((i * w + 4, 3), n, fill=(230, 230, 230))
    path.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(path)
    return path


# ----------------------------------------------------------------------------- main


def bench_dataset(ds: Dataset, args) -> dict | None:
    from sharecast import engine

    path = Path(args.data) / ds.file
    if not path.exists():
        print(f"[{ds.name}] SKIPPED: data file not found: {path} (use --data DIR)")
        return None
    rgba, how = load_rgba(ds, path)
    if args.volume_size:
        rgba = resample(rgba, args.volume_size)
        how += f", resampled to {args.volume_size}³ (nearest voxel)"
    size = args.size
    camera = view_camera(ds, rgba, size)
    step = float(args.step) if args.step else float(min(rgba.spacing))
    engine.set_threads(args.threads)

    sc = SharecastRenderer(rgba, camera, step)
    prep0 = sc.prepared
    vt = VtkRenderer(rgba, camera, step, args.threads)
    vtk_setup_image = vt.image()  # rendered single-threaded by _build_space_leaping
    # sharecast at its own exact termination threshold (what the secure schemes need), and
    # at VTK's threshold: the like-for-like comparison of the two ray casters
    cands: dict[str, Callable[[], None]] = {
        "vtk": vt,
        "sharecast": sc,
        "sc-tau=vtk": SharecastRenderer(rgba, camera, step, tau=VTK_TAU, prepared=sc.prepared),
        "mpvr-share": MPVRShareRenderer(rgba, camera, step, prepared=sc.prepared),
        "mpvr-tau=vtk": MPVRShareRenderer(rgba, camera, step, tau=VTK_TAU, prepared=sc.prepared),
        "msss-tau=vtk": ShareRenderer("msss", rgba, camera, step, tau=VTK_TAU, prepared=prep0),
        "rss-tau=vtk": ShareRenderer("rss", rgba, camera, step, tau=VTK_TAU, prepared=prep0),
    }
    if not args.no_xray:
        sums = RaySums(rgba, camera, step)
        cands["raysum-plain"] = sums.plain
        cands["xray-share"] = sums.share
    if args.profile:
        prep = sc.prepared
        cands["sc-noskip"] = SharecastRenderer(rgba, camera, step, skip=False, prepared=prep)
        cands["sc-step*2"] = SharecastRenderer(rgba, camera, 2 * step, prepared=prep)

        single = SharecastRenderer(rgba, camera, step, prepared=prep)

        def one_thread() -> None:
            engine.set_threads(1)
            try:
                single()
            finally:
                engine.set_threads(args.threads)

        cands["sc-1thread"] = one_thread

        from sharecast.render import generate_rays

        cands["sc-rays-only"] = lambda: generate_rays(camera, prep.geometry)

    runs = args.runs or (3 if args.quick else 7)
    title = (
        f"{ds.name} {rgba.alpha.shape[::-1]} spacing {tuple(rgba.spacing)}: "
        f"{size}x{size}, step {step:g}, {args.threads} threads"
    )
    print(f"[{ds.name}] volume: {how}")
    print(
        f"[{ds.name}] VTK: vtkFixedPointVolumeRayCastMapper, {window_kind()}, "
        f"dependent 4-component uchar RGBA (pre-classified), shading off"
    )
    timed = {name: CpuTimed(fn) for name, fn in cands.items()}
    warmup = max(1, args.warmup)
    cmp = compare(
        timed, runs=runs, warmup=warmup, meta={"dataset": ds.name, "step": step, "size": size}
    )
    print_table(cmp, title)
    cpu = {name: statistics.median(t.cpu[warmup:]) for name, t in timed.items()}
    print(
        f"[{ds.name}] CPU time (process, all threads), median ms and ratio to VTK: "
        + ", ".join(f"{n} {1e3 * c:.1f} ({c / cpu['vtk']:.3f})" for n, c in cpu.items())
    )
    ratio = cmp["sharecast"].ratio
    vtk_drift = image_difference(vtk_setup_image, vt.image())["max_abs_diff"]
    if vtk_drift > 0:
        print(
            f"[{ds.name}] WARNING: VTK's timed frames differ from its single-threaded set-up "
            f"frame (max {vtk_drift:.0f}): its space-leaping volume was rebuilt"
        )
    diff = image_difference(sc.image(), vt.image())
    png = save_side_by_side(
        OUT_DIR / f"render_vs_vtk_{ds.name}.png", {"sharecast": sc.image(), "vtk": vt.image()}
    )
    same = cmp["sc-tau=vtk"].ratio
    share = cmp["mpvr-tau=vtk"].ratio
    share_cpu = cpu["mpvr-tau=vtk"] / cpu["vtk"]
    print(
        f"[{ds.name}] SR-MPVR share render {cmp['mpvr-share'].median * 1e3:.1f} ms/frame at "
        f"T < 5e-07, {cmp['mpvr-tau=vtk'].median * 1e3:.1f} ms/frame at VTK's T < "
        f"{VTK_TAU:.2e}: ratio share/VTK {share:.3f} at the same threshold "
        f"({'meets' if share <= 1.0 else 'misses'} the target <= 1.0); CPU-time ratio "
        f"{share_cpu:.3f} ({'meets' if share_cpu <= 1.0 else 'misses'})"
    )
    print(
        f"[{ds.name}] sharecast {cmp['sharecast'].median * 1e3:.1f} ms/frame, "
        f"VTK {cmp['vtk'].median * 1e3:.1f} ms/frame, ratio sharecast/VTK {ratio:.3f} "
        f"({'meets' if ratio <= 1.0 else 'misses'} the target <= 1.0) at sharecast's "
        f"termination T < {sc.tau:g}; {same:.3f} at VTK's T < {VTK_TAU:.2e} "
        f"({'meets' if same <= 1.0 else 'misses'})"
    )
    targets = {"sc-tau=vtk": 0.5, "mpvr-tau=vtk": 0.6, "msss-tau=vtk": 0.5, "rss-tau=vtk": 0.5}
    for name, target in targets.items():
        r = cmp[name].ratio
        print(
            f"[{ds.name}] {name}: {cmp[name].median * 1e3:.1f} ms/frame, ratio to VTK {r:.3f} "
            f"(CPU {cpu[name] / cpu['vtk']:.3f}): {'meets' if r <= target else 'misses'} the "
            f"issue-21 target <= {target}"
        )
    xray = None
    if "xray-share" in cmp:
        xray = cmp["xray-share"].median / cmp["raysum-plain"].median
        print(
            f"[{ds.name}] X-ray share ray sum {cmp['xray-share'].median * 1e3:.1f} ms, plain "
            f"float ray sum {cmp['raysum-plain'].median * 1e3:.1f} ms: ratio {xray:.3f} "
            f"({'meets' if xray <= 1.2 else 'misses'} the target <= 1.2)"
        )
    print(
        f"[{ds.name}] image check: mean |sharecast - VTK| = {diff['mean_abs_diff']:.2f} "
        f"(max {diff['max_abs_diff']:.0f}, {100 * diff['frac_pixels_over_16']:.2f}% of pixels "
        f"off by > 16); images: {png}"
    )
    return {
        "comparison": cmp,
        "ratio_sharecast_vtk": ratio,
        "ratio_sharecast_vtk_same_termination": same,
        "ratio_mpvr_share_vtk_same_termination": share,
        "ratio_msss_share_vtk_same_termination": cmp["msss-tau=vtk"].ratio,
        "ratio_rss_share_vtk_same_termination": cmp["rss-tau=vtk"].ratio,
        "ratio_xray_share_plain_raysum": xray,
        "cpu_seconds_median": cpu,
        "cpu_ratio_mpvr_share_vtk_same_termination": share_cpu,
        "cpu_ratio_sharecast_vtk_same_termination": cpu["sc-tau=vtk"] / cpu["vtk"],
        "image": diff,
        "volume": how,
        "vtk_window": window_kind(),
        "vtk_frame_drift": vtk_drift,
        "camera": camera.to_dict(),
        "png": str(png),
        "threads": args.threads,
    }


def main(argv: list[str] | None = None) -> int:
    p = common_parser(__doc__.splitlines()[0])
    p.add_argument("--datasets", nargs="+", default=list(DATASETS), choices=list(DATASETS))
    p.add_argument("--size", type=int, default=None, help="image width = height (default 512)")
    p.add_argument(
        "--step", type=float, default=None, help="world step (default: the smallest spacing)"
    )
    p.add_argument("--threads", type=int, default=2, help="threads for both renderers")
    p.add_argument("--no-xray", action="store_true", help="leave out the X-ray ray sums")
    p.add_argument(
        "--volume-size", type=int, default=None, help="resample the volume to N³ (scaling)"
    )
    p.add_argument(
        "--profile",
        action="store_true",
        help="add sharecast variants (no skipping, VTK's tau, step x2, 1 thread, "
        "ray generation only)",
    )
    args = p.parse_args(argv)
    if args.size is None:
        args.size = 256 if args.quick else 512
    try:
        import vtk  # noqa: F401
    except ImportError as exc:
        print(
            f"render_vs_vtk needs VTK ({exc}): install the bench extra, "
            f"pip install -e '.[bench]' (make bench does)",
            file=sys.stderr,
        )
        return 2
    results = {}
    for name in args.datasets:
        r = bench_dataset(DATASETS[name], args)
        if r is not None:
            results[name] = r
    if args.json:
        print(f"figures written to {dump_json(args.json, results)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
