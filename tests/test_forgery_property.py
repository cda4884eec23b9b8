"""Issue 22: never a wrong image at level verified or corrected, whatever a coalition sends.

A hypothesis property over every scheme (SR-MPVR, SR-MSSS, SR-RSS, X-ray) × small (k, n) ×
coalitions of 1..k − 1 datacenters × strategies (random values, extreme finite values,
NaN/±inf where the in-process path admits them, polynomial shifts through chosen honest
subsets, opacity-only and consistent opacity shifts, single targeted pixels, shifts within
the residual tolerance).  The client recovers from all n share images with the default
(coalition-safe) radius.  The property:

* no exception, and a datacenter is named only if it is in the coalition;
* if the coalition is within what the guarantee covers (c ≤ ``guarantee.detects``) and
  the level is verified or corrected, the image is the honest one: equal for SR-MPVR and
  X-ray (the ray sum too), equal opacity everywhere, and for the real-valued schemes
  (SR-MSSS, SR-RSS) equal except at values the guarantee's text counts as within the
  share tolerance of a level boundary, by at most the levels it states.

Derandomised, a few hundred cases, well under the suite's time budget.
"""

from __future__ import annotations

import dataclasses
import re
from functools import cache

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sharecast.classify import RGBAVolume
from sharecast.render import orbit
from sharecast.schemes import Level, MuVolume, default_params, recover, render_share, share_volume
from sharecast.schemes.msss import share_precision

CONFIGS = [
    ("mpvr", 2, 3, {}),
    ("mpvr", 3, 5, {}),
    ("mpvr", 3, 6, {}),
    ("msss", 2, 3, {}),
    ("msss", 3, 5, {}),
    ("msss", 3, 6, {}),
    ("rss", 4, 5, {}),
    ("rss", 4, 6, {"coef_max": 1000}),
    ("xray", 2, 3, {}),
    ("xray", 3, 5, {}),
    ("xray", 3, 6, {}),
]
STRATEGIES = [
    "random",
    "extreme",
    "nonfinite",
    "poly",
    "opacity",
    "opacity_same",
    "single",
    "tolerance",
]
HUGE = 1.7e308
SHAPE = (6, 6, 6)


@cache
def honest(i: int):
    """(share images, their recovery) of config i: a 6×6 image of a small random volume."""
    scheme, k, n, kw = CONFIGS[i]
    rng = np.random.default_rng(i)
    p = default_params(scheme, k, n, **kw)
    cam = orbit(
        SHAPE, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), azimuth=25, elevation=15, width=6, height=6
    )
    if scheme == "xray":
        vol = MuVolume(rng.integers(0, p.mu_max + 1, SHAPE).astype(np.int64), p.d)
    else:
        rgb = rng.integers(0, 256, SHAPE + (3,), dtype=np.uint8)
        alpha = rng.choice([0.0, 0.2, 1.0], SHAPE).astype(np.float32)
        vol = RGBAVolume(rgb, alpha)
    ims = [render_share(sv, cam) for sv in share_volume(vol, p)]
    return ims, recover(ims)


def _poly_shift(x: int, spared: list[int], c):
    """c·Π_{j∈S}(x − j): zero at the spared (honest) shares, so they and the coalition lie
    on one shifted polynomial of degree ≤ k − 1."""
    out = 1
    for j in spared:
        out *= x - j
    return c * out


def _forge(i: int, coalition: list[int], strategy: str, data) -> list:
    ims, _ = honest(i)
    scheme, k, n, _ = CONFIGS[i]
    p = ims[0].params
    q = getattr(p, "q", None)
    vmax = p.image_value_max
    honest_x = [x for x in range(1, n + 1) if x not in coalition]
    out = list(ims)
    shape = ims[0].values.shape
    mask = data.draw(st.sampled_from(["all", "some", "one"]))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    if mask == "all":
        where = np.ones(shape, dtype=bool)
    elif mask == "some":
        where = rng.random(shape) < 0.3
    else:
        where = np.zeros(shape, dtype=bool)
        where[tuple(rng.integers(0, s) for s in shape)] = True
    if strategy == "nonfinite" and scheme != "msss":
        strategy = "extreme"  # integer share images hold no NaN
    if strategy.startswith("opacity") and scheme == "xray":
        strategy = "poly"  # no opacity in the X-ray scheme
    if strategy == "tolerance" and scheme in ("mpvr", "xray"):
        strategy = "single"  # no tolerance over GF(q)
    spared = data.draw(
        st.lists(
            st.sampled_from(honest_x),
            min_size=min(k - 1, len(honest_x)),
            max_size=min(k - 1, len(honest_x)),
            unique=True,
        )
    )
    if scheme == "mpvr":
        c = data.draw(st.integers(1, q - 1))
    elif scheme == "xray":
        c = data.draw(st.integers(1, q - 1))
    elif scheme == "rss":
        c = data.draw(st.integers(-3000, 3000))
    else:
        c = data.draw(st.floats(-300.0, 300.0, allow_nan=False))
    extreme_f = [HUGE, -HUGE, np.finfo(np.float64).max, 5e-324, -0.0, 1e300, -1e-3]
    if q:
        extreme_i = [0, -1, q - 1, q, 2**62, -(2**62)]
    else:
        extreme_i = [-1, 0, int(vmax or 0), int(vmax or 0) + 1, 2**53, 2**62, -(2**62)]
    same = data.draw(st.integers(0, 255))
    for x in coalition:
        im = ims[x - 1]
        v = im.values.copy()
        op = None if im.opacity is None else im.opacity.copy()
        if strategy == "random":
            if scheme == "msss":
                r = rng.random(shape) * float(np.abs(v).max() + 1) * 2
            else:
                r = rng.integers(0, int(vmax) + 1, shape, dtype=np.int64)
            v = np.where(where, r.astype(v.dtype), v)
        elif strategy == "extreme":
            e = data.draw(st.sampled_from(extreme_f if scheme == "msss" else extreme_i))
            v = v.astype(np.float64 if scheme == "msss" else np.int64)
            v[where] = e
        elif strategy == "nonfinite":
            e = data.draw(st.sampled_from([np.nan, np.inf, -np.inf]))
            v = v.astype(np.float64)
            v[where] = e
        elif strategy == "poly":
            d = _poly_shift(x, spared, c)
            if q:
                v = np.where(where, (v + d % q) % q, v)
            else:
                v = np.where(where, v + d, v)
        elif strategy == "opacity":
            assert op is not None
            w2 = where[..., 0]
            op[w2] = rng.integers(0, 256, int(w2.sum()), dtype=np.uint8)
        elif strategy == "opacity_same":
            assert op is not None
            op[where[..., 0]] = same  # every colluder the same value: a consistent shift
        elif strategy == "single":
            idx = tuple(rng.integers(0, s) for s in shape)
            step = data.draw(st.sampled_from([1, -1, 7, 10**6]))
            if q:
                v[idx] = (v[idx] + step) % q
            else:
                v[idx] = v[idx] + step
        else:  # tolerance: moves within the residual tolerance of the share precision
            if scheme == "msss":
                f = data.draw(st.floats(-60.0, 60.0, allow_nan=False))
                v = np.where(where, v + f * share_precision(v, p.precision), v)
            else:  # SR-RSS: whole 10^−g units, within the 0.5-per-share rounding tolerance
                v = np.where(where, np.clip(v + data.draw(st.integers(-8, 8)), 0, None), v)
        out[x - 1] = dataclasses.replace(im, values=v, opacity=op)
    return out


_CAVEAT = re.compile(r"(\d+) colour value\(s\) lie within .* up to (\d+) level")


@settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data())
def test_no_coalition_gets_a_wrong_image_accepted(data):
    i = data.draw(st.integers(0, len(CONFIGS) - 1), label="config")
    scheme, k, n, _ = CONFIGS[i]
    size = data.draw(st.integers(1, k - 1), label="coalition size")
    coalition = data.draw(
        st.lists(st.integers(1, n), min_size=size, max_size=size, unique=True), label="coalition"
    )
    strategy = data.draw(st.sampled_from(STRATEGIES), label="strategy")
    _, good = honest(i)
    with np.errstate(all="ignore"):
        forged = _forge(i, coalition, strategy, data)
    r = recover(forged)
    g = r.guarantee
    assert g.level is not Level.FAILED
    assert set(r.named) <= set(coalition), (r.named, coalition, g.text)
    if g.level not in (Level.VERIFIED, Level.CORRECTED) or len(coalition) > g.detects:
        return
    np.testing.assert_array_equal(r.opacity, good.opacity)
    diff = np.abs(r.rgb.astype(int) - good.rgb.astype(int))
    if scheme in ("mpvr", "xray"):
        np.testing.assert_array_equal(r.rgb, good.rgb)
        if scheme == "xray":
            np.testing.assert_array_equal(r.ray_sum_fixed, good.ray_sum_fixed)
        return
    if diff.any():  # only where the text says so, by at most what it says
        m = _CAVEAT.search(g.text)
        assert m is not None, (g.text, int((diff > 0).sum()))
        assert int(m.group(1)) >= int((diff > 0).sum()) and int(m.group(2)) >= diff.max()
