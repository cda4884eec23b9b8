"""Patient-space clip on the project's own MR head (issue 25, point 1): before and after.

``headmrvolume`` (48×62×42, 4 mm, ``../shared/data``) has no orientation of its own, so it
is written as a NIfTI with a known direction (``tests/oriented_files.py``): stacked
top-down (a reflection), RAS storage, and an oblique 15/−10/20° rotation. A clip keeping
the patient's left half (LPS ``x ≥`` the centre of the patient bounds) is rendered in the
anterior view, where the patient's left is on the image's right; the table counts covered
pixels in each image half, for the patient-space conversion
(:func:`sharecast.render.patient.patient_options`) and for the old reading of the same
numbers as grid-frame coordinates. Run: ``.venv/bin/python benchmarks/patient_clip.py``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from oriented_files import rotation, write_nifti  # noqa: E402

from sharecast.classify import classify  # noqa: E402
from sharecast.render import ClipPlane, ViewOptions, render  # noqa: E402
from sharecast.render.patient import PatientFrame, patient_bounds, patient_options  # noqa: E402
from sharecast.render.views import named_view  # noqa: E402
from sharecast.volume import load_volume  # noqa: E402
from sharecast.volume.orientation import right_handed  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "headmrvolume" / "headmrvolume_48x62x42_uint8.raw"
CASES = {
    "z-top-down": np.diag([1.0, 1.0, -1.0]),
    "RAS-storage": np.diag([-1.0, -1.0, 1.0]),
    "oblique": rotation(15.0, -10.0, 20.0),
}


def main() -> None:
    raw = np.fromfile(DATA, np.uint8).reshape(42, 62, 48)
    size = 128
    print(f"{'direction':<12} {'reading':<15} image-left  image-right  (unclipped)")
    with tempfile.TemporaryDirectory() as tmp:
        for name, d in CASES.items():
            folder = Path(tmp) / name
            folder.mkdir()
            vol = right_handed(
                load_volume(write_nifti(folder, raw, (4.0, 4, 4), (-90.0, -120, -80), d))
            )
            rgba = classify(vol, "mr-default")
            frame = PatientFrame.of(vol)
            lo, hi = patient_bounds(frame)
            cx = float((lo[0] + hi[0]) / 2)
            cam = named_view(vol.shape, vol.spacing, vol.origin, vol.direction, view="anterior",
                             width=size, height=size, projection="parallel")  # fmt: skip
            full = render(rgba, cam).alpha > 0
            for label, opts in (
                ("patient", patient_options(frame, clip=[((cx, 0, 0), (1.0, 0, 0))])),
                ("old grid-frame", ViewOptions(clip=(ClipPlane((cx, 0, 0), (1.0, 0, 0)),))),
            ):
                a = render(rgba, cam, options=opts).alpha > 0
                print(
                    f"{name:<12} {label:<15} {int(a[:, : size // 2].sum()):>10} "
                    f"{int(a[:, size // 2 :].sum()):>12}  "
                    f"({int(full[:, : size // 2].sum())}/{int(full[:, size // 2 :].sum())})"
                )


if __name__ == "__main__":
    main()
