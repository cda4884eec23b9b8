"""``sharecast exposure``: the figures SECURITY.md quotes and the picture of what one
datacenter reconstructs from its share alone (the same for every scheme: only the public
opacity is used)."""

from __future__ import annotations

import numpy as np
from PIL import Image

from sharecast.classify import CropBox, classify, withhold
from sharecast.cli import main
from sharecast.cli._exposure import datacenter_view
from sharecast.render import Geometry, orbit
from sharecast.schemes import default_params, share_volume
from sharecast.volume import shepp_logan_phantom


def _cam(g, size=32):
    return orbit(
        g.shape, g.spacing, g.origin, azimuth=30.0, elevation=15.0, width=size, height=size
    )


def test_datacenter_view_is_the_same_from_every_scheme_and_follows_the_opacity():
    rgba = classify(shepp_logan_phantom(24), "colour-coded")
    cam = _cam(Geometry.of(rgba))
    views = []
    for scheme in ("mpvr", "msss", "rss"):
        sv = share_volume(rgba, default_params(scheme))[-1]
        views.append(datacenter_view(sv.alpha, sv.spacing, sv.origin, cam))
    assert views[0].shape == (32, 32, 3) and views[0].max() > 50  # the shape is seen
    assert all(np.array_equal(v, views[0]) for v in views[1:])
    # withheld voxels are not seen: the view of the masked share differs, and is dark there
    keep = np.ones(rgba.alpha.shape, dtype=np.uint8)
    keep[:, :, :12] = 0
    sv = share_volume(withhold(rgba, keep=keep), default_params("mpvr"))[0]
    masked = datacenter_view(sv.alpha, sv.spacing, sv.origin, cam)
    assert not np.array_equal(masked, views[0])
    assert masked.sum() < views[0].sum()
    cropped = withhold(rgba, crop=CropBox.parse("12:,:,:"))
    assert np.all(cropped.alpha == sv.alpha[:, :, 12:])


def test_cli_exposure_prints_the_figures_and_writes_the_picture(tmp_path, capsys):
    png = tmp_path / "seen.png"
    argv = ["exposure", "--phantom-size", "32", "--max-voxels", "4000", "--permutations", "2"]
    assert main([*argv, "--size", "40", "40", "--picture", str(png)]) == 0
    out = capsys.readouterr().out
    for text in (
        "chi-square against uniform",
        "SR-MSSS (3, 5), one share",
        "bit of the whole colour (exact)",
        "with the palette known",
        "the opacity",
        "what datacenter 1 renders from its share alone",
    ):
        assert text in out, text
    img = np.asarray(Image.open(png))
    assert img.shape == (40, 88, 3)  # plain | gap | datacenter's view
    assert img[:, :40].max() > 0 and img[:, 48:].max() > 0
    # SR-MSSS share 5: the residue C mod 5 is exact, log2(5) ≈ 2.32 bit at most
    line = next(
        ln for ln in out.splitlines() if ln.strip().startswith("share 5 R:") and "exact" in ln
    )
    exact = float(line.split(",")[1].split()[0])
    assert 0.5 < exact <= np.log2(5) + 1e-9
