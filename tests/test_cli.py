"""The command line, run in-process through ``sharecast.cli.main``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from sharecast.cli import main


def test_info_and_render_phantom(tmp_path, capsys):
    assert main(["info", "--phantom-size", "24"]) == 0
    out = capsys.readouterr().out
    assert "24 x 24 x 24" in out and "lesion_range" in out
    png = tmp_path / "r.png"
    assert main(["render", "--phantom-size", "32", "--size", "40", "30", "-o", str(png)]) == 0
    im = Image.open(png)
    assert im.size == (40, 30) and im.mode == "RGB"  # over black: the one image convention
    assert np.asarray(im).max() > 0 and (np.asarray(im)[0, 0] == 0).all()
    argv = ["render", "--phantom-size", "32", "--size", "40", "30", "--transparent"]
    assert main([*argv, "-o", str(png)]) == 0
    im = Image.open(png)
    assert im.size == (40, 30) and im.mode == "RGBA"
    assert np.asarray(im)[..., 3].max() > 0


def test_bad_input_is_a_clear_error(tmp_path, capsys):
    missing = tmp_path / "nope.nrrd"
    assert main(["info", str(missing)]) == 2
    assert "not found" in capsys.readouterr().err
    bad = ["render", "--phantom-size", "24", "--size", "0", "-o", str(tmp_path / "x.png")]
    assert main(bad) == 2
    assert "image size" in capsys.readouterr().err


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
def test_share_render_recover_chain(tmp_path, capsys, scheme):
    d = tmp_path / "shares"
    assert main(["share", "--phantom-size", "24", "--scheme", scheme, "-o", str(d)]) == 0
    public = json.loads((d / "params.json").read_text())
    assert public["params"]["scheme"] == scheme and "rgb" not in json.dumps(public)
    k = 4 if scheme == "rss" else 3
    imgs = []
    for p in range(1, 6):
        out = tmp_path / f"img_{p}.bin"
        assert main(["render-share", str(d / f"share_{p}"), "--size", "32", "-o", str(out)]) == 0
        imgs.append(str(out))
    capsys.readouterr()
    png = tmp_path / "rec.png"
    assert main(["recover", *imgs[:k], "-o", str(png)]) == 0
    assert "NOT verified" in capsys.readouterr().out
    assert main(["recover", *imgs, "-o", str(png)]) == 0
    assert "; verified" in capsys.readouterr().out
    assert main(["recover", *imgs[: k - 1], "-o", str(png)]) == 2
    assert "are needed" in capsys.readouterr().err
