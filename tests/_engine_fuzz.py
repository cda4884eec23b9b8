"""Fuzzed cameras, geometries and view options through every entry point of the engine.

Run as a script (``python tests/_engine_fuzz.py N SEED``), normally by
``tests/test_engine_asan.py`` under an AddressSanitizer build of the engine, where any read
or write outside an array aborts the process. Each case draws a random small grid (2–11
voxels per axis, random spacing and origin, sparse random opacity), a camera that may be
inside, outside, grazing, degenerate or non-finite, random view options (crop, clip
planes, opacity scale and curve, jitter, τ), and renders it plainly, as SR-MPVR / SR-MSSS /
SR-RSS share images (dense, brick pools of edge 2 and 4, packed SR-MPVR) and as the X-ray
ray sum, dense and sort-last. A ``ValueError`` is an accepted answer (the boundary refused
the input); anything else propagates.

Then the same renders again with every call into the engine intercepted and one argument
damaged at random (an array truncated, strided, of another dtype or filled with extreme
values; a field of a camera, march or parameter tuple replaced; a scalar made negative,
huge or non-finite): the engine must refuse it (``ValueError`` / ``TypeError``) or render
without reading outside its arrays. Prints the count of each outcome.

The draws use numpy's generator: they are test inputs, not secrets (the shares themselves
come from the schemes' CSPRNG).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections import Counter

import numpy as np

import sharecast.engine as engine
from sharecast.classify import RGBAVolume
from sharecast.render import ClipPlane, Geometry, PreparedOpacity, ViewOptions, look_at, render
from sharecast.render import bricked as bk
from sharecast.render.bricks import bricked
from sharecast.render.shares import ray_sum
from sharecast.schemes import default_params, render_share, share_volume
from sharecast.schemes.xray import MuVolume

NASTY = (math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-308, 0.0)


def _number(rng: np.random.Generator, scale: float) -> float:
    if rng.random() < 0.04:
        return float(rng.choice(NASTY))
    return float(rng.normal(0.0, scale))


def _volume(rng: np.random.Generator) -> RGBAVolume:
    shape = tuple(int(v) for v in rng.integers(2, 12, size=3))
    rgb = rng.integers(0, 256, size=(*shape, 3), dtype=np.uint8)
    alpha = rng.random(shape).astype(np.float32)
    alpha[rng.random(shape) < rng.random()] = 0.0  # empty regions of random extent
    if rng.random() < 0.5:  # exact k/255 opacity: the uint8 layout
        alpha = (np.rint(alpha * 255) / np.float32(255)).astype(np.float32)
    spacing = tuple(float(v) for v in rng.uniform(0.3, 3.0, size=3))
    origin = tuple(float(v) for v in rng.normal(0.0, 20.0, size=3))
    return RGBAVolume(rgb, alpha, spacing, origin)


def _camera(rng: np.random.Generator, g: Geometry):
    sp = np.asarray(g.spacing)
    lo = np.asarray(g.origin)
    hi = lo + (np.asarray(g.shape[::-1]) - 1) * sp
    centre = (lo + hi) / 2.0
    size = float(np.max(hi - lo)) + 1.0
    where = rng.integers(0, 4)
    if where == 0:  # outside, looking at the box
        eye = centre + rng.normal(0.0, 1.0, 3) * size * 2.0
    elif where == 1:  # inside the box
        eye = lo + rng.random(3) * (hi - lo)
    elif where == 2:  # on a face or an edge of the box (grazing rays)
        eye = np.where(rng.random(3) < 0.5, lo, hi) + rng.normal(0.0, 1e-9, 3)
    else:
        eye = np.array([_number(rng, size) for _ in range(3)])
    target = centre + rng.normal(0.0, 0.3, 3) * size
    if rng.random() < 0.05:
        target = eye.copy()  # degenerate: no direction
    w, h = (int(v) for v in rng.integers(1, 9, size=2))
    proj = "parallel" if rng.random() < 0.4 else "perspective"
    fov = float(rng.uniform(1.0, 170.0)) if rng.random() < 0.9 else _number(rng, 90.0)
    return look_at(tuple(eye), tuple(target), width=w, height=h, fov_y=fov, projection=proj)


def _options(rng: np.random.Generator, g: Geometry) -> ViewOptions:
    lo = np.asarray(g.origin)
    hi = lo + (np.asarray(g.shape[::-1]) - 1) * np.asarray(g.spacing)
    kw: dict = {"jitter": bool(rng.random() < 0.5)}
    if rng.random() < 0.4:
        a, b = lo + rng.random(3) * (hi - lo), lo + rng.random(3) * (hi - lo)
        c0, c1 = np.minimum(a, b), np.maximum(a, b)
        kw["crop"] = (c0[0], c1[0], c0[1], c1[1], c0[2], c1[2])
    if rng.random() < 0.4:
        kw["clip"] = tuple(
            ClipPlane(
                tuple(float(v) for v in lo + rng.random(3) * (hi - lo)),
                tuple(float(v) for v in rng.normal(0.0, 1.0, 3) + 1e-3),
            )
            for _ in range(int(rng.integers(1, 4)))
        )
    if rng.random() < 0.3:
        kw["opacity_scale"] = float(rng.uniform(0.0, 4.0))
    if rng.random() < 0.3:
        xs = np.sort(rng.random(int(rng.integers(2, 5))))
        xs[0], xs[-1] = 0.0, 1.0
        kw["opacity_curve"] = tuple((float(x), float(rng.random())) for x in xs)
    if rng.random() < 0.3:
        kw["tau"] = float(rng.choice([0.0, 1e-6, 0.01, 0.5, 0.99]))
    return ViewOptions(**kw)


def _case(rng: np.random.Generator, counts: Counter[str]) -> None:
    rgba = _volume(rng)
    g = Geometry(rgba.alpha.shape, rgba.spacing, rgba.origin)
    attempts = [("camera", lambda: _camera(rng, g)), ("options", lambda: _options(rng, g))]
    made = {}
    for name, make in attempts:
        try:
            made[name] = make()
        except ValueError:
            counts[f"refused {name}"] += 1
            return
    cam, opts = made["camera"], made["options"]
    step = None if rng.random() < 0.7 else float(rng.choice([0.1, 0.37, 1.0, 2.5]))

    def attempt(label: str, fn) -> None:
        try:
            fn()
            counts[f"rendered {label}"] += 1
        except ValueError:
            counts[f"refused {label}"] += 1

    prep = PreparedOpacity.build(rgba.alpha, g)
    attempt("plain", lambda: render(rgba, cam, prepared=prep, step=step, options=opts))
    for scheme in ("mpvr", "msss", "rss"):
        sv = share_volume(rgba, default_params(scheme))[0]
        attempt(scheme, lambda sv=sv: render_share(sv, cam, step=step, options=opts))
        size = int(rng.choice([2, 4]))
        packs = scheme == "mpvr" and rng.random() < 0.5
        try:
            pool, pp = bricked(sv.values, sv.alpha, g, size=size, packed=packs)
        except ValueError:
            counts["refused pool"] += 1
            continue
        bsv = dataclasses.replace(sv, values=pool, alpha=pp.alpha, grid_shape=sv.shape)
        label = f"{scheme} pool {size}{' packed' if packs else ''}"
        attempt(label, lambda b=bsv, p=pp: render_share(b, cam, prepared=p, options=opts))
        bvals = bk.bricked_values(sv.values, size)
        attempt(
            f"{scheme} sort-last {size}",
            lambda v=bvals, s=sv: render_share(
                dataclasses.replace(s, values=v), cam, step=step, options=opts
            ),
        )
    mu = rng.integers(0, 2000, size=g.shape, dtype=np.int64)
    attempt("ray sum", lambda: ray_sum(mu[..., None] * 1e-5, g, cam, step=step))
    xsv = share_volume(MuVolume(mu, 5, g.spacing, g.origin), default_params("xray"))[0]
    attempt("xray", lambda: render_share(xsv, cam, step=step))


def _damaged_array(a: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    how = int(rng.integers(0, 5))
    if how == 0 and a.size:  # too short
        return a.reshape(-1)[: max(0, a.size - int(rng.integers(1, 9)))].copy()
    if how == 1 and a.ndim and a.shape[-1] > 1:  # not contiguous
        return a[..., ::2]
    if how == 2:  # another dtype
        for t in (np.int64, np.float64, np.float32, np.uint8, np.int32):
            if a.dtype != t:
                return a.astype(t)
    if how == 3:  # extreme values
        b = a.copy()
        if b.size:
            flat = b.reshape(-1)
            idx = rng.integers(0, flat.size, size=max(1, flat.size // 4))
            if np.issubdtype(b.dtype, np.floating):
                flat[idx] = rng.choice(np.array([np.nan, np.inf, -np.inf, 1e308, -1e300]))
            else:
                info = np.iinfo(b.dtype)
                flat[idx] = rng.choice(np.array([info.max, info.min, -1, 1 << 30]).astype(b.dtype))
        return b
    return np.zeros((0,) * max(1, a.ndim), dtype=a.dtype)  # empty


def _damaged(x, rng: np.random.Generator):
    if isinstance(x, np.ndarray):
        return _damaged_array(x, rng)
    if isinstance(x, tuple) and hasattr(x, "_fields"):
        name = x._fields[int(rng.integers(0, len(x._fields)))]
        return x._replace(**{name: _damaged(getattr(x, name), rng)})
    if isinstance(x, bool):
        return not x
    if isinstance(x, int | np.integer):
        return int(rng.choice([-1, 0, 63, 1 << 40, int(x) + 1, int(x) - 1]))
    if isinstance(x, float | np.floating):
        return float(rng.choice(NASTY))
    if isinstance(x, str):
        return "bogus"
    return x


def _intercept(rng: np.random.Generator, counts: Counter[str], left: list[int]) -> None:
    """Route every engine entry point through one that passes ``left[0]`` calls on intact
    and damages one argument of the next."""
    for name in ("cast", "plan", "brick", "composite", "block_max", "chessboard"):
        real = getattr(engine, name)

        def call(*args, _real=real, _name=name):
            left[0] -= 1
            if left[0] >= 0:
                return _real(*args)
            i = int(rng.integers(0, len(args)))
            bad = list(args)
            bad[i] = _damaged(args[i], rng)
            try:
                _real(*bad)
                counts[f"damaged {_name}: ran"] += 1
            except (ValueError, TypeError):
                counts[f"damaged {_name}: refused"] += 1
            raise _Damaged

        setattr(engine, name, call)


class _Damaged(Exception):
    """Stops a render after its damaged call (its output is meaningless)."""


def main(argv: list[str]) -> int:
    n, seed = int(argv[1]), int(argv[2])
    rng = np.random.default_rng(seed)
    counts: Counter[str] = Counter()
    for _ in range(n):
        _case(rng, counts)
    left = [0]
    _intercept(rng, counts, left)
    for _ in range(n):
        left[0] = int(rng.integers(0, 40))
        try:
            _case(rng, counts)
        except _Damaged:
            pass
    for key in sorted(counts):
        print(f"{key}: {counts[key]}")
    print(f"FUZZ DONE {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
