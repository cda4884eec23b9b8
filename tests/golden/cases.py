"""The golden render cases (issue 21, point 3: bit-identity across render engines).

One definition of every case, of its inputs and of how it is computed, shared by
``make_golden.py`` (records the outputs into ``golden.npz``) and
``tests/test_engine_golden.py`` (re-renders every case and compares, bit for bit).

**Public API only.** A case is computed through the render API that every engine keeps:
``sharecast.render`` (``render``, ``composite``, ``render_float_shares``,
``render_mod_q``, ``PreparedOpacity``, ``Camera``, ``orbit``, ``ViewOptions``,
``Geometry``), ``sharecast.render.shares`` (``render_raysum_mod_q``, ``ray_sum``),
``sharecast.render.bricks.bricked`` (held brick pools, packed or not),
``sharecast.render.bricked.bricked_values`` (sort-last bricks) and
``sharecast.schemes`` (``ShareVolume``, ``render_share``, ``recover``) — never a kernel
module, so the same cases run unchanged against another engine.

**Inputs.** Three real data sets of ``../shared/data`` (:data:`DATASETS`), classified
with a preset. Share-like values for the low-level share renderers are a splitmix64
hash of (seed, voxel index) (:func:`hash_values`: plain numpy integer arithmetic, the
same on every platform and numpy version). Real share volumes (``scheme`` cases) come
from a CSPRNG-style sampler, so they are *stored* in ``golden.npz`` (``input/…``,
strided small volumes of the same data sets: :func:`small_rgba`): the test renders the
stored volumes, never re-shares. Jitter is the renderers' deterministic per-pixel hash
(``ViewOptions.jitter``; it has no seed). The constants (q, d, f, share ranges) are
written out, not read from the schemes' defaults, so the goldens do not move with a
default.

A case may declare ``same_as``: a case whose outputs it must equal bit for bit by
design (sort-last bricks of the loop's segment edge 64, held pools, packed pools, exact
skipping, exact integer partials). Its outputs are not stored twice: the test compares it
with the other case's golden arrays.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "golden.npz"
RECORD = HERE / "golden.json"
ROOT = HERE.parents[1]
DATA_DIR = Path(os.environ.get("SHARECAST_DATA", ROOT.parent / "shared" / "data"))

#: image size of every camera but ``axisp`` (one pixel more each way: odd sizes put a
#: column and a row of rays exactly on the axis); deliberately not square
W, H = 32, 24
#: the orbit views' zoom (1: the bounding sphere fits; the data fill more of the image)
ZOOM = 1.7

# -- constants (today's scheme defaults, written out; make_golden checks them) ----------

#: SR-MPVR: q = choose_q(4, 6), d = 4, f = 6 (the int64 fast path)
Q, D, F = 2_560_000_000_013, 4, 6
#: a prime below 2^11: outside the fast path's range, so render_mod_q takes the wide path
Q_SMALL = 2039
#: choose_q(5, 8) with d = 5, f = 8: mpvr_fast_path_ok is false (the checked wide path)
Q_58, D_58, F_58 = 2_560_000_000_000_013, 5, 8
#: the X-ray scheme's q and f
XRAY_Q, XRAY_F = 4_398_046_511_119, 5
#: VTK's interactive τ (255/32768, an exact binary fraction) and the default τ 0.5·10^−6
ITAU = 255.0 / 32768.0
DTAU = 0.5e-6
#: μ = MU_SCALE · (scalar value) for the plain float ray sum
MU_SCALE = 1.0 / 256.0

#: share-like values kind -> (channels, dtype, high (inclusive), seed)
HASHED: dict[str, tuple[int, Any, int, int]] = {
    "msss": (3, np.int32, 30975, 101),  # SR-MSSS volume shares
    "rss": (1, np.uint16, 65535, 102),  # SR-RSS volume shares
    "int64f": (3, np.int64, (1 << 40) - 1, 103),  # wide float shares
    "mpvr": (3, np.int64, Q - 1, 104),
    "mpvr_qsmall": (3, np.int64, Q_SMALL - 1, 105),
    "mpvr_58": (3, np.int64, Q_58 - 1, 106),
    "xray": (1, np.int64, XRAY_Q - 1, 107),
}

#: the real sharings (today's default parameters, written out)
SCHEME_PARAMS: dict[str, dict[str, int]] = {
    "mpvr": {"k": 3, "n": 5, "d": D, "f": F, "q": Q},
    "msss": {"k": 3, "n": 5, "coef_min": 257, "coef_max": 1024, "precision": 64},
    "rss": {"k": 4, "n": 5, "coef_min": 0, "coef_max": 26010, "g": 2},
    "xray": {"k": 3, "n": 5, "d": 5, "f": XRAY_F, "mu_max": 10_000, "q": XRAY_Q},
}
#: the stored share volumes: "<scheme>-<data set>" (strided small volume of the data set)
SHARE_SETS = ("mpvr-mr", "mpvr-nuc", "msss-sq", "msss-nuc", "rss-mr", "rss-sq", "xray-nuc",
              "xray-sq")  # fmt: skip


def scheme_params(scheme: str) -> Any:
    """The :data:`SCHEME_PARAMS` of ``scheme`` as its parameter object."""
    from sharecast.schemes import get_scheme

    d = dict(SCHEME_PARAMS[scheme])
    k, n = d.pop("k"), d.pop("n")
    return get_scheme(scheme).params(k, n, **d)


# -- data sets ---------------------------------------------------------------------------


@dataclass(frozen=True)
class DataSet:
    """A real data set of ``../shared/data`` classified with ``preset``, then cut to
    ``crop`` ((z0, z1), (y0, y1), (x0, x1), or None); ``shape`` (nz, ny, nx) is after the
    crop. ``stride``: the step of the small volume the stored share volumes are of."""

    key: str
    file: str
    preset: str
    shape: tuple[int, int, int]
    spacing: tuple[float, float, float]
    crop: tuple[tuple[int, int], tuple[int, int], tuple[int, int]] | None = None
    stride: int = 3

    @property
    def origin(self) -> tuple[float, float, float]:
        """World position of voxel [0, 0, 0] after the crop (the file's origin is 0)."""
        if self.crop is None:
            return (0.0, 0.0, 0.0)
        (z0, _), (y0, _), (x0, _) = self.crop
        sx, sy, sz = self.spacing
        return (x0 * sx, y0 * sy, z0 * sz)

    def point(self, fx: float, fy: float, fz: float) -> list[float]:
        """The world point at fractions of the box of voxel centres (3 decimals)."""
        nz, ny, nx = self.shape
        ext = ((nx - 1) * self.spacing[0], (ny - 1) * self.spacing[1], (nz - 1) * self.spacing[2])
        return [round(o + f * e, 3) for o, f, e in zip(self.origin, (fx, fy, fz), ext, strict=True)]

    def box(self, x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> list[float]:
        """A crop box (x0, x1, y0, y1, z0, z1) from fractions of the extent."""
        lo, hi = self.point(x0, y0, z0), self.point(x1, y1, z1)
        return [lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]]

    def clip(self, f: tuple[float, float, float], normal: list[float]) -> dict[str, Any]:
        """A clip plane through the point at fractions ``f``."""
        return {"point": self.point(*f), "normal": normal}


DATASETS: dict[str, DataSet] = {
    # 48×62×42 uint8 MR, spacing 4
    "mr": DataSet(
        "mr", "headmrvolume/headmrvolume_48x62x42_uint8.raw", "mr-default", (42, 62, 48), (4, 4, 4)
    ),
    # 64×64×93 int16, anisotropic spacing; cut to 56×60×89 (a non-zero origin)
    "sq": DataSet(
        "sq",
        "headsq/headsq_quarter_64x64x93_int16_le.raw",
        "ct-bone",
        (89, 60, 56),
        (3.2, 3.2, 1.5),
        ((1, 90), (2, 62), (4, 60)),
        stride=4,
    ),
    # 41³ (odd: the last brick of 4, 8 or 16 holds one voxel per axis)
    "nuc": DataSet(
        "nuc", "nucleon/nucleon_41x41x41_uint8.raw", "ct-cardiac", (41, 41, 41), (1, 1, 1)
    ),
}


def hash_values(seed: int, dataset: int, shape: tuple[int, ...], high: int) -> np.ndarray:
    """Deterministic values in [0, high] of ``shape``: splitmix64 of (seed, dataset, flat
    index) mod (high + 1) (exact uint64 arithmetic; not random, not secret)."""
    n = math.prod(shape)
    u = np.uint64
    with np.errstate(over="ignore"):
        z = np.arange(n, dtype=u) + u((seed << 32) + (dataset << 24))
        z = z * u(0x9E3779B97F4A7C15)
        z = (z ^ (z >> u(30))) * u(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> u(27))) * u(0x94D049BB133111EB)
        z = z ^ (z >> u(31))
    return (z % u(high + 1)).astype(np.int64).reshape(shape)


def sha256(a: np.ndarray) -> str:
    """Digest of an array's dtype, shape and bytes."""
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


class Inputs:
    """One data set's render inputs: the classified RGBA volume, its geometry, the
    uint8-quantised opacity, the scalar data and (cached) share-like values and pools."""

    def __init__(self, ds: DataSet, path: Path) -> None:
        from sharecast.classify import RGBAVolume, classify
        from sharecast.render import Geometry
        from sharecast.volume import load_volume

        vol = load_volume(path)
        if tuple(vol.spacing) != tuple(float(s) for s in ds.spacing) or any(vol.origin):
            raise AssertionError(f"{path}: spacing {vol.spacing}, origin {vol.origin}")
        full = classify(vol, ds.preset)
        rgb, alpha, data = full.rgb, full.alpha, vol.data
        if ds.crop is not None:
            box = tuple(slice(a, b) for a, b in ds.crop)
            rgb, alpha, data = rgb[box], alpha[box], data[box]
        self.ds = ds
        self.index = list(DATASETS).index(ds.key)
        self.rgba = RGBAVolume(
            np.ascontiguousarray(rgb), np.ascontiguousarray(alpha), spacing=ds.spacing,
            origin=ds.origin, source=f"golden {ds.key}",
        )  # fmt: skip
        if self.rgba.alpha.shape != ds.shape:
            raise AssertionError(f"{ds.key}: shape {self.rgba.alpha.shape} != {ds.shape}")
        self.geometry = Geometry(ds.shape, ds.spacing, ds.origin)
        #: uint8-quantised opacity u = round(alpha·255) (read as float32(u)/255)
        self.a8 = np.rint(self.rgba.alpha.astype(np.float64) * 255.0).astype(np.uint8)
        self.scalar = np.ascontiguousarray(data)
        self._values: dict[str, np.ndarray] = {}
        self._pools: dict[tuple[str, str, int, bool], tuple[Any, Any]] = {}

    def alpha(self, kind: str) -> np.ndarray:
        return {"f32": self.rgba.alpha, "u8": self.a8}[kind]

    def values(self, kind: str) -> np.ndarray:
        """(nz, ny, nx, C) values: ``rgb`` (the classified colour, uint8), ``mu32`` /
        ``mu64`` (μ = scalar·MU_SCALE as float32 / float64) or a :data:`HASHED` kind."""
        if kind not in self._values:
            if kind == "rgb":
                v = self.rgba.rgb
            elif kind in ("mu32", "mu64"):
                mu = self.scalar.astype(np.float64) * MU_SCALE
                v = np.ascontiguousarray(mu[..., None], np.float32 if kind == "mu32" else None)
            else:
                ch, dtype, high, seed = HASHED[kind]
                v = hash_values(seed, self.index, (*self.ds.shape, ch), high).astype(dtype)
            self._values[kind] = v
        return self._values[kind]

    def pool(self, values: str, alpha: str, size: int, packed: bool) -> tuple[Any, Any]:
        """``render.bricks.bricked`` of the values and opacity: (pool values, prepared)."""
        from sharecast.render.bricks import bricked

        key = (values, alpha, size, packed)
        if key not in self._pools:
            self._pools[key] = bricked(
                self.values(values), self.alpha(alpha), self.geometry, size=size, packed=packed
            )
        return self._pools[key]

    def digests(self) -> dict[str, str]:
        """sha256 of the classified colour, opacity and scalar data (recorded with the
        goldens, so that a change of the inputs is reported as such)."""
        return {
            "rgb": sha256(self.rgba.rgb),
            "alpha": sha256(self.rgba.alpha),
            "scalar": sha256(self.scalar),
        }


def small_rgba(inp: Inputs) -> tuple[Any, np.ndarray]:
    """(RGBAVolume, scalar) of the data set strided by ``ds.stride`` on every axis: the
    small volume the stored share volumes are of (only make_golden calls it)."""
    from sharecast.classify import RGBAVolume

    s = inp.ds.stride
    cut = (slice(None, None, s),) * 3
    rgba = RGBAVolume(
        np.ascontiguousarray(inp.rgba.rgb[cut]), np.ascontiguousarray(inp.rgba.alpha[cut]),
        spacing=tuple(float(x) * s for x in inp.ds.spacing), origin=inp.ds.origin,
        source=f"golden {inp.ds.key} /{s}",
    )  # fmt: skip
    return rgba, np.ascontiguousarray(inp.scalar[cut])


def data_path(ds: DataSet) -> Path:
    return DATA_DIR / ds.file


@cache
def _inputs(key: str, path: str) -> Inputs:
    return Inputs(DATASETS[key], Path(path))


def load_inputs(key: str, find: Callable[[str], Path] | None = None) -> Inputs:
    """The inputs of data set ``key`` (cached per process); ``find`` maps the file's path
    under the data folder to a path (the test passes conftest's ``data_file``, which
    skips when it is absent)."""
    ds = DATASETS[key]
    path = find(ds.file) if find is not None else data_path(ds)
    return _inputs(key, str(path))


# -- stored share volumes ----------------------------------------------------------------


def share_arrays(svs: list[Any], key: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The npz arrays and meta of the first k share volumes of a sharing: values per
    share (``input/<key>/x<x>``), the opacity once (``input/<key>/alpha``: the same in
    every share, checked)."""
    k = int(svs[0].params.k)
    arrays = {f"input/{key}/alpha": np.ascontiguousarray(svs[0].alpha)}
    for sv in svs[:k]:
        if not np.array_equal(sv.alpha, svs[0].alpha) or sv.alpha.dtype != svs[0].alpha.dtype:
            raise AssertionError(f"{key}: the shares' opacities differ")
        arrays[f"input/{key}/x{sv.x}"] = np.ascontiguousarray(sv.values)
    sv = svs[0]
    meta = {
        "xs": [int(s.x) for s in svs[:k]],
        "spacing": [float(x) for x in sv.spacing],
        "origin": [float(x) for x in sv.origin],
        "volume_id": sv.volume_id,
        "sharing_nonce": sv.sharing_nonce,
    }
    return arrays, meta


def share_volumes(arrays: Any, meta: dict[str, Any], key: str) -> list[Any]:
    """The stored share volumes ``key`` (:func:`share_arrays`) as ``ShareVolume`` s."""
    from sharecast.schemes import ShareVolume

    params = scheme_params(key.split("-")[0])
    alpha = np.asarray(arrays[f"input/{key}/alpha"])
    return [
        ShareVolume(
            params,
            x,
            np.asarray(arrays[f"input/{key}/x{x}"]),
            alpha,
            spacing=tuple(meta["spacing"]),
            origin=tuple(meta["origin"]),
            volume_id=meta["volume_id"],
            sharing_nonce=meta["sharing_nonce"],
        )
        for x in meta["xs"]
    ]


# -- cameras -----------------------------------------------------------------------------


def camera(name: str, g: Any) -> Any:
    """The named camera of geometry ``g``:

    * ``persp`` — perspective orbit view, azimuth 30°, elevation 20° (oblique), zoom
      :data:`ZOOM`;
    * ``par`` — parallel orbit view, azimuth 200°, elevation −35° (oblique), zoom
      :data:`ZOOM`;
    * ``axis`` — parallel, straight down −z (every ray has dx = dy = 0);
    * ``axisp`` — perspective along +y, one pixel more each way (the middle column's rays
      have dx = 0, the middle row's dz = 0);
    * ``close`` — perspective, fov 100°, the eye just inside the volume's x range (the
      brick order differs from pixel to pixel).
    """
    from sharecast.render import Camera, orbit

    nz, ny, nx = g.shape
    sp = np.asarray(g.spacing, dtype=np.float64)
    centre = np.asarray(g.origin, dtype=np.float64) + np.array([nx - 1, ny - 1, nz - 1]) * sp / 2
    radius = float(np.linalg.norm(np.array([nx - 1, ny - 1, nz - 1]) * sp)) / 2.0
    if name == "persp":
        return orbit(
            g.shape, g.spacing, g.origin, azimuth=30.0, elevation=20.0, zoom=ZOOM, width=W,
            height=H,
        )  # fmt: skip
    if name == "par":
        return orbit(
            g.shape, g.spacing, g.origin, azimuth=200.0, elevation=-35.0, zoom=ZOOM, width=W,
            height=H, projection="parallel",
        )  # fmt: skip
    if name == "axis":
        eye = centre + np.array([0.0, 0.0, 2.0 * radius + 1.0])
        return Camera(
            tuple(eye), tuple(centre), (0.0, 1.0, 0.0), W, H, "parallel",
            parallel_scale=0.6 * radius,
        )  # fmt: skip
    if name == "axisp":
        eye = centre - np.array([0.0, radius / math.sin(math.radians(15.0)) / ZOOM, 0.0])
        return Camera(tuple(eye), tuple(centre), (0.0, 0.0, 1.0), W + 1, H + 1, fov_y=30.0)
    if name == "close":
        ext = np.array([nx, ny, nz], dtype=np.float64) * sp
        eye = centre + np.array([0.01, -0.56, 0.02]) * ext
        return Camera(tuple(eye), tuple(centre), (0.0, 0.0, 1.0), W, H, fov_y=100.0)
    raise KeyError(name)


# -- cases -------------------------------------------------------------------------------

#: op -> the sample arithmetic it exercises (for the summary; ``scheme``: by scheme)
ARITH = {
    "render": "float",
    "composite": "float",
    "float_shares": "float-shares",
    "mod_q": "fixed",
    "raysum_mod_q": "xray-raysum",
    "ray_sum": "line-integral",
}


@dataclass(frozen=True)
class Case:
    """One golden case. ``op`` and its outputs:

    * ``render`` — ``render.render`` of the RGBA volume: ``c`` (colour), ``a``, ``rgb``;
    * ``composite`` — ``render.composite`` of the uint8 colour: ``c``, ``a``;
    * ``float_shares`` — ``render.render_float_shares`` (SR-MSSS / SR-RSS): ``c``, ``a``;
    * ``mod_q`` — ``render.render_mod_q`` (q, d, f; SR-MPVR): ``c`` (int64), ``a``;
    * ``raysum_mod_q`` — ``render.shares.render_raysum_mod_q`` (q, f; X-ray): ``c``;
    * ``ray_sum`` — ``render.shares.ray_sum`` (the float line integral): ``c``;
    * ``scheme`` — the stored share volumes ``scheme``-``data`` rendered with
      ``schemes.render_share`` (x = 1 … k) and recovered with ``schemes.recover``:
      ``s<x>`` (share image values), ``s<x>_op`` (its opacity, where sent), ``rgb``,
      ``opacity`` (X-ray: also ``ray_sum_fixed``, ``ray_sum``).

    ``layout``: ``dense``; ``poolB`` / ``packedB`` (``render.bricks.bricked(size=B,
    packed=…)``: a held pool of the present bricks with its own grids; for ``scheme``
    the datacenter's held volume); ``sortlastB`` (``render.bricked.bricked_values(v, B)``
    with the dense opacity: sort-last bricks, the Dask path). ``alpha``: ``f32`` (the
    classified float32 opacity) or ``u8`` (round(alpha·255), read through the LUT; for
    ``scheme``: the share's opacity quantised to k/255, which a pool holds as uint8).
    ``dist``: with the empty-space distance grid (``dist_shift=dshift``) or without
    (the block-maximum grids of ``shifts`` only). ``options``: ``ViewOptions.from_dict``
    input (None: defaults, jitter on). ``step``, ``tau``: passed when not None.
    ``same_as``: a case this one equals bit for bit by design (module doc).
    """

    name: str
    op: str
    data: str
    values: str = "rgb"
    camera: str = "persp"
    layout: str = "dense"
    alpha: str = "f32"
    dist: bool = True
    shifts: tuple[int, int] = (3, 5)
    dshift: int = 2
    options: dict[str, Any] | None = None
    step: float | None = None
    tau: float | None = None
    skip: bool = True
    q: int = Q
    d: int = D
    f: int = F
    scheme: str = ""
    same_as: str | None = None

    def to_meta(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["shifts"] = list(self.shifts)
        return d

    @property
    def brick_size(self) -> int:
        for p in ("pool", "packed", "sortlast"):
            if self.layout.startswith(p):
                return int(self.layout[len(p) :])
        return 0

    @property
    def arith(self) -> str:
        """The sample arithmetic exercised (summary only)."""
        if self.op == "scheme":
            return f"{self.scheme}-share"
        if self.op == "mod_q" and self.layout.startswith("packed"):
            return "packed-fixed"
        return ARITH[self.op]

    @property
    def projection(self) -> str:
        return "parallel" if self.camera in ("par", "axis") else "perspective"

    @property
    def share_set(self) -> str:
        return f"{self.scheme}-{self.data}"


def _cases() -> Iterator[Case]:
    mr, sq, nuc = DATASETS["mr"], DATASETS["sq"], DATASETS["nuc"]
    curve = [[0.0, 0.0], [0.1, 0.05], [0.4, 0.6], [1.0, 1.0]]
    C = Case

    # -- the plain renderer (float compositing of the uint8 RGB) ----------------------
    for d in ("mr", "sq", "nuc"):
        for cam in ("persp", "par"):
            yield C(f"render-{d}-{cam}", "render", d, camera=cam)
    yield C("render-mr-axis", "render", "mr", camera="axis")
    yield C("render-nuc-axisp", "render", "nuc", camera="axisp")
    yield C("render-sq-close", "render", "sq", camera="close")
    yield C("render-mr-persp-crop", "render", "mr",
            options={"crop": mr.box(0.1, 0.8, 0.2, 0.9, 0.15, 0.7)})  # fmt: skip
    yield C("render-sq-par-clip1", "render", "sq", camera="par",
            options={"clip": [sq.clip((0.5, 0.45, 0.5), [0.3, 1.0, -0.2])]})  # fmt: skip
    yield C(
        "render-nuc-persp-clip2-crop", "render", "nuc",
        options={
            "clip": [nuc.clip((0.5, 0.5, 0.5), [0.3, 1.0, -0.2]),
                     nuc.clip((0.8, 0.5, 0.6), [-1.0, 0.0, 0.25])],
            "crop": nuc.box(0.05, 0.9, 0.0, 1.0, 0.1, 0.95),
        },
    )  # fmt: skip
    yield C("render-mr-par-scale", "render", "mr", camera="par", options={"opacity_scale": 2.5})
    yield C("render-sq-persp-curve-scale", "render", "sq",
            options={"opacity_curve": curve, "opacity_scale": 0.7})  # fmt: skip
    yield C("render-nuc-par-nojitter", "render", "nuc", camera="par", options={"jitter": False})
    yield C("render-mr-persp-itau", "render", "mr", options={"tau": ITAU})
    yield C("render-nuc-axisp-nojitter-itau", "render", "nuc", camera="axisp",
            options={"jitter": False, "tau": ITAU})  # fmt: skip
    yield C(
        "render-sq-persp-dtau", "render", "sq", options={"tau": DTAU}, same_as="render-sq-persp"
    )
    yield C("render-mr-par-tau0", "render", "mr", camera="par", tau=0.0)
    yield C("render-sq-persp-step07", "render", "sq", step=0.7)
    yield C("render-mr-par-step63", "render", "mr", camera="par", step=6.3)
    yield C("render-nuc-persp-noskip", "render", "nuc", skip=False, same_as="render-nuc-persp")

    # -- float compositing: opacity storage, skipping grids, voxel layouts --------------
    cp = "composite"
    yield C("composite-mr-persp", cp, "mr")
    yield C("composite-sq-par", cp, "sq", camera="par")
    yield C("composite-nuc-close", cp, "nuc", camera="close")
    for d in ("mr", "sq", "nuc"):
        yield C(f"composite-{d}-persp-u8", cp, d, alpha="u8")
    yield C("composite-mr-persp-nodist", cp, "mr", dist=False, same_as="composite-mr-persp")
    yield C("composite-sq-par-nodist-onelevel", cp, "sq", camera="par", dist=False,
            shifts=(3, 3), same_as="composite-sq-par")  # fmt: skip
    yield C("composite-nuc-persp-u8-nodist-s2c4", cp, "nuc", alpha="u8", dist=False,
            shifts=(2, 4), same_as="composite-nuc-persp-u8")  # fmt: skip
    yield C("composite-mr-persp-pool8", cp, "mr", layout="pool8", same_as="composite-mr-persp")
    yield C("composite-sq-persp-pool16-u8", cp, "sq", layout="pool16", alpha="u8",
            same_as="composite-sq-persp-u8")  # fmt: skip
    yield C("composite-nuc-close-pool8", cp, "nuc", camera="close", layout="pool8",
            same_as="composite-nuc-close")  # fmt: skip
    yield C("composite-mr-par-pool16-curve-clip", cp, "mr", camera="par", layout="pool16",
            options={"opacity_curve": curve,
                     "clip": [mr.clip((0.5, 0.5, 0.4), [0.0, 0.2, 1.0])]})  # fmt: skip
    # sort-last bricks (render.bricked): edge 64 = the loop's own segment, so = dense.
    # Not recorded: sort-last bricks with a uint8 opacity. At 7015050 the brick pass
    # (render.bricked.render_brick) casts the brick's uint8 opacity to float32 u, not
    # float32(u)/255 as the opacity pass and the dense loop read it, so that image is
    # wrong (composite(bricked_values(rgb, 64), PreparedOpacity.build(a8)) != dense);
    # add such a case once the brick pass reads the LUT.
    yield C("composite-sq-par-sortlast64", cp, "sq", camera="par", layout="sortlast64",
            same_as="composite-sq-par")  # fmt: skip
    yield C("composite-mr-persp-sortlast16", cp, "mr", layout="sortlast16")
    yield C("composite-nuc-close-sortlast8", cp, "nuc", camera="close", layout="sortlast8")
    yield C("composite-sq-persp-sortlast16-opts", cp, "sq", layout="sortlast16",
            options={"jitter": False, "opacity_scale": 1.5, "tau": ITAU})  # fmt: skip

    # -- float shares: SR-MSSS (int32, 3 channels), SR-RSS (uint16, 1), int64 ---------
    fs = "float_shares"
    yield C("fs-msss-mr-persp", fs, "mr", values="msss")
    yield C("fs-msss-sq-par", fs, "sq", values="msss", camera="par")
    yield C("fs-msss-nuc-axis", fs, "nuc", values="msss", camera="axis")
    yield C("fs-msss-sq-axisp-u8", fs, "sq", values="msss", camera="axisp", alpha="u8")
    yield C("fs-msss-mr-close-pool8-u8", fs, "mr", values="msss", camera="close",
            layout="pool8", alpha="u8")  # fmt: skip
    yield C("fs-msss-nuc-persp-crop-clip-itau", fs, "nuc", values="msss",
            options={"crop": nuc.box(0.1, 0.9, 0.1, 0.9, 0.0, 0.8),
                     "clip": [nuc.clip((0.5, 0.5, 0.5), [1.0, -0.5, 0.1])],
                     "tau": ITAU})  # fmt: skip
    yield C("fs-msss-sq-persp-sortlast8", fs, "sq", values="msss", layout="sortlast8")
    yield C("fs-msss-sq-par-sortlast64", fs, "sq", values="msss", camera="par",
            layout="sortlast64", same_as="fs-msss-sq-par")  # fmt: skip
    yield C("fs-rss-mr-par", fs, "mr", values="rss", camera="par")
    yield C("fs-rss-nuc-persp-u8", fs, "nuc", values="rss", alpha="u8")
    yield C("fs-rss-sq-axis-pool16", fs, "sq", values="rss", camera="axis", layout="pool16")
    yield C("fs-rss-mr-persp-nojitter-scale", fs, "mr", values="rss",
            options={"jitter": False, "opacity_scale": 1.7})  # fmt: skip
    yield C("fs-int64-nuc-persp", fs, "nuc", values="int64f")

    # -- SR-MPVR fixed point mod q ----------------------------------------------------
    mq = "mod_q"
    for d in ("mr", "sq", "nuc"):
        yield C(f"mq-{d}-persp", mq, d, values="mpvr")
    yield C("mq-mr-par", mq, "mr", values="mpvr", camera="par")
    yield C("mq-sq-axis", mq, "sq", values="mpvr", camera="axis")
    yield C("mq-nuc-axisp", mq, "nuc", values="mpvr", camera="axisp")
    yield C("mq-sq-close", mq, "sq", values="mpvr", camera="close")
    yield C("mq-mr-persp-itau", mq, "mr", values="mpvr", options={"tau": ITAU})
    yield C("mq-mr-par-tau1e-4", mq, "mr", values="mpvr", camera="par", tau=1e-4)
    yield C("mq-sq-par-curve-clip", mq, "sq", values="mpvr", camera="par",
            options={"opacity_curve": curve,
                     "clip": [sq.clip((0.5, 0.6, 0.5), [0.0, -1.0, 0.3])]})  # fmt: skip
    yield C("mq-nuc-persp-crop-nojitter-scale", mq, "nuc", values="mpvr",
            options={"crop": nuc.box(0.2, 1.0, 0.0, 0.7, 0.1, 0.9), "jitter": False,
                     "opacity_scale": 3.0})  # fmt: skip
    yield C("mq-sq-persp-u8", mq, "sq", values="mpvr", alpha="u8")
    yield C("mq-nuc-par-u8-nodist", mq, "nuc", values="mpvr", camera="par", alpha="u8",
            dist=False)  # fmt: skip
    yield C("mq-mr-persp-step25", mq, "mr", values="mpvr", step=2.5)
    yield C("mq-mr-persp-pool8", mq, "mr", values="mpvr", layout="pool8", same_as="mq-mr-persp")
    yield C("mq-sq-persp-pool16-u8", mq, "sq", values="mpvr", layout="pool16", alpha="u8",
            same_as="mq-sq-persp-u8")  # fmt: skip
    # integer partials are exact: sort-last bricks of any edge equal the dense image
    yield C("mq-mr-persp-sortlast16", mq, "mr", values="mpvr", layout="sortlast16",
            same_as="mq-mr-persp")  # fmt: skip
    yield C("mq-sq-close-sortlast8", mq, "sq", values="mpvr", camera="close",
            layout="sortlast8", same_as="mq-sq-close")  # fmt: skip
    yield C("mq-nuc-persp-sortlast8-itau", mq, "nuc", values="mpvr", layout="sortlast8",
            options={"tau": ITAU})  # fmt: skip
    # the checked wide path: q below 2^11, and d = 5, f = 8 with q = choose_q(5, 8)
    qs = {"q": Q_SMALL}
    q58 = {"q": Q_58, "d": D_58, "f": F_58}
    yield C("mq-wide-qsmall-mr-persp", mq, "mr", values="mpvr_qsmall", **qs)
    yield C("mq-wide-qsmall-sq-par-pool8-u8", mq, "sq", values="mpvr_qsmall", camera="par",
            layout="pool8", alpha="u8", **qs)  # fmt: skip
    yield C("mq-wide-d5f8-nuc-persp", mq, "nuc", values="mpvr_58", **q58)
    yield C("mq-wide-d5f8-sq-axis-itau-curve", mq, "sq", values="mpvr_58", camera="axis",
            options={"tau": ITAU, "opacity_curve": curve}, **q58)  # fmt: skip
    # packed pools (render.packing: three 42-bit values in two int64 words): same image
    yield C("mq-packed8-mr-persp", mq, "mr", values="mpvr", layout="packed8",
            same_as="mq-mr-persp")  # fmt: skip
    yield C("mq-packed16-sq-persp-u8", mq, "sq", values="mpvr", layout="packed16", alpha="u8",
            same_as="mq-sq-persp-u8")  # fmt: skip
    yield C("mq-packed4-nuc-close-u8", mq, "nuc", values="mpvr", camera="close",
            layout="packed4", alpha="u8")  # fmt: skip
    yield C("mq-packed8-sq-par-curve-clip", mq, "sq", values="mpvr", camera="par",
            layout="packed8", options={"opacity_curve": curve,
                                       "clip": [sq.clip((0.5, 0.6, 0.5), [0.0, -1.0, 0.3])]},
            same_as="mq-sq-par-curve-clip")  # fmt: skip
    yield C("mq-packed8-wide-qsmall-mr-par", mq, "mr", values="mpvr_qsmall", camera="par",
            layout="packed8", **qs)  # fmt: skip

    # -- the X-ray share ray sum mod q and the plain float line integral --------------
    xq = {"q": XRAY_Q, "f": XRAY_F}
    xr = "raysum_mod_q"
    yield C("xray-mr-persp", xr, "mr", values="xray", **xq)
    yield C("xray-sq-par", xr, "sq", values="xray", camera="par", **xq)
    yield C("xray-nuc-axis", xr, "nuc", values="xray", camera="axis", **xq)
    yield C("xray-mr-par-step25", xr, "mr", values="xray", camera="par", step=2.5, **xq)
    yield C("xray-nuc-close", xr, "nuc", values="xray", camera="close", **xq)
    yield C("xray-nuc-close-sortlast8", xr, "nuc", values="xray", camera="close",
            layout="sortlast8", same_as="xray-nuc-close", **xq)  # fmt: skip
    rs = "ray_sum"
    yield C("raysum-f32-mr-persp", rs, "mr", values="mu32")
    yield C("raysum-f32-sq-axis", rs, "sq", values="mu32", camera="axis")
    yield C("raysum-f64-nuc-par", rs, "nuc", values="mu64", camera="par")
    yield C("raysum-f64-sq-persp-step07", rs, "sq", values="mu64", step=0.7)
    yield C("raysum-f64-nuc-axisp", rs, "nuc", values="mu64", camera="axisp")

    # -- real shares (stored share volumes): render_share for x = 1 … k, recover -------
    sc = "scheme"
    yield C("mpvr-mr-persp", sc, "mr", scheme="mpvr")
    yield C("mpvr-mr-par-pool4-u8", sc, "mr", scheme="mpvr", camera="par", layout="pool4",
            alpha="u8")  # fmt: skip
    yield C("mpvr-mr-persp-sortlast8", sc, "mr", scheme="mpvr", layout="sortlast8",
            same_as="mpvr-mr-persp")  # fmt: skip
    yield C("mpvr-nuc-axisp", sc, "nuc", scheme="mpvr", camera="axisp")
    yield C("mpvr-nuc-close-packed4-u8", sc, "nuc", scheme="mpvr", camera="close",
            layout="packed4", alpha="u8")  # fmt: skip
    yield C("mpvr-nuc-persp-crop-clip-curve-itau", sc, "nuc", scheme="mpvr",
            options={"crop": nuc.box(0.0, 0.85, 0.1, 1.0, 0.05, 0.9),
                     "clip": [nuc.clip((0.5, 0.5, 0.5), [0.2, -1.0, 0.4])],
                     "opacity_curve": curve, "tau": ITAU})  # fmt: skip
    yield C("msss-sq-persp", sc, "sq", scheme="msss")
    yield C("msss-sq-par-pool4-u8", sc, "sq", scheme="msss", camera="par", layout="pool4",
            alpha="u8")  # fmt: skip
    yield C("msss-nuc-persp-scale-nojitter", sc, "nuc", scheme="msss",
            options={"opacity_scale": 1.8, "jitter": False})  # fmt: skip
    yield C("msss-nuc-close-sortlast4", sc, "nuc", scheme="msss", camera="close",
            layout="sortlast4")  # fmt: skip
    yield C("rss-mr-persp", sc, "mr", scheme="rss")
    yield C("rss-mr-par-pool4-u8", sc, "mr", scheme="rss", camera="par", layout="pool4",
            alpha="u8")  # fmt: skip
    yield C("rss-sq-axis-crop", sc, "sq", scheme="rss", camera="axis",
            options={"crop": sq.box(0.1, 0.9, 0.2, 0.8, 0.0, 0.7)})  # fmt: skip
    yield C("rss-sq-persp-sortlast8", sc, "sq", scheme="rss", layout="sortlast8")
    yield C("xray-share-nuc-persp", sc, "nuc", scheme="xray")
    yield C("xray-share-sq-par-step", sc, "sq", scheme="xray", camera="par", step=5.0)
    yield C("xray-share-nuc-close-sortlast4", sc, "nuc", scheme="xray", camera="close",
            layout="sortlast4")  # fmt: skip


CASES: tuple[Case, ...] = tuple(_cases())
BY_NAME: dict[str, Case] = {c.name: c for c in CASES}
if len(BY_NAME) != len(CASES):
    raise AssertionError("two golden cases share a name")
for _c in CASES:
    if _c.same_as is not None and BY_NAME[_c.same_as].same_as is not None:
        raise AssertionError(f"{_c.name}: same_as must name a stored case")


# -- running a case ----------------------------------------------------------------------


def _prepared(case: Case, inp: Inputs) -> tuple[Any, Any]:
    """(values or brick source, PreparedOpacity) of a compositing case."""
    from sharecast.render import PreparedOpacity
    from sharecast.render.bricked import bricked_values

    vals = inp.values(case.values)
    if case.layout.startswith(("pool", "packed")):
        return inp.pool(case.values, case.alpha, case.brick_size, case.layout.startswith("packed"))
    prep = PreparedOpacity.build(
        inp.alpha(case.alpha), inp.geometry, shift=case.shifts[0], coarse_shift=case.shifts[1],
        dist_shift=case.dshift if case.dist else None,
    )  # fmt: skip
    if case.layout.startswith("sortlast"):
        return bricked_values(vals, case.brick_size), prep
    if case.layout != "dense":
        raise ValueError(f"{case.name}: unknown layout {case.layout!r}")
    return vals, prep


def _scheme(case: Case, svs: list[Any], cam: Any, opts: Any, kw: dict[str, Any]) -> dict:
    """render_share of the stored shares in the case's layout, then recover."""
    from sharecast.render import Geometry
    from sharecast.render.bricked import bricked_values
    from sharecast.render.bricks import bricked
    from sharecast.schemes import recover, render_share

    out: dict[str, np.ndarray] = {}
    images = []
    for sv in svs:
        prep = None
        if case.alpha == "u8":  # the opacity as a store with uint8 opacity holds it
            a8 = np.rint(sv.alpha.astype(np.float64) * 255.0) / 255.0
            sv = dataclasses.replace(sv, alpha=a8.astype(np.float32))
        if case.layout.startswith(("pool", "packed")):
            geom = Geometry(sv.shape, sv.spacing, sv.origin)
            packed = case.layout.startswith("packed")
            pool, prep = bricked(sv.values, sv.alpha, geom, size=case.brick_size, packed=packed)
            sv = dataclasses.replace(sv, values=pool, alpha=prep.alpha, grid_shape=sv.shape)
        elif case.layout.startswith("sortlast"):
            sv = dataclasses.replace(sv, values=bricked_values(sv.values, case.brick_size))
        elif case.layout != "dense":
            raise ValueError(f"{case.name}: unknown layout {case.layout!r}")
        im = render_share(sv, cam, prepared=prep, options=opts, **kw)
        images.append(im)
        out[f"s{sv.x}"] = im.values
        if im.opacity is not None:
            out[f"s{sv.x}_op"] = im.opacity
    rec = recover(images)
    out["rgb"] = rec.rgb
    if rec.opacity is not None:
        out["opacity"] = rec.opacity
    for extra in ("ray_sum_fixed", "ray_sum"):
        if getattr(rec, extra, None) is not None:
            out[extra] = getattr(rec, extra)
    return out


def geometry_of(case: Case, inp: Inputs, shares: list[Any] | None) -> Any:
    from sharecast.render import Geometry

    if case.op != "scheme":
        return inp.geometry
    assert shares is not None
    sv = shares[0]
    return Geometry(sv.shape, sv.spacing, sv.origin)


def compute(case: Case, inp: Inputs, shares: list[Any] | None = None) -> dict[str, np.ndarray]:
    """Run ``case`` on the current engine: its named output arrays (``shares``: the
    stored share volumes of a ``scheme`` case, :func:`share_volumes`)."""
    from sharecast.render import (
        ViewOptions,
        composite,
        render,
        render_float_shares,
        render_mod_q,
    )
    from sharecast.render.bricked import bricked_values
    from sharecast.render.shares import ray_sum, render_raysum_mod_q

    g = geometry_of(case, inp, shares)
    cam = camera(case.camera, g)
    opts = ViewOptions.from_dict(case.options)
    kw: dict[str, Any] = {} if case.step is None else {"step": case.step}
    if case.op == "scheme":
        if case.tau is not None or shares is None:
            raise ValueError(f"{case.name}: a scheme case takes options.tau and its shares")
        out = _scheme(case, shares, cam, opts, kw)
    elif case.op in ("ray_sum", "raysum_mod_q"):
        if case.options is not None or case.tau is not None:
            raise ValueError(f"{case.name}: the ray sums take no view options or τ")
        v: Any = inp.values(case.values)
        if case.layout.startswith("sortlast"):
            v = bricked_values(v, case.brick_size)
        elif case.layout != "dense":
            raise ValueError(f"{case.name}: the ray sums read a dense volume")
        if case.op == "ray_sum":
            out = {"c": ray_sum(v, g, cam, **kw)}
        else:
            out = {"c": render_raysum_mod_q(v, g, cam, q=case.q, f=case.f, **kw)}
    else:
        if case.tau is not None:
            kw["tau"] = case.tau
        src, prep = _prepared(case, inp)
        if case.op == "render":
            if case.layout != "dense" or case.values != "rgb":
                raise ValueError(f"{case.name}: render takes the dense RGBA volume")
            img = render(inp.rgba, cam, skip=case.skip, prepared=prep, options=opts, **kw)
            out = {"c": img.color, "a": img.alpha, "rgb": img.rgb}
        elif case.op == "composite":
            c, a = composite(src, prep, cam, skip=case.skip, options=opts, **kw)
            out = {"c": c, "a": a}
        elif case.op == "float_shares":
            c, a = render_float_shares(src, prep, cam, options=opts, **kw)
            out = {"c": c, "a": a}
        elif case.op == "mod_q":
            c, a = render_mod_q(src, prep, cam, q=case.q, d=case.d, f=case.f, options=opts, **kw)
            out = {"c": c, "a": a}
        else:
            raise ValueError(f"{case.name}: unknown op {case.op!r}")
    return {k: np.ascontiguousarray(v) for k, v in out.items()}


def main_output(out: dict[str, np.ndarray]) -> np.ndarray:
    """The image a case is mainly about (for the non-triviality checks)."""
    return out["c"] if "c" in out else out["s1"]
