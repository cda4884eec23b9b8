"""The command line with oriented files: default anterior view, --view, JPEG, letters,
``info`` (orientation, DICOM series, value mapping), ``preset``, the share-image rule."""

from __future__ import annotations

import json

import numpy as np
import pytest
from oriented_files import write_dicom, write_nifti
from PIL import Image
from test_views import ORIGIN, SPACING, TF, _check, _marked_array, _marker_side

from sharecast.classify import get_preset
from sharecast.cli import main

#: stored top-down (z reversed, a reflection) in RAS order: the worst case for a naive view
D = np.diag([-1.0, -1.0, -1.0])


@pytest.fixture
def nifti(tmp_path):
    p = write_nifti(tmp_path, _marked_array(D), SPACING, ORIGIN, D)
    tf = tmp_path / "tf.json"
    TF.save(tf)
    return p, tf


def _render(tmp_path, nifti, out, *extra):
    p, tf = nifti
    argv = ["render", str(p), "--preset", str(tf), "--no-shading", "--size", "64", "-o"]
    return main([*argv, str(tmp_path / out), *extra])


def test_render_default_view_is_anterior_head_up_as_jpeg(tmp_path, nifti, capsys):
    assert _render(tmp_path, nifti, "a.jpg") == 0
    im = Image.open(tmp_path / "a.jpg")
    assert im.format == "JPEG" and im.mode == "RGB" and im.size == (64, 64)
    _check(_marker_side(np.asarray(im)), (+1, +1), "default view")  # patient L, S: right, up
    assert _render(tmp_path, nifti, "p.png", "--view", "posterior") == 0
    _check(_marker_side(np.asarray(Image.open(tmp_path / "p.png"))), (-1, +1), "posterior")
    assert _render(tmp_path, nifti, "s.png", "--view", "anterior", "--azimuth", "180") == 0
    _check(_marker_side(np.asarray(Image.open(tmp_path / "s.png"))), (-1, +1), "az 180")


def test_orientation_marker_and_bad_picture_options(tmp_path, nifti, capsys):
    assert _render(tmp_path, nifti, "m.png", "--orientation-marker") == 0
    px = np.asarray(Image.open(tmp_path / "m.png")).astype(int)
    yellow = (px[..., 0] > 200) & (px[..., 1] > 200) & (px[..., 2] < 80)
    assert yellow[:, 48:].any() and yellow[:16].any()  # "L" at the right, "S" on top
    capsys.readouterr()
    assert _render(tmp_path, nifti, "t.jpg", "--transparent") == 2
    assert "no alpha channel" in capsys.readouterr().err
    assert _render(tmp_path, nifti, "x.share") == 2
    assert "not a picture file name" in capsys.readouterr().err
    assert _render(tmp_path, nifti, "u.png", "--view", "left", "--up=+z") == 2
    assert "--up" in capsys.readouterr().err


def test_render_share_refuses_a_picture_extension(tmp_path, capsys):
    assert main(["render-share", str(tmp_path / "share_1"), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "not a picture" in err and "--png" in err and err.count("\n") == 1


def test_info_orientation_and_value_mapping(tmp_path, nifti, capsys):
    assert main(["info", str(nifti[0])]) == 0
    out = capsys.readouterr().out
    assert "orientation : RAI" in out  # x -> R, y -> A, z -> I
    assert "value map" in out and "HU presets" in out and "MR presets" in out
    np.save(tmp_path / "a.npy", _marked_array(np.eye(3)))
    assert main(["info", str(tmp_path / "a.npy")]) == 0
    out = capsys.readouterr().out
    assert "orientation unknown" in out
    hu_line = next(ln for ln in out.splitlines() if "HU presets" in ln)
    assert "(linear:" in hu_line  # int16 0..250 without units: stretched
    assert main(["info", str(tmp_path / "a.npy"), "--mapping", "offset"]) == 0
    hu_line = next(ln for ln in capsys.readouterr().out.splitlines() if "HU presets" in ln)
    assert "v = 1 * preset + 1024" in hu_line and "(offset: forced" in hu_line


def test_info_lists_the_series_of_a_dicom_folder(tmp_path, capsys):
    arr = _marked_array(np.eye(3))
    a = write_dicom(tmp_path, arr, SPACING, ORIGIN, np.eye(3), name="a")
    b = write_dicom(tmp_path, arr[:5], SPACING, ORIGIN, np.eye(3), name="b")
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    for src in (a, b):
        for f in src.iterdir():
            f.rename(mixed / f"{src.name}_{f.name}")
    assert main(["info", str(mixed)]) == 2  # listed, then: which one?
    cap = capsys.readouterr()
    out = cap.out
    assert "2 DICOM series" in out and "--series-uid UID" in cap.err
    lines = [ln for ln in out.splitlines() if " CT " in ln]
    assert len(lines) == 2 and any(" 14 slices" in ln for ln in lines)
    assert any("  5 slices" in ln for ln in lines) and "spacing 1 x 1.2 x 1.5 mm" in out
    uid = next(ln.split()[0] for ln in lines if "  5 slices" in ln)
    assert main(["info", str(mixed), "--series-uid", uid]) == 0
    assert "5 (x, y, z)" in capsys.readouterr().out.replace("22 x 18 x ", "")
    assert main(["render", str(mixed), "-o", str(tmp_path / "x.png")]) == 2
    assert "--series-uid" in capsys.readouterr().err


def test_preset_show_and_list(capsys):
    assert main(["preset", "show", "ct-bone"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d == get_preset("ct-bone").to_dict()
    assert main(["preset", "list"]) == 0
    names = capsys.readouterr().out.split()
    assert "ct-bone" in names and not any(n.endswith("mip") for n in names)
    assert main(["preset", "show", "ct-mip"]) == 2
    assert "cannot be computed from shares" in capsys.readouterr().err


def test_share_chain_uses_the_orientation(tmp_path, nifti, capsys):
    """share records the (public) direction; render-share's default view is the same
    anterior view as render's, so the recovered image shows the marker on the right, up."""
    p, tf = nifti
    d = tmp_path / "shares"
    assert main(["share", str(p), "--preset", str(tf), "--no-shading", "-o", str(d)]) == 0
    public = json.loads((d / "params.json").read_text())
    assert public["direction"] is not None
    imgs = []
    for x in (1, 2, 3):
        out = tmp_path / f"img_{x}.share"
        assert main(["render-share", str(d / f"share_{x}"), "--size", "64", "-o", str(out)]) == 0
        imgs.append(str(out))
    assert main(["recover", *imgs, "-o", str(tmp_path / "rec.png")]) == 0
    _check(_marker_side(np.asarray(Image.open(tmp_path / "rec.png"))), (+1, +1), "recovered")


def test_allow_nonuniform_resamples_with_a_warning(tmp_path, capsys):
    arr = _marked_array(np.eye(3))
    d = write_dicom(tmp_path, arr, SPACING, ORIGIN, np.eye(3), name="gap")
    (d / "IM0006.dcm").unlink()  # a missing slice
    assert main(["info", str(d)]) == 2
    err = capsys.readouterr().err
    assert "non-uniform slice spacing" in err and "--allow-nonuniform" in err
    assert main(["info", str(d), "--allow-nonuniform"]) == 0
    cap = capsys.readouterr()
    assert "warning:" in cap.err and "resampled linearly to 14 slices" in cap.err
    assert "22 x 18 x 14 (x, y, z)" in cap.out and "orientation : LPS" in cap.out
