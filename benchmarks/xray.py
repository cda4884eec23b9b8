"""The ``xray`` scheme (fully hidden ray sums) against the plain float ray sum and the paper
schemes' share renders, on the CT head (256×256×113, spacing 1, 1, 2 mm) at 512².

One run of :func:`_harness.compare` (candidates called in turn, round after round;
medians, p10/p90, ratio to the first entry):

* ``plain float ray sum`` — :func:`sharecast.render.shares.ray_sum` of the float32 μ volume
  (the same loop with the float arithmetic, every sample, no skipping);
* ``X-ray render_share`` — one share volume's fixed-point ray sum mod q (target ≤ 1.5×);
* the SR-MPVR / SR-MSSS / SR-RSS ``render_share`` of the same view (``ct-bone`` preset,
  their own skipping and termination), and the plain composite ``render``.

Also: bits per pixel from the encoded bytes (k share images, no opacity) against k·b,
and the recovered ray sum's largest error against the float reference beside the bound.
"""

from __future__ import annotations

import sys
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import common_parser, compare, dump_json, print_table  # noqa: E402

from sharecast.classify import classify  # noqa: E402
from sharecast.eval.datasets import DATASETS  # noqa: E402
from sharecast.render import Geometry, PreparedOpacity, orbit, render  # noqa: E402
from sharecast.render.shares import ray_sum  # noqa: E402
from sharecast.schemes import files as share_files  # noqa: E402
from sharecast.schemes import get_scheme, render_share  # noqa: E402
from sharecast.schemes.xray import attenuation, view_bound  # noqa: E402
from sharecast.volume import load_volume, shepp_logan_phantom  # noqa: E402

TARGET = 1.5


def main(argv: list[str] | None = None) -> int:
    ap = common_parser(__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--no-paper-schemes", action="store_true")
    args = ap.parse_args(argv)
    runs = args.runs or (2 if args.quick else 7)
    spec = DATASETS["cthead"]
    path = args.data / spec.file
    if args.quick or not path.exists():
        vol = shepp_logan_phantom(64)
        size = 128
    else:
        vol = load_volume(path, spacing=spec.spacing)
        size = args.size
    xr = get_scheme("xray")
    p = xr.params()
    mv = attenuation(vol, d=p.d, mu_max=p.mu_max, mapping="linear")
    geom = Geometry(mv.shape, mv.spacing, mv.origin)
    cam = orbit(geom.shape, geom.spacing, geom.origin, azimuth=spec.azimuth,
                elevation=spec.elevation, width=size, height=size)  # fmt: skip
    mu32 = np.ascontiguousarray(mv.mu[..., None], dtype=np.float32)
    shares = xr.share_volume(mv, p)
    cands = {
        "plain float ray sum": partial(ray_sum, mu32, geom, cam),
        "X-ray render_share": partial(render_share, shares[0], cam),
    }
    if not args.no_paper_schemes:
        rgba = classify(vol, "ct-bone")
        prep = PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
        cands["plain composite render"] = partial(render, rgba, cam, prepared=prep)
        for name in ("mpvr", "msss", "rss"):
            s = get_scheme(name)
            sv = s.share_volume(rgba, s.params())[0]
            cands[f"{s.display_name} render_share"] = partial(render_share, sv, cam, prepared=prep)
    cmp = compare(cands, runs=runs, warmup=args.warmup)
    print_table(cmp, f"X-ray vs plain ray sum and the paper schemes, {size}x{size}, CT head")
    r = cmp["X-ray render_share"].ratio
    print(f"  X-ray render_share: {r:.3f}x the plain float ray sum (target ≤ {TARGET}): "
          f"{'met' if r <= TARGET else 'MISSED'}")  # fmt: skip
    images = [render_share(sv, cam) for sv in shares]
    res = xr.recover(images)
    ref = ray_sum(mv.mu[..., None], geom, cam)[..., 0]
    err = float(np.abs(res.ray_sum - ref).max())
    bound = view_bound(p, geom)
    nbytes = sum(len(share_files.encode_image(im)) for im in images[: p.k])
    bpp = nbytes * 8 / (size * size)
    print(f"  max |recovered − float| = {err:.3g} (bound {bound:.3g}); verified: {res.verified}")
    print(f"  bits per pixel received: {bpp:.2f} (k·b = {p.bits_per_pixel}, headers included)")
    if args.json:
        dump_json(args.json, {
            "ratio": r, "target": TARGET, "max_error": err, "bound": bound, "bpp": bpp,
            "kb": p.bits_per_pixel,
            "medians_s": {k: cmp[k].median for k in cmp.names},
        })  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
