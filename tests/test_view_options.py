"""View-time controls (crop, clip planes, opacity adjustment, jitter, τ): public, applied
identically by the plain renderer and every share renderer, so recovery stays exact."""

from __future__ import annotations

import json
from itertools import combinations

import numpy as np
import pytest

from sharecast.classify import RGBAVolume
from sharecast.render import (
    INTERACTIVE_TAU,
    ClipPlane,
    Geometry,
    PreparedOpacity,
    ViewOptions,
    orbit,
    render,
)
from sharecast.render.reference import reference_composite, reference_mod_q
from sharecast.render.shares import render_mod_q
from sharecast.schemes import recover, schemes

CONTROLS = ViewOptions(
    crop=(2.0, 17.0, 1.0, 19.5, 3.0, 14.0),
    clip=(ClipPlane((10.0, 10.0, 8.0), (1.0, 0.7, -0.2)), ClipPlane((0, 0, 12.0), (0, 0, -1))),
    opacity_scale=1.7,
    opacity_curve=((0.0, 0.0), (0.1, 0.02), (0.4, 0.5), (1.0, 1.0)),
)


def _volume(seed=3, shape=(16, 20, 22)):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, shape + (3,), dtype=np.uint8)
    alpha = (rng.random(shape) * 0.9).astype(np.float32)
    alpha[rng.random(shape) > 0.6] = 0
    return RGBAVolume(rgb, alpha, spacing=(1.0, 1.1, 0.9))


def _cam(vol, size=(26, 22), az=35.0, el=20.0, projection="perspective"):
    g = Geometry.of(vol)
    return orbit(
        g.shape,
        g.spacing,
        g.origin,
        azimuth=az,
        elevation=el,
        width=size[0],
        height=size[1],
        projection=projection,
    )


# -- the kernels against the independent numpy reference -------------------------------


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
@pytest.mark.parametrize(
    "opts",
    [
        ViewOptions(jitter=False),
        ViewOptions(),
        CONTROLS,
        CONTROLS.with_(jitter=False, opacity_curve=()),
        ViewOptions(crop=(100.0, 120.0, 0.0, 1.0, 0.0, 1.0)),
    ],
)
def test_kernel_equals_reference_with_controls(opts, projection):
    vol = _volume()
    g = Geometry.of(vol)
    cam = _cam(vol, projection=projection)
    img = render(vol, cam, tau=0.5e-6, options=opts)
    c, a = reference_composite(vol.rgb, vol.alpha, g, cam, tau=0.5e-6, options=opts)
    assert np.array_equal(c, img.color)
    assert np.array_equal(a, img.alpha)


def test_mod_q_kernel_equals_python_integer_reference_with_controls():
    from sharecast.schemes import default_params, share_volume

    vol = _volume(seed=5, shape=(10, 11, 12))
    p = default_params("mpvr")
    sv = share_volume(vol, p)[2]
    g = Geometry.of(vol)
    cam = _cam(vol, size=(11, 9))
    opts = CONTROLS.with_(crop=None)
    c, a = render_mod_q(
        sv.values, PreparedOpacity.build(vol.alpha, g), cam, q=p.q, d=p.d, f=p.f, options=opts
    )
    cr, ar = reference_mod_q(
        sv.values, vol.alpha, g, cam, q=p.q, d=p.d, f=p.f, tau=p.tau, options=opts
    )
    assert np.array_equal(c, cr)
    assert np.abs(a - ar).max() < 1e-12


# -- every scheme: recovery equals the plain render with the same controls --------------


def _tolerance(scheme_name: str) -> int:
    """The scheme's guarantee against the plain render: SR-MSSS exact, the fixed-point /
    rounded ones within 1 level (Theorem 1 and its SR-RSS analogue)."""
    return 0 if scheme_name == "msss" else 1


# the schemes of pre-classified colours (xray has no opacity to adjust and no crop yet)
@pytest.mark.parametrize("scheme", [s for s in schemes() if s.pre_classified], ids=lambda s: s.name)
@pytest.mark.parametrize(
    "opts",
    [CONTROLS, ViewOptions(tau=INTERACTIVE_TAU), ViewOptions(opacity_scale=0.3, jitter=False)],
    ids=["crop-clip-curve", "interactive-tau", "scale-no-jitter"],
)
def test_recovery_equals_plain_with_the_same_controls(scheme, opts):
    vol = _volume()
    p = scheme.params()
    shares = scheme.share_volume(vol, p)
    g = Geometry.of(vol)
    prep = PreparedOpacity.build(vol.alpha, g)
    cam = _cam(vol)
    plain = render(vol, cam, tau=p.tau, prepared=prep, options=opts)
    unchanged = render(vol, cam, tau=p.tau, prepared=prep)
    assert not np.array_equal(plain.rgb, unchanged.rgb)  # the controls do something
    ims = [scheme.render_share(sv, cam, prepared=prep, options=opts) for sv in shares]
    want_alpha = np.floor(plain.alpha * 255 + 0.5) / 255
    for sub in [*combinations(ims, p.k), tuple(ims)]:
        r = recover(list(sub))
        diff = np.abs(r.rgb.astype(int) - plain.rgb.astype(int))
        assert diff.max() <= _tolerance(scheme.name), (scheme.name, len(sub))
        assert np.array_equal(r.alpha, want_alpha)


def test_crop_and_clip_remove_what_lies_outside():
    """A crop box around one half and a clip plane give the same image as zero opacity
    outside (the other half emptied), up to the samples on the boundary itself."""
    vol = _volume()
    g = Geometry.of(vol)
    cam = _cam(vol, projection="parallel")
    nz, ny, nx = g.shape
    # keep x >= 10.5 (world = index here along x): clip plane vs crop box vs emptied volume
    by_plane = render(vol, cam, options=ViewOptions(clip=(ClipPlane((10.5, 0, 0), (1, 0, 0)),)))
    by_crop = render(vol, cam, options=ViewOptions(crop=(10.5, 99, -99, 99, -99, 99)))
    assert np.array_equal(by_plane.color, by_crop.color)
    a = vol.alpha.copy()
    a[:, :, :10] = 0
    emptied = render(RGBAVolume(vol.rgb, a, spacing=vol.spacing), cam)
    full = render(vol, cam)
    # the crop only ever removes samples: where the emptied volume is empty, so is the crop
    assert np.all(by_crop.alpha[emptied.alpha == 0] == 0)
    assert by_crop.alpha.sum() < full.alpha.sum()


def test_opacity_scale_zero_makes_everything_transparent_and_curve_identity_is_identity():
    vol = _volume()
    cam = _cam(vol)
    assert render(vol, cam, options=ViewOptions(opacity_scale=0.0)).alpha.max() == 0.0
    ident = ViewOptions(opacity_curve=((0.0, 0.0), (1.0, 1.0)))
    assert np.array_equal(render(vol, cam, options=ident).color, render(vol, cam).color)


# -- jitter ------------------------------------------------------------------------------


def test_jitter_changes_the_image_and_stays_inside_one_step():
    from sharecast.render.reference import jitter_offsets

    vol = _volume()
    cam = _cam(vol)
    on = render(vol, cam)
    off = render(vol, cam, options=ViewOptions(jitter=False))
    assert not np.array_equal(on.color, off.color)
    j = jitter_offsets(64, 48)
    assert j.min() >= 0.0 and j.max() < 1.0
    # spread over [0, 1): every tenth of the interval is hit, neighbours differ
    assert len(np.unique(np.floor(j * 10))) == 10
    assert np.all(j[1:] != j[:-1])


# -- SR-MSSS exactness: the mechanism of the chest-CT mismatch ---------------------------


def test_msss_recovery_equals_plain_on_exact_integer_colours():
    """A fully opaque region of one colour composites to an exact integer C = Σ D_v C_v
    (Σ D_v = 1), which float64 returns a few ulps either side; without the floor tolerance
    ε = 2^−10 the plain and the recovered floors disagreed on 8 % of such values."""
    from sharecast.schemes import get_scheme

    rgb = np.zeros((24, 24, 24, 3), np.uint8)
    rgb[...] = (255, 200, 131)
    alpha = np.zeros((24, 24, 24), np.float32)
    alpha[4:20, 4:20, 4:20] = 1.0
    vol = RGBAVolume(rgb, alpha)
    msss = get_scheme("msss")
    p = msss.params()
    prep = PreparedOpacity.build(vol.alpha, Geometry.of(vol))
    shares = msss.share_volume(vol, p)
    for opts in (ViewOptions(), ViewOptions(jitter=False)):
        cam = _cam(vol, size=(40, 40), az=33.0, el=17.0)
        plain = render(vol, cam, tau=p.tau, prepared=prep, options=opts)
        assert 255 in plain.rgb  # the white channel is not floored to 254
        ims = [msss.render_share(sv, cam, prepared=prep, options=opts) for sv in shares]
        for sub in [*combinations(ims, p.k), tuple(ims)]:
            assert np.array_equal(recover(list(sub)).rgb, plain.rgb)


# -- the options object --------------------------------------------------------------------


def test_options_serialise_canonically():
    d = CONTROLS.to_dict()
    assert json.loads(CONTROLS.canonical_json()) == d
    again = ViewOptions.from_dict(json.loads(json.dumps(d)))
    assert again == CONTROLS and again.digest() == CONTROLS.digest()
    assert ViewOptions().digest() == ViewOptions.from_dict({}).digest()
    assert ViewOptions().digest() != ViewOptions(jitter=False).digest()
    assert ViewOptions(tau=INTERACTIVE_TAU).digest() != ViewOptions().digest()
    assert ViewOptions(preset="ct-skin").digest() != ViewOptions().digest()
    assert set(d) == {"crop", "clip", "opacity_scale", "opacity_curve", "jitter", "tau", "preset"}


@pytest.mark.parametrize(
    "bad",
    [
        {"crop": [0, 1, 0, 1, 0]},
        {"crop": [2, 1, 0, 1, 0, 1]},
        {"clip": [{"point": [0, 0, 0], "normal": [0, 0, 0]}]},
        {"clip": [{"point": [0, 0, 0], "normal": [1, 0, 0]}] * 7},
        {"clip": [{"point": [0, 0], "normal": [1, 0, 0]}]},
        {"opacity_scale": -1},
        {"opacity_scale": float("nan")},
        {"opacity_curve": [[0, 0.1], [1, 1]]},
        {"opacity_curve": [[0, 0], [0.5, 2], [1, 1]]},
        {"opacity_curve": [[0, 0], [0.6, 0.5], [0.5, 0.7], [1, 1]]},
        {"tau": 1.0},
        {"jitter": "yes"},
        {"colour": 1},
    ],
)
def test_bad_options_are_refused(bad):
    with pytest.raises(ValueError):
        ViewOptions.from_dict(bad)


def test_command_line_forms():
    from sharecast.render.options import parse_crop, parse_curve

    assert parse_crop("0:10,2:3,-1:4") == (0.0, 10.0, 2.0, 3.0, -1.0, 4.0)
    assert ClipPlane.parse("1,2,3:0,0,-1") == ClipPlane((1, 2, 3), (0, 0, -1))
    assert parse_curve("0:0,0.5:0.1,1:1") == ((0.0, 0.0), (0.5, 0.1), (1.0, 1.0))
    for bad in ("0:10,2:3", "a:b,c:d,e:f"):
        with pytest.raises(ValueError):
            parse_crop(bad)
    with pytest.raises(ValueError):
        ClipPlane.parse("1,2,3")


# -- the command line ---------------------------------------------------------------------


def test_cli_render_takes_the_view_time_controls(tmp_path, capsys):
    from PIL import Image

    from sharecast.cli import main

    base = ["render", "--phantom-size", "32", "--size", "40"]
    pics = {}
    for name, extra in {
        "plain": [],
        "crop": ["--view-crop", "0:15,0:31,0:31"],
        "clip": ["--clip", "15,15,15:0,0,1", "--clip", "15,15,15:1,0,0"],
        "opacity": ["--opacity-scale", "0.3", "--opacity-curve", "0:0,0.5:0.2,1:1"],
        "nojitter": ["--no-jitter"],
        "interactive": ["--interactive"],
    }.items():
        png = tmp_path / f"{name}.png"
        assert main([*base, *extra, "-o", str(png)]) == 0
        pics[name] = np.asarray(Image.open(png))
    for name, img in pics.items():
        if name not in ("plain", "interactive"):  # the phantom is not opaque enough for τ
            assert not np.array_equal(img, pics["plain"]), name
    capsys.readouterr()
    for bad in (["--clip", "1,2,3:0,0,0"], ["--view-crop", "1:2"], ["--opacity-curve", "0:1,1:1"]):
        assert main([*base, *bad, "-o", str(tmp_path / "x.png")]) == 2
        assert "error" in capsys.readouterr().err.lower()
