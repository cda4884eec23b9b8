"""Crop boxes and clip planes in patient space (issue 25, point 1): known answers.

The volume: background −1000, and 8 markers (3×3×3 voxels), one in each octant of the
index box, marker ``m`` (1..8) holding the value ``100·m``. It is written with a known
voxel-to-LPS transform ``P = origin + D·diag(spacing)·(i, j, k)`` through
``tests/oriented_files.py`` in every oriented format (NIfTI, NRRD LPS and RAS, MetaImage,
VTI, DICOM), for identity, flipped, reflected and oblique ``D``.

The known answer comes from outside the code under test: the patient position of each
marker centre is computed here from the transform *written* into the file, so a clip
``x_LPS ≥ s`` (the patient's left) must keep exactly the markers with ``P_x > s``; ``s`` is
the middle of the widest gap between the markers' ``P_x`` (and the test checks that each
marker's trilinear support, ``Σ_a |D_xa|·2·spacing_a`` either side, clears it). Which
pixels show marker ``m`` is measured by rendering a volume that holds marker ``m`` only
(labels read back from the file, no clip): its *own* pixels are those no other marker
covers. A kept marker must cover its own pixels, a removed one must leave them empty.
"""

from __future__ import annotations

import numpy as np
import pytest
from oriented_files import WRITERS, rotation
from PIL import Image

from sharecast.classify import RGBAVolume
from sharecast.render import ClipPlane, ViewOptions, render
from sharecast.render.patient import (
    PatientFrame,
    index_crop_options,
    kept_region,
    patient_bounds,
    patient_options,
)
from sharecast.render.views import named_view
from sharecast.volume import load_volume
from sharecast.volume.orientation import right_handed

N = (33, 31, 29)  # nx, ny, nz
SPACING = (1.0, 0.9, 1.2)
ORIGIN = (-10.0, 20.0, -5.0)
SIZE = 56

CASES = {
    "identity": np.eye(3),
    "RAS-storage": np.diag([-1.0, -1.0, 1.0]),
    "coronal": np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]),
    "z-top-down": np.diag([1.0, 1.0, -1.0]),  # a reflection: index x reversed to render
    "oblique": rotation(15.0, -10.0, 20.0),
    "oblique-flipped": rotation(0.0, 15.0, -20.0) @ np.diag([-1.0, 1.0, 1.0]),
}


def _centres() -> np.ndarray:
    lo = [round(0.2 * (n - 1)) for n in N]
    hi = [round(0.8 * (n - 1)) for n in N]
    return np.array([[(hi if (m >> a) & 1 else lo)[a] for a in range(3)] for m in range(8)])


def _array() -> np.ndarray:
    nx, ny, nz = N
    a = np.full((nz, ny, nx), -1000, dtype=np.int16)
    for m, (i, j, k) in enumerate(_centres(), start=1):
        a[k - 1 : k + 2, j - 1 : j + 2, i - 1 : i + 2] = 100 * m
    return a


def _marker_lps(d: np.ndarray) -> np.ndarray:
    """Patient (LPS) centre of markers 1..8, from the transform written (rows)."""
    return np.asarray(ORIGIN) + (_centres() * np.asarray(SPACING)) @ np.asarray(d).T


def _split(d: np.ndarray, axis: int) -> float:
    """The middle of the widest gap between the markers' patient coordinate ``axis``,
    checked to clear every marker's trilinear support."""
    v = np.sort(_marker_lps(d)[:, axis])
    g = np.diff(v)
    i = int(np.argmax(g))
    s = float((v[i] + v[i + 1]) / 2)
    half = float(np.abs(np.asarray(d)[axis]) @ (2 * np.asarray(SPACING)))
    assert g[i] / 2 - half > 0.3, "test geometry: markers too close to the plane"
    return s


def _formats(d: np.ndarray) -> list[str]:
    return [w for w in WRITERS if w != "dicom" or np.linalg.det(d) > 0]


def _load(tmp_path, fmt: str, d: np.ndarray):
    folder = tmp_path / fmt
    folder.mkdir()
    path = WRITERS[fmt](folder, _array(), SPACING, ORIGIN, d)
    return path, right_handed(load_volume(path))


def _rgba(vol, keep=None) -> RGBAVolume:
    data = np.asarray(vol.data)
    label = np.where(data > 0, data // 100, 0)
    on = label > 0 if keep is None else np.isin(label, list(keep))
    rgb = np.zeros(data.shape + (3,), dtype=np.uint8)
    rgb[on] = 200
    alpha = np.where(on, 0.95, 0.0).astype(np.float32)
    return RGBAVolume(rgb, alpha, spacing=vol.spacing, origin=vol.origin)


def _camera(vol, size=SIZE):
    """The camera `--view anterior --azimuth 25 --elevation 20 --projection parallel
    --fit volume --size N` gives."""
    return named_view(
        vol.shape,
        vol.spacing,
        vol.origin,
        vol.direction,
        view="anterior",
        azimuth=25.0,
        elevation=20.0,
        width=size,
        height=size,
        projection="parallel",
    )


def _own_pixels(vol, cam) -> dict[int, np.ndarray]:
    """Marker m's own pixels: covered (α > 0.5) by marker m alone, by no other."""
    fps = {m: render(_rgba(vol, {m}), cam).alpha for m in range(1, 9)}
    out = {}
    for m, a in fps.items():
        others = np.max([fps[o] for o in fps if o != m], axis=0)
        own = (a > 0.5) & (others == 0)
        assert own.sum() >= 3, f"marker {m} has too few pixels of its own"
        out[m] = own
    return out


def _check(alpha: np.ndarray, own: dict[int, np.ndarray], kept: set[int], what: str) -> None:
    for m, px in own.items():
        if m in kept:
            frac = float(np.mean(alpha[px] > 0.1))
            assert frac >= 0.9, f"{what}: kept marker {m} covers {frac:.0%} of its pixels"
        else:
            assert float(alpha[px].max()) == 0.0, f"{what}: removed marker {m} still shows"


@pytest.mark.parametrize("case", sorted(CASES))
def test_clip_and_crop_in_patient_space_keep_the_known_markers(tmp_path, case):
    d = CASES[case]
    p = _marker_lps(d)
    sx, sz = _split(d, 0), _split(d, 2)
    left = {m + 1 for m in range(8) if p[m, 0] > sx}
    left_sup = {m + 1 for m in range(8) if p[m, 0] > sx and p[m, 2] > sz}
    assert 0 < len(left) < 8 and left_sup
    for fmt in _formats(d):
        _, vol = _load(tmp_path, fmt, d)
        frame = PatientFrame.of(vol)
        cam = _camera(vol)
        own = _own_pixels(vol, cam)
        rgba = _rgba(vol)
        # the patient's left half: x_LPS >= sx, i.e. x_RAS <= -sx
        lps = patient_options(frame, clip=[((sx, 0.0, 0.0), (1.0, 0.0, 0.0))])
        ras = patient_options(frame, clip=[((-sx, 0.0, 0.0), (-1.0, 0.0, 0.0))], space="RAS")
        _check(render(rgba, cam, options=lps).alpha, own, left, f"{case}/{fmt} clip left")
        _check(render(rgba, cam, options=ras).alpha, own, left, f"{case}/{fmt} RAS clip")
        assert lps == ras
        # the right half is the complement
        right = patient_options(frame, clip=[((sx, 0.0, 0.0), (-1.0, 0.0, 0.0))])
        _check(render(rgba, cam, options=right).alpha, own, set(range(1, 9)) - left, "right")
        # a crop box: left and superior of the splits, all y
        lo, hi = patient_bounds(frame)
        box = (sx, hi[0] + 5, lo[1] - 5, hi[1] + 5, sz, hi[2] + 5)
        crop = patient_options(frame, crop=box)
        _check(render(rgba, cam, options=crop).alpha, own, left_sup, f"{case}/{fmt} crop")
        ras_box = (-(hi[0] + 5), -sx, -(hi[1] + 5), -(lo[1] - 5), sz, hi[2] + 5)
        ras_crop = patient_options(frame, crop=ras_box, space="RAS")
        _check(render(rgba, cam, options=ras_crop).alpha, own, left_sup, f"{fmt} RAS crop")
        assert ras_crop == crop


def test_share_render_recovers_the_patient_space_clip(tmp_path):
    """render_share + recover (SR-MPVR and SR-MSSS) on an oblique MetaImage: the same
    markers as the plain render, and the recovered image within the scheme's bound."""
    from sharecast.schemes import default_params, recover, render_share, share_volume

    d = CASES["oblique"]
    p = _marker_lps(d)
    sx = _split(d, 0)
    left = {m + 1 for m in range(8) if p[m, 0] > sx}
    _, vol = _load(tmp_path, "metaimage", d)
    frame = PatientFrame.of(vol)
    cam = _camera(vol)
    own = _own_pixels(vol, cam)
    rgba = _rgba(vol)
    opts = patient_options(frame, clip=[((sx, 0.0, 0.0), (1.0, 0.0, 0.0))])
    plain = render(rgba, cam, options=opts)
    for scheme in ("mpvr", "msss"):
        shares = share_volume(rgba, default_params(scheme))
        imgs = [render_share(sv, cam, options=opts) for sv in shares]
        res = recover(imgs)
        _check(res.alpha, own, left, f"{scheme} recovered")
        covered = plain.alpha > 0.1
        diff = np.abs(res.rgb.astype(int) - plain.rgb.astype(int))[covered]
        assert diff.max() <= 1, scheme


def test_the_grid_plane_formula_on_random_points():
    """(P − p)·n ≥ 0 in patient space ⇔ a·idx + b ≥ 0 with a = Dᵀn ⊙ spacing,
    b = n·(origin − p), for a non-orthogonal D too (a gantry tilt)."""
    rng = np.random.default_rng(7)
    d = rotation(12.0, 30.0, -50.0) @ np.array([[1.0, 0, 0.2], [0, 1.0, 0], [0, 0, 1.0]])
    frame = PatientFrame((9, 10, 11), (0.8, 1.3, 2.0), (5.0, -3.0, 40.0), d)
    lo, hi = patient_bounds(frame)
    point, normal = (lo + hi) / 2 + rng.normal(size=3), rng.normal(size=3)
    opts = patient_options(frame, clip=[(tuple(point), tuple(normal))])
    ((a0, a1, a2, b),) = opts.index_planes(frame.spacing, frame.origin)
    idx = rng.uniform(-2, 12, size=(500, 3))
    pts = frame.index_to_patient(idx)
    want = (pts - point) @ normal
    got = idx @ np.array([a0, a1, a2]) + b
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    dn = frame.d / np.linalg.norm(frame.d, axis=0)
    np.testing.assert_allclose([a0, a1, a2], (dn.T @ normal) * frame.spacing, rtol=1e-12)
    np.testing.assert_allclose(b, normal @ (np.asarray(frame.origin) - point), rtol=1e-12)


def test_an_oblique_crop_uses_one_plane_per_face_it_cuts_and_six_in_all():
    d = rotation(15.0, -10.0, 20.0)
    frame = PatientFrame((29, 31, 33), SPACING, ORIGIN, d)
    lo, hi = patient_bounds(frame)
    mid = (lo + hi) / 2
    one = patient_options(
        frame, crop=(mid[0], hi[0] + 1, lo[1] - 1, hi[1] + 1, lo[2] - 1, hi[2] + 1)
    )
    assert len(one.clip) == 1 and one.crop is not None
    six = (mid[0] - 3, mid[0] + 3, mid[1] - 3, mid[1] + 3, mid[2] - 3, mid[2] + 3)
    assert len(patient_options(frame, crop=six).clip) == 6
    with pytest.raises(ValueError, match="6 clip planes in the volume's frame"):
        patient_options(frame, crop=six, clip=[((0, 0, 0), (1.0, 0, 0))])
    # axis-aligned D: the crop stays a grid-frame box, no plane used
    flat = PatientFrame((29, 31, 33), SPACING, ORIGIN, np.diag([-1.0, -1.0, 1.0]))
    lo2, hi2 = patient_bounds(flat)
    m2 = (lo2 + hi2) / 2
    box = (m2[0] - 3, m2[0] + 3, m2[1] - 3, m2[1] + 3, m2[2] - 3, m2[2] + 3)
    o = patient_options(flat, crop=box)
    assert o.clip == () and o.crop is not None


def test_crops_and_clips_that_keep_nothing_are_refused():
    frame = PatientFrame((29, 31, 33), SPACING, ORIGIN, rotation(15.0, -10.0, 20.0))
    lo, hi = patient_bounds(frame)
    with pytest.raises(ValueError, match="keep nothing"):
        patient_options(frame, crop=(hi[0] + 1, hi[0] + 9, lo[1], hi[1], lo[2], hi[2]))
    with pytest.raises(ValueError, match="keep nothing"):
        patient_options(frame, clip=[((hi[0] + 1, 0, 0), (1.0, 0, 0))])
    with pytest.raises(ValueError, match="keeps nothing"):
        index_crop_options(frame, (40, 50, 0, 5, 0, 5))
    # both half-spaces of one plane: only the plane itself (a slab of width 0) is kept
    c = (lo + hi) / 2
    both = patient_options(
        frame, clip=[(tuple(c), (1.0, 0, 0)), (tuple(c + [0.5, 0, 0]), (-1.0, 0, 0))]
    )
    assert kept_region(frame, both) is not None
    assert kept_region(frame, ViewOptions(clip=(ClipPlane(tuple(c), (1.0, 0, 0)),))) is not None


def test_index_crop_counts_the_files_own_index_x(tmp_path):
    """--view-crop-ijk: indices of the file, also when the renderer reversed index x (a
    reflection made right-handed): the same markers either way."""
    d = CASES["z-top-down"]
    _, vol = _load(tmp_path, "nrrd", d)
    assert vol.meta.get("index_x_reversed")
    nx = N[0]
    frame = PatientFrame.of(vol)
    opts = index_crop_options(frame, (0, nx // 2, 0, 100, 0, 100), x_reversed=True)
    cam = _camera(vol)
    own = _own_pixels(vol, cam)
    want = {m + 1 for m in range(8) if _centres()[m, 0] < nx // 2}  # the file's low i
    _check(render(_rgba(vol), cam, options=opts).alpha, own, want, "ijk")


# -- the command line ----------------------------------------------------------------


def _cli_alpha(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA"))[..., 3].astype(float) / 255.0


def test_cli_render_clip_in_ras_on_an_oblique_nifti(tmp_path, capsys):
    """`sharecast render FILE --clip ... --space RAS`: the patient's left half of an oblique
    NIfTI keeps exactly the left markers; `--view-crop` in LPS mm on a MetaImage the
    left-superior ones; both against renders of files holding those markers only."""
    from oriented_files import write_mha, write_nifti

    from sharecast.cli import main

    d = CASES["oblique"]
    p = _marker_lps(d)
    sx, sz = _split(d, 0), _split(d, 2)
    left = {m + 1 for m in range(8) if p[m, 0] > sx}
    left_sup = {m + 1 for m in range(8) if p[m, 0] > sx and p[m, 2] > sz}
    arr = _array()

    def only(keep):
        a = arr.copy()
        a[(a > 0) & ~np.isin(a // 100, list(keep))] = -1000
        return a

    common = ["--preset", "ct-bone", "--size", "48", "--fit", "volume", "--transparent"]
    common += ["--view", "anterior", "--azimuth", "25", "--elevation", "20"]
    common += ["--projection", "parallel", "--no-shading"]
    runs = {
        "nifti": (write_nifti, [f"--clip={-sx},0,0:-1,0,0", "--space", "RAS"], left),
        "metaimage": (write_mha, [f"--view-crop={sx}:1000,-1000:1000,{sz}:1000"], left_sup),
    }
    for fmt, (writer, flags, kept) in runs.items():
        dirs = {k: tmp_path / f"{fmt}-{k}" for k in ("all", "kept", "gone")}
        for k, folder in dirs.items():
            folder.mkdir()
            a = {"all": arr, "kept": only(kept), "gone": only(set(range(1, 9)) - kept)}[k]
            writer(folder, a, SPACING, ORIGIN, d)
        files = {k: next(f.iterdir()) for k, f in dirs.items()}
        out = {}
        for k, argv in (("cut", flags), ("kept", []), ("gone", [])):
            png = tmp_path / f"{fmt}-{k}.png"
            src = files["all" if k == "cut" else k]
            assert main(["render", str(src), *common, *argv, "-o", str(png)]) == 0, fmt
            out[k] = _cli_alpha(png)
        capsys.readouterr()
        kept_px = out["kept"] > 0.5
        gone_px = (out["gone"] > 0.5) & (out["kept"] == 0)
        assert kept_px.sum() > 10 and gone_px.sum() > 10
        assert np.mean(out["cut"][kept_px] > 0.1) >= 0.9, fmt
        assert out["cut"][gone_px].max() == 0.0, fmt


def test_cli_refuses_empty_crops_and_warns_on_blank_images(tmp_path, capsys):
    from oriented_files import write_mha

    from sharecast.cli import main

    d = CASES["oblique"]
    missing = tmp_path / "not-there.mha"
    # malformed or empty bounds: refused before the file is even read
    assert main(["render", str(missing), "--view-crop", "5:1,0:1,0:1", "-o", "x.png"]) == 2
    err = capsys.readouterr().err
    assert "x0 <= x1" in err and "not-there" not in err
    path = write_mha(tmp_path, _array(), SPACING, ORIGIN, d)
    lo, hi = patient_bounds(PatientFrame((N[2], N[1], N[0]), SPACING, ORIGIN, d))
    far = f"{hi[0] + 10}:{hi[0] + 20},-1000:1000,-1000:1000"
    png = tmp_path / "o.png"
    assert main(["render", str(path), "--size", "24", f"--view-crop={far}", "-o", str(png)]) == 2
    assert "keep nothing" in capsys.readouterr().err and not png.exists()
    # inside the volume but between the markers: rendered, with a warning
    c = (lo + hi) / 2
    mid = f"{c[0] - 1}:{c[0] + 1},{c[1] - 1}:{c[1] + 1},{c[2] - 1}:{c[2] + 1}"
    assert main(["render", str(path), "--size", "24", f"--view-crop={mid}", "-o", str(png)]) == 0
    assert "warning: the image is blank" in capsys.readouterr().err


def test_info_prints_the_patient_bounds(tmp_path, capsys):
    from oriented_files import write_nifti

    from sharecast.cli import main

    d = CASES["oblique"]
    path = write_nifti(tmp_path, _array(), SPACING, ORIGIN, d)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    corners = np.array([[(N[a] - 1) * ((c >> a) & 1) for a in range(3)] for c in range(8)])
    pts = np.asarray(ORIGIN) + (corners * np.asarray(SPACING)) @ d.T
    line = next(ln for ln in out.splitlines() if ln.startswith("bounds LPS"))
    for a, name in enumerate("xyz"):
        assert f"{name} {pts[:, a].min():.4g}"[:6] in line
    ras = next(ln for ln in out.splitlines() if ln.startswith("bounds RAS"))
    assert f"x {-pts[:, 0].max():.4g}"[:6] in ras


def test_render_share_cli_uses_the_published_direction(tmp_path, capsys):
    """`share` then `render-share --clip` + `recover`: the datacenter's grid-frame options
    come from the public direction in params.json, and the left markers are kept."""
    from oriented_files import write_mha

    from sharecast.cli import main

    d = CASES["oblique"]
    p = _marker_lps(d)
    sx = _split(d, 0)
    left = {m + 1 for m in range(8) if p[m, 0] > sx}
    src = write_mha(tmp_path, _array(), SPACING, ORIGIN, d)
    shares = tmp_path / "shares"
    cls = ["--preset", "ct-bone", "--no-shading"]
    assert main(["share", str(src), *cls, "--scheme", "msss", "-o", str(shares)]) == 0
    view = ["--size", "40", "--fit", "volume", "--view", "anterior", "--azimuth", "25"]
    view += ["--elevation", "20", "--projection", "parallel", "--no-jitter"]
    imgs = []
    for x in (1, 2, 3):
        out = tmp_path / f"im{x}"
        clip = [f"--clip={sx},0,0:1,0,0"]
        assert main(["render-share", str(shares / f"share_{x}"), *view, *clip, "-o", str(out)]) == 0
        imgs.append(next(tmp_path.glob(f"im{x}*")))
    png = tmp_path / "rec.png"
    assert main(["recover", *map(str, imgs), "--transparent", "-o", str(png)]) == 0
    rec = _cli_alpha(png)
    # the plain render of the same volume and view, with the same patient clip
    ref = tmp_path / "ref.png"
    argv = ["render", str(src), *cls, *view, f"--clip={sx},0,0:1,0,0", "--transparent"]
    assert main([*argv, "-o", str(ref)]) == 0
    np.testing.assert_allclose(rec, _cli_alpha(ref), atol=1.5 / 255)
    capsys.readouterr()
    vol = right_handed(load_volume(src))
    _check(rec, _own_pixels(vol, _camera(vol, 40)), left, "render-share + recover")


# -- the manifest and the viewer ------------------------------------------------------


def test_the_signed_manifest_carries_the_direction_and_old_ones_still_verify(tmp_path):
    from sharecast.net import Manifest, PrivateKey
    from sharecast.net.manifest import DatacenterEntry
    from sharecast.schemes import default_params

    key = PrivateKey.generate("owner")
    dcs = tuple(
        DatacenterEntry(f"http://127.0.0.1:{9000 + i}", i + 1, f"dc{i + 1}") for i in range(5)
    )
    d = rotation(15.0, -10.0, 20.0)
    kw = dict(sharing_nonce="ab" * 16)
    plain = Manifest("0" * 32, default_params("mpvr"), dcs, (9, 10, 11), **kw)
    assert "direction" not in plain.body()["geometry"]  # an old manifest's body, unchanged
    m = Manifest("0" * 32, default_params("mpvr"), dcs, (9, 10, 11), direction=d.tolist(), **kw)
    back = Manifest.load(m.sign(key).save(tmp_path / "m.json"))
    assert back.verify(key.public) is back
    np.testing.assert_allclose(back.direction, d)
    p2 = Manifest.load(plain.sign(key).save(tmp_path / "p.json"))
    assert p2.direction is None and p2.verify(key.public) is p2
    with pytest.raises(Exception, match="direction"):
        Manifest("0" * 32, default_params("mpvr"), dcs, (9, 10, 11), direction=[[1, 0, 0]] * 3)


def test_viewer_controls_are_patient_space_and_survive_other_changes():
    """The page's crop and clip are patient LPS mm: on an oblique volume they equal
    patient_options; an opacity change afterwards keeps them (the crop's planes too)."""
    from sharecast.viewer.session import patient_controls

    d = rotation(15.0, -10.0, 20.0)
    frame = PatientFrame((29, 31, 33), SPACING, ORIGIN, d)
    lo, hi = patient_bounds(frame)
    c = (lo + hi) / 2
    crop = [float(c[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2])]
    o1, ctl = patient_controls({"crop": crop}, ViewOptions(), frame, {})
    assert o1 == patient_options(frame, crop=crop) and len(o1.clip) == 1
    msg = {"clip": {"axis": "z", "pos": float(c[2]), "flip": True}}
    o2, ctl = patient_controls(msg, o1, frame, ctl)
    want = patient_options(frame, crop=crop, clip=[((0, 0, float(c[2])), (0, 0, -1.0))])
    assert o2 == want and len(o2.clip) == 2
    o3, ctl = patient_controls({"opacity_scale": 0.5}, o2, frame, ctl)
    assert o3 == want.with_(opacity_scale=0.5)
    o4, ctl = patient_controls({"crop": None, "clip": None}, o3, frame, ctl)
    assert o4 == ViewOptions(opacity_scale=0.5)
    with pytest.raises(ValueError, match="keep nothing"):
        patient_controls({"crop": [hi[0] + 1, hi[0] + 2, *crop[2:]]}, o4, frame, ctl)


def test_cli_voxel_box_and_patient_clip_together(tmp_path, capsys):
    """--view-crop-ijk with --clip: both apply; together keeping nothing is refused."""
    from oriented_files import write_nrrd

    from sharecast.cli import main

    d = CASES["identity"]
    path = write_nrrd(tmp_path, _array(), SPACING, ORIGIN, d)
    png = tmp_path / "o.png"
    base = ["render", str(path), "--size", "24", "-o", str(png)]
    nx = N[0]
    x_mid = ORIGIN[0] + SPACING[0] * (nx - 1) / 2
    ok = [f"--view-crop-ijk=0:{nx // 2 - 1},0:100,0:100", f"--clip={x_mid - 5},0,0:1,0,0"]
    assert main([*base, *ok]) == 0
    bad = [f"--view-crop-ijk=0:{nx // 2 - 1},0:100,0:100", f"--clip={x_mid + 2},0,0:1,0,0"]
    assert main([*base, *bad]) == 2
    assert "keeps nothing" in capsys.readouterr().err
    both = ["--view-crop-ijk=0:3,0:3,0:3", "--view-crop=0:1,0:1,0:1"]
    assert main([*base, *both]) == 2
    assert "give one" in capsys.readouterr().err
