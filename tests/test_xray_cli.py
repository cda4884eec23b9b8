"""``--scheme xray`` through the command line and ``render --mode xray`` (in-process)."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image

from sharecast.cli import main


def test_xray_share_render_recover_matches_the_plain_ray_sum(tmp_path, capsys):
    d = tmp_path / "shares"
    assert main(["share", "--phantom-size", "24", "--scheme", "xray", "-o", str(d)]) == 0
    public = json.loads((d / "params.json").read_text())
    assert public["params"]["scheme"] == "xray" and public["params"]["mu_max"] == 10_000
    imgs = []
    for p in range(1, 6):
        out = tmp_path / f"img_{p}.bin"
        assert main(["render-share", str(d / f"share_{p}"), "--size", "32", "-o", str(out)]) == 0
        imgs.append(str(out))
    capsys.readouterr()
    png, npy = tmp_path / "rec.png", tmp_path / "rec.npy"
    args = ["--window", "0.5", "--level", "0.3", "--ray-sum", str(npy)]
    assert main(["recover", *imgs, "-o", str(png), *args]) == 0
    assert "; verified" in capsys.readouterr().out
    rec = np.load(npy)
    plain_png, plain_npy = tmp_path / "plain.png", tmp_path / "plain.npy"
    argv = ["render", "--phantom-size", "24", "--size", "32", "--mode", "xray"]
    assert main([*argv, "-o", str(plain_png), *args[:4], "--ray-sum", str(plain_npy)]) == 0
    plain = np.load(plain_npy)
    assert rec.shape == plain.shape == (32, 32) and plain.max() > 0.05
    assert np.abs(rec - plain).max() < 1e-3  # the bound for a 24³ box is below 3·10^−4
    a = np.asarray(Image.open(png)).astype(int)
    b = np.asarray(Image.open(plain_png)).astype(int)
    assert np.abs(a - b).max() <= 1 and a.std() > 5
    t = tmp_path / "t.png"
    assert main(["recover", *imgs[:3], "-o", str(t), "--transmission", "--colormap", "hot"]) == 0
    assert np.asarray(Image.open(t)).shape == (32, 32, 3)
