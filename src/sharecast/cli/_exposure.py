"""``sharecast exposure``: what one datacenter (and two SR-RSS datacenters) learn of a volume.

The figures SECURITY.md quotes, measured on the volume and options given (the same
classification and ``--crop``/``--mask`` as ``share``), with
:func:`sharecast.eval.security.measure_security` on fresh shares from the CSPRNG:

* SR-MPVR: the χ² p-value of one share against uniform on [0, q), and the mutual
  information of one share with each colour channel beside its permutation baseline;
* SR-MSSS: the information one share gives about a channel (share bins × share mod x: the
  residue C mod x is exact), estimated and exact;
* SR-RSS: the exact bits of the whole colour one share gives, and the two-datacenter
  attack ((3, 4, 5) → (3, 3, 5)): colours guessed exactly, blind and with the palette;
* the opacity every share carries (identical in all schemes).

``--picture FILE.png`` writes what one datacenter can reconstruct from its share alone:
the opacity of its share volume (share 1 of SR-MPVR; every scheme copies the same opacity),
shaded from its own gradient and rendered with the view options, beside the owner's plain
render.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from ._common import (
    Command,
    add_view_args,
    add_volume_args,
    camera_from_args,
    load_from_args,
)
from ._volume_cmds import add_classify_args, classify_from_args
from ._withhold import add_withhold_args, withhold_from_args

if TYPE_CHECKING:
    import numpy as np

    from ..classify import RGBAVolume
    from ..render import Camera


def _at_least(lo: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo}, got {v}")
        return v

    return parse


def _configure(p: argparse.ArgumentParser) -> None:
    add_volume_args(p)
    add_classify_args(p)
    add_withhold_args(p)
    add_view_args(p)
    g = p.add_argument_group("measurement")
    g.add_argument(
        "--max-voxels",
        type=_at_least(16),
        default=200_000,
        help="visible voxels drawn at random for the leakage estimates (default 200000)",
    )
    g.add_argument(
        "--permutations",
        type=_at_least(2),
        default=8,
        help="permutations of the MI baseline (default 8)",
    )
    p.add_argument(
        "--picture",
        type=Path,
        default=None,
        help="write what one datacenter reconstructs from its share alone (PNG)",
    )
    p.set_defaults(func=cmd_exposure)


COMMANDS = (
    Command(
        "exposure",
        "measure what one datacenter (and two SR-RSS datacenters) learn of a volume",
        _configure,
    ),
)


def datacenter_view(alpha: np.ndarray, spacing: object, origin: object, cam: Camera) -> np.ndarray:
    """What a datacenter renders from the opacity of its share volume alone: the opacity as
    a grey surface, Phong-shaded from its own gradient (classify with a grey transfer
    function whose opacity is the identity), over black; RGB uint8 (H, W, 3)."""
    from ..classify import TransferFunction, classify
    from ..render import over_background, render
    from ..volume import Volume

    grey = TransferFunction(
        color=((0.0, 0.85, 0.85, 0.8), (1.0, 0.85, 0.85, 0.8)),
        opacity=((0.0, 0.0), (1.0, 1.0)),
        name="datacenter: its share's opacity",
    )
    vol = Volume(alpha.astype("float32"), spacing, origin)  # type: ignore[arg-type]
    seen = classify(vol, grey)
    img = render(seen, cam)
    out: np.ndarray = over_background(img.rgb, img.alpha, "black")
    return out


def share_image_correlation(rgba: RGBAVolume, cam: Camera) -> dict[str, float]:
    """Per scheme, the largest |Pearson correlation| between one share image's values (any
    channel; share 1 of the default parameters) and the plain image's colour (any channel)
    over the pixels the volume covers: ≈ 0 when a share image looks like noise, large when
    it shows the picture (the lesion, the shape)."""
    import numpy as np

    from ..render import render
    from ..schemes import default_params, render_share, schemes, share_volume

    plain = render(rgba, cam)
    cov = plain.alpha > 0
    out: dict[str, float] = {}
    for sch in schemes():
        if not sch.pre_classified:  # xray shares attenuation, not these colours
            continue
        p = default_params(sch.name)
        im = render_share(share_volume(rgba, p)[0], cam, with_opacity=False)
        vals = np.asarray(im.values, dtype=np.float64)
        best = 0.0
        for a in range(vals.shape[-1]):
            for b in range(3):
                u, v = vals[..., a][cov], plain.rgb[..., b][cov].astype(np.float64)
                if u.std() > 0 and v.std() > 0:
                    best = max(best, abs(float(np.corrcoef(u, v)[0, 1])))
        out[sch.name] = best
    return out


def cmd_exposure(args: argparse.Namespace) -> int:
    import numpy as np

    from ..eval.security import measure_security
    from ..render import Geometry, over_background, render, save_png
    from ..schemes import default_params, share_volume

    t0 = time.perf_counter()
    vol = load_from_args(args)
    rgba = withhold_from_args(args, vol, classify_from_args(args, vol, quiet=True))
    m = measure_security(
        rgba,
        max_voxels=args.max_voxels,
        permutations=args.permutations,
        t_table=False,
        attack_pairs=((1, 2), (4, 5)),
    )
    num = m.numbers
    print(
        f"volume: {'x'.join(map(str, rgba.dims))}, {num.visible_fraction:.1%} of voxels visible "
        f"(opacity > 0); leakage measured on {num.measured_voxels} visible voxels, "
        f"{num.bins} share bins, {num.permutations} permutations"
    )
    print("SR-MPVR (3, 5), one share:")
    for x, u in num.uniformity.items():
        print(f"  share {x}: chi-square against uniform on [0, q): p = {u.p:.3g}")
    for x, rows in num.leakage["mpvr"].items():
        for r in rows:
            print(
                f"  share {x} {r.channel}: MI {r.mi_bits:.4f} bit, permutation baseline "
                f"{r.baseline_bits:.4f} ± {r.baseline_std:.4f} (z = {r.z:+.1f})"
            )
    print("SR-MSSS (3, 5), one share (bins x residue mod x):")
    for x, rows in num.leakage["msss"].items():
        for r in rows:
            est = r.mi_bits if r.mi_residue_bits is None else r.mi_residue_bits
            print(
                f"  share {x} {r.channel}: {est:.2f} bit estimated, {r.exact_bits:.2f} exact, "
                f"of {r.secret_entropy_bits:.2f}; best guess {r.guess_success:.1%} "
                f"(prior {r.prior_success:.1%})"
            )
    print("SR-RSS (3, 4, 5):")
    for x, bits in num.rss_whole_colour_exact_bits.items():
        print(f"  one share {x}: {bits:.2f} bit of the whole colour (exact)")
    for (xi, xj), a in num.rss_attack.items():
        print(
            f"  shares {xi} + {xj}: colours exact {a.blind.exact:.1%} blind, "
            f"{a.coherent.exact:.1%} with equal-E coherence, {a.palette.exact:.1%} with the "
            "palette known"
        )
    sv = share_volume(rgba, default_params("mpvr"))[0]
    geom = Geometry(sv.shape, sv.spacing, sv.origin)
    cam = camera_from_args(args, geom, direction=vol.direction, alpha=sv.alpha)
    corr = share_image_correlation(rgba, cam)
    print(
        f"one share image ({cam.width}x{cam.height}) against the plain image, largest "
        "|correlation| of any channels: " + ", ".join(f"{name} {c:.3f}" for name, c in corr.items())
    )
    op = num.opacity
    print(
        f"every scheme, every share: the opacity — {op.nonzero_fraction:.1%} of voxels > 0, "
        f"{op.opaque_fraction:.1%} >= 0.5 (the anatomy, the body surface, the face)"
    )
    if args.picture is not None:
        seen = datacenter_view(sv.alpha, sv.spacing, sv.origin, cam)
        img = render(rgba, cam)
        plain = over_background(img.rgb, img.alpha, "black")
        gap = np.zeros((plain.shape[0], 8, 3), dtype=np.uint8)
        save_png(str(args.picture), np.concatenate([plain, gap, seen], axis=1))
        print(
            f"picture: owner's plain render | what datacenter {sv.x} renders from its share "
            f"alone -> {args.picture}"
        )
    print(f"measured in {time.perf_counter() - t0:.0f} s")
    return 0
