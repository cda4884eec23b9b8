"""Share-time withholding (``--crop``, ``--mask``): withheld voxels are shared as nothing —
opacity 0 in every share volume and a sharing of colour 0 — and the recovered image is the
plain render of the withheld volume, in every scheme; the CLI options name the file's own
voxel indices, also for a file whose orientation is a reflection."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
from oriented_files import write_nrrd

from sharecast.classify import (
    CropBox,
    RGBAVolume,
    WithholdError,
    apply_crop,
    apply_mask,
    classify,
    opacity_u8,
    withhold,
)
from sharecast.cli import main
from sharecast.cli._withhold import withhold_from_args
from sharecast.render import Geometry, orbit, render
from sharecast.schemes import (
    MPVRParams,
    MSSSParams,
    RSSParams,
    default_params,
    recover,
    render_share,
    share_volume,
)
from sharecast.schemes import files as share_files
from sharecast.sharing import integer_reconstruct, ramp_reconstruct, shamir_reconstruct
from sharecast.volume import Volume, shepp_logan_phantom
from sharecast.volume.orientation import right_handed


def _rgba(n: int = 24) -> RGBAVolume:
    return classify(shepp_logan_phantom(n), "colour-coded")


def _half_mask(rgba: RGBAVolume) -> np.ndarray:
    keep = np.ones(rgba.alpha.shape, dtype=np.uint8)
    keep[:, :, : rgba.alpha.shape[2] // 2] = 0  # withhold the low-x half
    return keep


def _secret_at(shares, drop: np.ndarray) -> np.ndarray:
    """The colour secrets of the voxels ``drop``, reconstructed from the first k shares
    (every scheme's own reconstruction: Shamir mod q, integer Lagrange, ramp)."""
    p = shares[0].params
    sub = shares[: p.k]
    xs = [s.x for s in sub]
    vals = np.stack([s.values[drop] for s in sub])
    if isinstance(p, MPVRParams):
        return shamir_reconstruct(vals, xs, p.q)
    if isinstance(p, MSSSParams):
        return integer_reconstruct(vals, xs)
    assert isinstance(p, RSSParams)
    return ramp_reconstruct(vals[..., 0], xs, p.t)


def test_mask_zeroes_opacity_and_colour():
    rgba = _rgba()
    keep = _half_mask(rgba)
    out = apply_mask(rgba, keep)
    drop = keep == 0
    assert (rgba.alpha[drop] > 0).any()  # the mask withholds visible voxels
    assert np.all(out.alpha[drop] == 0) and np.all(out.rgb[drop] == 0)
    assert np.array_equal(out.alpha[~drop], rgba.alpha[~drop])
    assert np.array_equal(out.rgb[~drop], rgba.rgb[~drop])
    with pytest.raises(WithholdError, match="does not fit"):
        apply_mask(rgba, keep[:-1])


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
def test_withheld_voxels_in_every_share_volume(scheme):
    rgba = _rgba()
    keep = _half_mask(rgba)
    drop = keep == 0
    shares = share_volume(withhold(rgba, keep=keep), default_params(scheme))
    for sv in shares:
        assert np.all(sv.alpha[drop] == 0)
    assert np.all(_secret_at(shares, drop) == 0)  # the shared colour is 0
    assert np.any(_secret_at(shares, ~drop) != 0)  # (the check can fail)


@pytest.mark.parametrize("scheme", ["mpvr", "msss", "rss"])
def test_recovered_equals_plain_render_of_withheld_volume(scheme):
    rgba = _rgba(32)
    masked = withhold(rgba, keep=_half_mask(rgba), crop=CropBox.parse("2:30,:,4:"))
    p = default_params(scheme)
    g = Geometry.of(masked)
    cam = orbit(g.shape, g.spacing, g.origin, azimuth=-60.0, elevation=20.0, width=40, height=32)
    plain = render(masked, cam, tau=p.tau)
    full = render(rgba, cam, tau=p.tau)
    assert np.abs(plain.rgb.astype(int) - full.rgb).max() > 16  # something was withheld
    res = recover([render_share(s, cam) for s in share_volume(masked, p)])
    assert res.verified
    assert np.abs(res.rgb.astype(int) - plain.rgb).max() <= 1  # the schemes' bound
    assert np.array_equal(res.alpha, np.floor(plain.alpha * 255 + 0.5) / 255)


def test_crop_parse_resolve_and_origin():
    box = CropBox.parse("2:5, :, 3:")
    assert box.resolve((8, 6, 4)) == ((2, 0, 3), (5, 6, 4))
    assert str(box) == "2:5,:,3:"
    assert box.flipped_x(8).resolve((8, 6, 4)) == ((3, 0, 3), (6, 6, 4))
    for bad in ("1:2,3:4", "a:2,:,:", "1:2:3,:,:", "-1:2,:,:"):
        with pytest.raises(WithholdError):
            CropBox.parse(bad)
    with pytest.raises(WithholdError, match="not inside"):
        CropBox.parse("5:5,:,:").resolve((8, 6, 4))
    with pytest.raises(WithholdError, match="not inside"):
        CropBox.parse("0:9,:,:").resolve((8, 6, 4))
    rng = np.random.default_rng(1)
    rgba = RGBAVolume(
        rng.integers(0, 256, (4, 6, 8, 3), dtype=np.uint8),
        rng.random((4, 6, 8), dtype=np.float32),
        spacing=(0.5, 1.0, 2.0),
        origin=(10.0, 20.0, 30.0),
    )
    d = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # a rotation
    out = apply_crop(rgba, box, direction=d)
    assert out.shape == (1, 6, 3)
    assert np.array_equal(out.rgb, rgba.rgb[3:, :, 2:5])
    want = np.array(rgba.origin) + d @ (np.array(rgba.spacing) * [2, 0, 3])
    assert np.allclose(out.origin, want)  # the first kept voxel keeps its patient position


def test_reflected_file_crop_and_mask_use_the_file_index_frame(tmp_path):
    """A file whose direction is a reflection is rendered with index x reversed; --crop and
    --mask still name the file's voxels (as `sharecast info` shows them)."""
    nz, ny, nx = 3, 4, 5
    data = np.arange(nz * ny * nx, dtype=np.int16).reshape(nz, ny, nx) + 1
    d = np.diag([-1.0, 1.0, 1.0])
    spacing, origin = (1.5, 1.0, 2.0), (4.0, 5.0, 6.0)
    vol_file = Volume(data, spacing, origin, direction=tuple(map(tuple, d)))
    vol = right_handed(vol_file)
    assert vol.meta.get("index_x_reversed")
    rgb = np.repeat((vol.data % 256).astype(np.uint8)[..., None], 3, axis=-1)
    rgba = RGBAVolume(rgb, np.full(vol.data.shape, 0.5, np.float32), vol.spacing, vol.origin)
    # crop the file's column i = 0: after the flip it is the last column
    args = argparse.Namespace(crop=CropBox.parse("0:1,:,:"), mask=None)
    out = withhold_from_args(args, vol, rgba)
    assert out.dims == (1, ny, nz)
    assert np.array_equal(out.rgb[..., 0], (data[:, :, :1] % 256).astype(np.uint8))
    assert np.allclose(out.origin, origin)  # the file's voxel (0, 0, 0)
    # a mask keeping the file's column i = 0, as an oriented NRRD and as a plain .npy
    lab = np.zeros(data.shape, dtype=np.uint8)
    lab[:, :, 0] = 7
    np.save(tmp_path / "m.npy", lab)
    for path in (write_nrrd(tmp_path, lab, spacing, origin, d, name="m.nrrd"), tmp_path / "m.npy"):
        out = withhold_from_args(argparse.Namespace(crop=None, mask=path), vol, rgba)
        kept = out.alpha > 0
        assert kept.sum() == nz * ny and np.all(kept[:, :, nx - 1])
        assert np.array_equal(out.rgb[kept][:, 0], (data[:, :, 0].reshape(-1) % 256))
    wrong = write_nrrd(tmp_path, lab, spacing, (0.0, 0.0, 0.0), d, name="w.nrrd")
    with pytest.raises(WithholdError, match="differ"):
        withhold_from_args(argparse.Namespace(crop=None, mask=wrong), vol, rgba)


def test_cli_share_crop_and_mask(tmp_path, capsys):
    n = 24
    keep = np.ones((n, n, n), dtype=np.uint8)
    keep[:, :, :10] = 0
    np.save(tmp_path / "mask.npy", keep)
    out = tmp_path / "shares"
    argv = ["share", "--phantom-size", str(n), "--scheme", "msss", "-o", str(out)]
    assert main([*argv, "--mask", str(tmp_path / "mask.npy"), "--crop", "2:22,:,3:"]) == 0
    assert "withheld:" in capsys.readouterr().out
    meta = json.loads((out / "params.json").read_text())
    assert meta["shape_zyx"] == [n - 3, n, 20]
    full = classify(shepp_logan_phantom(n), "colour-coded")
    sx, sy, sz = full.spacing
    assert np.allclose(meta["origin"], np.add(full.origin, (2 * sx, 0.0, 3 * sz)))
    drop = (keep == 0)[3:, :, 2:22]
    shares = [share_files.read_volume(out / f"share_{x}" / "share.bin") for x in range(1, 6)]
    for sv in shares:
        assert sv.shape == (n - 3, n, 20)
        assert np.all(sv.alpha[drop] == 0)
        # share volumes carry the opacity as 8 bits (round(255·A), wire version 2)
        want = opacity_u8(full.alpha[3:, :, 2:22]).astype(np.float32) / np.float32(255)
        assert np.array_equal(sv.alpha[~drop], want[~drop])
    assert np.all(_secret_at(shares, drop) == 0)
    # the plain render with the same options shows the same (withheld) volume
    png = tmp_path / "r.png"
    r = ["render", "--phantom-size", str(n), "--size", "32", "32", "-o", str(png)]
    assert main([*r, "--mask", str(tmp_path / "mask.npy"), "--crop", "2:22,:,3:"]) == 0
    assert png.is_file()
    # refused, one line each: a mask of another grid, a box outside the volume, bad syntax
    np.save(tmp_path / "small.npy", keep[:-1])
    assert main([*argv, "--mask", str(tmp_path / "small.npy")]) == 2
    assert "differ from the volume's" in capsys.readouterr().err
    assert main([*argv, "--crop", "0:99,:,:"]) == 2
    assert "not inside 0:24" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--crop", "0:5"])
    assert exc.value.code == 2
    assert "three ranges" in capsys.readouterr().err


def test_cli_publish_has_the_options():
    from sharecast.cli import build_parser

    p = build_parser(["publish"])
    args = p.parse_args(
        ["publish", "--datacenter", "a=http://127.0.0.1:1", "--crop", "1:2,:,:", "--mask", "m"]
    )
    assert args.crop == CropBox.parse("1:2,:,:") and str(args.mask) == "m"


def test_cli_publish_crop_and_mask_through_datacenters(tmp_path, monkeypatch, capsys):
    """publish --mask --crop to real datacenters: the manifest's grid is the box, and the
    image viewed through them is the plain render of the same withheld volume."""
    from PIL import Image

    from sharecast.net.cluster import start_datacenters

    n = 24
    keep = np.ones((n, n, n), dtype=np.uint8)
    keep[:, :, :10] = 0
    np.save(tmp_path / "mask.npy", keep)
    withheld = ["--mask", str(tmp_path / "mask.npy"), "--crop", "2:22,:,3:"]
    dcs = start_datacenters(3, tmp_path / "dcs", extra_args=["--log-level", "warning"])
    try:
        k = dcs.keys
        monkeypatch.setenv("SHARECAST_OWNER_KEY", str(k.owner_key_file))
        monkeypatch.setenv("SHARECAST_CLIENT_KEY", str(k.client_key_file))
        man = tmp_path / "m.json"
        pub = ["publish", "--phantom-size", str(n), "--scheme", "msss", "-k", "2", "--quiet"]
        pub += ["--manifest", str(man), "--ca", str(dcs.ca), *withheld]
        for e in dcs.endpoints:
            pub += ["--datacenter", e]
        assert main(pub) == 0
        geo = json.loads(man.read_text())["manifest"]["geometry"]
        assert geo["shape"] == [n - 3, n, 20]
        view = ["view", "--manifest", str(man), "--owner-key", str(k.owner_pub)]
        view += ["--ca", str(dcs.ca), "--size", "40", "40", "--azimuth", "60"]
        assert main([*view, "-o", str(tmp_path / "v.png")]) == 0
    finally:
        dcs.stop()
    ren = ["render", "--phantom-size", str(n), "--size", "40", "40", "--azimuth", "60"]
    assert main([*ren, "--fit", "volume", *withheld, "-o", str(tmp_path / "r.png")]) == 0
    a = np.asarray(Image.open(tmp_path / "v.png"), dtype=int)
    b = np.asarray(Image.open(tmp_path / "r.png"), dtype=int)
    assert a.shape == b.shape and np.abs(a - b).max() <= 1 and b.max() > 0
