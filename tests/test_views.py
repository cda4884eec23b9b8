"""Named patient views, fit-to-bounds framing and orientation letters.

Known answers: a volume whose file states a known orientation (flipped axes, a reflected
stack, oblique) holds a bright marker at the patient's left, superior and anterior side of
its centre; rendered from each named view, the marker must show on the side of the image
that 3D Slicer's convention puts it (the anterior view faces the patient: patient left on
the image's right, head up).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from oriented_files import WRITERS, rotation

from sharecast.classify import TransferFunction, classify
from sharecast.render import render
from sharecast.render.views import (
    NAMED_VIEWS,
    corners,
    fit_camera,
    named_view,
    opaque_bounds,
    orientation_labels,
    view_direction,
)
from sharecast.volume import load_volume
from sharecast.volume.orientation import right_handed

NX, NY, NZ = 22, 18, 14
SPACING = (1.0, 1.2, 1.5)
ORIGIN = (10.0, -20.0, 30.0)

#: where the marker (at patient L, S, A of the centre) must appear: (column side, row side)
#: with +1 = right / top, -1 = left / bottom, 0 = near the centre.
EXPECTED = {
    "anterior": (+1, +1),  # right = L, up = S
    "posterior": (-1, +1),  # right = R
    "left": (-1, +1),  # eye at L, right = P: A on the left
    "right": (+1, +1),  # eye at R, right = A
    "superior": (-1, +1),  # up = A, right = R: L on the left, A on top
    "inferior": (-1, -1),  # up = P, right = R: A at the bottom
}
ORIENTATIONS = {
    "RAS-storage": np.diag([-1.0, -1.0, 1.0]),
    "z-top-down": np.diag([1.0, 1.0, -1.0]),
    "oblique": rotation(70.0, -30.0, 130.0),
}
TF = TransferFunction(
    color=((0, 0.1, 0.1, 0.8), (60, 0.1, 0.1, 0.8), (150, 1.0, 1.0, 1.0), (250, 1.0, 1.0, 1.0)),
    opacity=((0, 0.0), (40, 0.0), (50, 0.03), (150, 0.03), (200, 1.0), (250, 1.0)),
    units="data",
    name="marker-test",
)


def _marked_array(d: np.ndarray) -> np.ndarray:
    """A faint body box with a bright 3x3x3 marker at centre + 4 mm L, S and A (LPS: +x, +z,
    -y) in the patient frame of ``D``."""
    arr = np.zeros((NZ, NY, NX), np.int16)
    arr[2:-2, 2:-2, 2:-2] = 50
    centre_idx = (np.array([NX, NY, NZ]) - 1) / 2.0
    p_rel = np.array([4.0, -4.0, 4.0])  # L, A, S
    idx = centre_idx + (d.T @ p_rel) / np.asarray(SPACING)
    i, j, k = (int(round(v)) for v in idx)
    arr[k - 1 : k + 2, j - 1 : j + 2, i - 1 : i + 2] = 250
    return arr


def _marker_side(rgb: np.ndarray) -> tuple[float, float]:
    """Centroid of the marker (white: red channel high) in image coordinates, x to the
    right and y up, both in [-1, 1]."""
    red = rgb[..., 0].astype(float)
    ys, xs = np.nonzero(red > 0.5 * red.max())
    assert xs.size, "marker not visible"
    h, w = red.shape
    return (2 * (xs.mean() + 0.5) / w - 1, 1 - 2 * (ys.mean() + 0.5) / h)


def _check(side: tuple[float, float], want: tuple[int, int], what: str) -> None:
    for got, exp, axis in zip(side, want, ("column", "row"), strict=True):
        if exp == 0:
            assert abs(got) < 0.15, f"{what}: marker {axis} {got:+.2f}, expected centre"
        else:
            assert got * exp > 0.1, f"{what}: marker {axis} at {got:+.2f}, expected {exp:+d}"


def test_view_table_and_letters():
    for view in NAMED_VIEWS:
        toward, up = view_direction(view)
        assert np.dot(toward, up) == pytest.approx(0.0)
    cam = named_view((NZ, NY, NX), SPACING, ORIGIN, np.eye(3), view="anterior")
    f, r, u = cam.basis()
    np.testing.assert_allclose(f, (0, 1, 0), atol=1e-12)  # looking posterior
    np.testing.assert_allclose(r, (1, 0, 0), atol=1e-12)  # image right = patient left
    np.testing.assert_allclose(u, (0, 0, 1), atol=1e-12)  # head up
    assert orientation_labels(cam, np.eye(3)) == {
        "right": "L",
        "left": "R",
        "top": "S",
        "bottom": "I",
    }
    # the same patient view of a RAS-stored volume: the camera differs, the letters do not
    ras = np.diag([-1.0, -1.0, 1.0])
    cam_ras = named_view((NZ, NY, NX), SPACING, ORIGIN, ras, view="anterior")
    assert orientation_labels(cam_ras, ras) == orientation_labels(cam, np.eye(3))
    sup = named_view((NZ, NY, NX), SPACING, ORIGIN, np.eye(3), view="superior")
    assert orientation_labels(sup, np.eye(3)) == {
        "right": "R",
        "left": "L",
        "top": "A",
        "bottom": "P",
    }
    # no orientation: the volume's axes are named, no patient side is claimed
    assert orientation_labels(sup, None) == {
        "right": "-x",
        "left": "+x",
        "top": "-y",
        "bottom": "+y",
    }


def test_azimuth_and_elevation_are_relative_to_the_view():
    toward, up = view_direction("anterior", azimuth=90.0)
    np.testing.assert_allclose(toward, (1, 0, 0), atol=1e-12)  # eye on the patient's left
    np.testing.assert_allclose(up, (0, 0, 1), atol=1e-12)
    toward, up = view_direction("anterior", elevation=90.0)
    np.testing.assert_allclose(toward, (0, 0, 1), atol=1e-12)  # from above
    np.testing.assert_allclose(up, (0, 1, 0), atol=1e-12)  # continuous over the pole
    toward, _ = view_direction("left", azimuth=-90.0)
    np.testing.assert_allclose(toward, view_direction("anterior")[0], atol=1e-12)
    with pytest.raises(ValueError, match="unknown view"):
        view_direction("frontal")


def _project(cam, pts: np.ndarray) -> np.ndarray:
    """Normalised image coordinates (u / aspect, v) of points, as camera.py defines them."""
    f, r, u = cam.basis()
    q = pts - np.asarray(cam.eye)
    aspect = cam.width / cam.height
    if cam.projection == "perspective":
        t = math.tan(math.radians(cam.fov_y) / 2)
        depth = q @ f
        return np.stack([(q @ r) / depth / t / aspect, (q @ u) / depth / t], axis=1)
    s = cam.parallel_scale
    return np.stack([(q @ r) / s / aspect, (q @ u) / s], axis=1)


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
@pytest.mark.parametrize("size", [(64, 64), (120, 50), (40, 90)])
def test_fit_fills_ninety_percent_of_the_tighter_side(projection, size):
    pts = corners((3, 2, 1), (15, 11, 9), SPACING, ORIGIN)
    for view in NAMED_VIEWS:
        toward, up = view_direction(view, azimuth=20, elevation=-35)
        cam = fit_camera(pts, toward, up, width=size[0], height=size[1], projection=projection)
        ndc = np.abs(_project(cam, pts))
        assert ndc.max() == pytest.approx(0.9, abs=1e-9), view
        zoomed = fit_camera(
            pts, toward, up, width=size[0], height=size[1], projection=projection, zoom=0.5
        )
        assert np.abs(_project(zoomed, pts)).max() < 0.5


def test_opaque_bounds():
    a = np.zeros((5, 6, 7), np.float32)
    assert opaque_bounds(a) is None
    a[1, 2, 3] = 0.5
    a[3, 4, 5] = 0.1
    assert opaque_bounds(a) == ((3, 2, 1), (5, 4, 3))


def test_reflection_is_refused_until_made_right_handed():
    with pytest.raises(ValueError, match="right-handed"):
        named_view((NZ, NY, NX), SPACING, ORIGIN, np.diag([1.0, 1.0, -1.0]))


# a DICOM stack is right-handed by construction (n = r x c): no reflected case for it
CASES = [
    (fmt, orient)
    for fmt in ("nifti", "nrrd", "metaimage", "vti", "dicom")
    for orient in sorted(ORIENTATIONS)
    if fmt != "dicom" or np.linalg.det(ORIENTATIONS[orient]) > 0
]


@pytest.mark.parametrize("fmt,orient", CASES)
def test_marker_shows_where_the_patient_side_is(tmp_path, fmt, orient):
    d = ORIENTATIONS[orient]
    arr = _marked_array(d)
    vol = right_handed(load_volume(WRITERS[fmt](tmp_path, arr, SPACING, ORIGIN, d)))
    rgba = classify(vol, TF, shading=False)
    bounds = opaque_bounds(rgba.alpha)
    for view, want in EXPECTED.items():
        cam = named_view(
            rgba.shape,
            vol.spacing,
            vol.origin,
            vol.direction,
            view=view,
            bounds=bounds,
            width=64,
            height=64,
        )
        _check(_marker_side(render(rgba, cam).rgb), want, f"{fmt} {orient} {view}")
