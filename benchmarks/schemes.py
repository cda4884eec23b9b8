"""The three secure schemes end to end: share creation, share rendering, recovery, wire size.

Everything is measured in one run with :func:`_harness.compare` (candidates called in turn,
round after round; medians, p10/p90, ratio to the first entry of each table):

* **creation** — ``share_volume`` of the 256³ volume per scheme, beside the CSPRNG draws
  alone (the random coefficients each scheme needs, drawn in the same 2^21-value blocks);
* **rendering** — ``render_share`` of one share volume per scheme against the plain
  ``render`` on the same 512² view, same τ and the same :class:`PreparedOpacity`
  (targets: SR-MPVR ≤ 1.5×, SR-MSSS ≤ 1.1×, SR-RSS ≤ 0.6×); a 1-channel plain render is
  added as a probe: with t(C) ≈ t_0 + C·t_ch, the plain 3- and 1-channel times give the
  cost of one colour channel and of the traversal + opacity alone;
* **recovery** of the 512² image from the first k share images (``verify=False``) and from
  all n with full verification, beside the paper's 132 / 29 / 34 ms (Core 2 Quad; target
  ≤ 5 ms each); then each scheme's recovery taken apart into its steps (the same calls and
  numpy expressions as ``sharecast.schemes.<scheme>.recover``, timed separately, with the
  whole call as the anchor, so a ratio is that step's share of the whole);
* **bits per pixel** the client receives, from the encoded bytes
  (``sharecast.schemes.files.encode_image``: k share images, the opacity in one of them),
  against the paper's 3bk + 8 (SR-MPVR, SR-MSSS) and 4b + 8 (SR-RSS, k = 4), with the
  paper's b (42, 32, 20 = ⌈log2(65536·10)⌉ for g = 1) and with this build's b;
* **peak memory** (:func:`_harness.peak_rss_child`, one fresh process per measurement) of
  share creation per scheme and of rendering a 256³ SR-MPVR share volume, in memory and
  from its wire bytes (decode + render; target: peak ≤ 2× the share volume's own size).
  The first numba call in a process loads the compiled kernels; that fixed cost is measured
  the same way on a 16³ share volume and reported beside;
* **SR-MSSS precision** — float32 against float64 share images (same shares, same view):
  how many recovered pixels differ from the plain render, for every k-subset, the
  verification verdict from all n, and the wire bytes of each;
* **accuracy** — every recovered image against the plain one (a benchmark of wrong results
  would be worthless).

Data: bonsai 256³ (``--dataset bonsai``, default), the CT head 256×256×113, or the HU
Shepp–Logan phantom (256³, also the fallback when the data file is missing), classified
with the ``ct-bone`` preset. ``--quick``: a 64³ phantom, 128² image, two rounds.
"""

from __future__ import annotations

import itertools
import os
import sys
import time
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import common_parser, compare, dump_json, peak_rss_child, print_table  # noqa: E402

from sharecast.classify import classify  # noqa: E402
from sharecast.eval import paper  # noqa: E402
from sharecast.field import mpvr_max_scaled_colour, uniform_int_range, uniform_mod_q  # noqa: E402
from sharecast.render import Geometry, PreparedOpacity, composite, orbit, render  # noqa: E402
from sharecast.schemes import (  # noqa: E402
    NAMES,
    SCHEMES,
    default_params,
    recover,
    render_share,
    share_volume,
)
from sharecast.schemes._common import check_images, opacity_consensus  # noqa: E402
from sharecast.schemes.files import decode_volume, encode_image, encode_volume  # noqa: E402
from sharecast.schemes.msss import share_precision  # noqa: E402
from sharecast.sharing import (  # noqa: E402
    integer_reconstruct,
    ramp_reconstruct,
    real_consistency_check,
    shamir_reconstruct,
    shamir_robust_decode,
)
from sharecast.volume import load_volume, shepp_logan_phantom  # noqa: E402

RENDER_TARGET = {"mpvr": 1.5, "msss": 1.1, "rss": 0.6}  # share render / plain render
RECOVER_TARGET_MS = 5.0
PAPER_RECOVER_MS = paper.RECOVER_MS  # paper 7.2.1, Core 2 Quad
PAPER_B = paper.B  # paper 7.2.2: the bits of one share value
MEMORY_TARGET = 2.0  # peak of rendering a share volume / the share volume's size
DRAW_BLOCK = 1 << 21
DATASETS = {  # name: (file under --data, load_volume options, orbit up axis)
    "bonsai": ("bonsai/bonsai_256x256x256_uint8.raw.gz", {}, "+y"),
    "cthead": ("cthead/cthead_256x256x113_uint16_be.raw.gz", {"spacing": (1.0, 1.0, 2.0)}, "-z"),
}


def load_rgba(args):
    """(RGBAVolume, description, up axis) of the benchmark volume."""
    t0 = time.perf_counter()
    if args.quick or args.dataset == "phantom":
        size = 64 if args.quick else 256
        vol, how, up = shepp_logan_phantom(size), f"shepp_logan_phantom({size})", "+z"
    else:
        rel, opts, up = DATASETS[args.dataset]
        path = Path(args.data) / rel
        if path.exists():
            vol, how = load_volume(path, **opts), str(path)
        else:
            print(f"data file not found: {path}; falling back to shepp_logan_phantom(256)")
            vol, how, up = shepp_logan_phantom(256), "shepp_logan_phantom(256) (fallback)", "+z"
    rgba = classify(vol, "ct-bone")
    how += f", classify(…, 'ct-bone'), {time.perf_counter() - t0:.1f} s"
    return rgba, how, up


def _draws(scheme: str, nvox: int) -> None:
    """The CSPRNG draws ``share_volume`` makes: the random coefficients alone."""
    p = default_params(scheme)
    count = (p.k - 1) * 3 * nvox if scheme != "rss" else p.t * nvox
    for lo in range(0, count, DRAW_BLOCK):
        m = min(DRAW_BLOCK, count - lo)
        if scheme == "mpvr":
            uniform_mod_q(m, p.q)
        else:
            uniform_int_range(m, p.coef_min, p.coef_max)


def bench_creation(rgba, runs: int, warmup: int):
    cands = {}
    for s in SCHEMES:
        cands[f"{NAMES[s]} share_volume"] = partial(share_volume, rgba, default_params(s))
    for s in SCHEMES:
        cands[f"{NAMES[s]} CSPRNG draws only"] = partial(_draws, s, rgba.alpha.size)
    cmp = compare(cands, runs=runs, warmup=warmup)
    print_table(cmp, f"share creation, {rgba.alpha.shape[::-1]} voxels, n = 5")
    for s in SCHEMES:
        full, draw = cmp[f"{NAMES[s]} share_volume"].median, cmp[f"{NAMES[s]} CSPRNG draws only"]
        print(
            f"  {NAMES[s]}: {full * 1e3:.0f} ms, of which CSPRNG draws "
            f"{draw.median * 1e3:.0f} ms ({draw.median / full:.0%})"
        )
    return cmp


def bench_render(rgba, shares, cam, prep, tau, runs: int, warmup: int):
    rgb1 = np.ascontiguousarray(rgba.rgb[..., :1])
    cands = {"plain render": lambda: render(rgba, cam, tau=tau, prepared=prep)}
    for s in SCHEMES:
        cands[f"{NAMES[s]} render_share"] = partial(
            render_share, shares[s]["sv"], cam, prepared=prep
        )
    cands["probe: composite 3 ch uint8"] = partial(composite, rgba.rgb, prep, cam, tau=tau)
    cands["probe: composite 1 ch uint8"] = partial(composite, rgb1, prep, cam, tau=tau)
    cmp = compare(cands, runs=runs, warmup=warmup)
    print_table(cmp, f"rendering one view, {cam.width}x{cam.height}, same τ and prepared opacity")
    p3, p1 = cmp["probe: composite 3 ch uint8"], cmp["probe: composite 1 ch uint8"]
    t3, t1 = p3.median, p1.median
    per_ch = (t3 - t1) / 2
    noise = max(p3.p90 - p3.p10, p1.p90 - p1.p10)
    print(
        f"  one colour channel ≈ {per_ch * 1e3:.1f} ms, traversal + opacity ≈ "
        f"{(t1 - per_ch) * 1e3:.1f} ms of the plain composite's {t3 * 1e3:.1f} ms"
        + (
            f" (the channel cost is below the p10–p90 spread, {noise * 1e3:.0f} ms: the "
            f"traversal dominates)"
            if abs(t3 - t1) < noise
            else ""
        )
    )
    verdict = {}
    for s in SCHEMES:
        r = cmp[f"{NAMES[s]} render_share"].ratio
        verdict[s] = {"ratio": r, "target": RENDER_TARGET[s], "met": r <= RENDER_TARGET[s]}
        print(
            f"  {NAMES[s]}: {r:.3f}x plain (target ≤ {RENDER_TARGET[s]}): "
            f"{'met' if r <= RENDER_TARGET[s] else 'MISSED'}"
        )
    return cmp, {"per_channel_s": per_ch, "traversal_s": t1 - per_ch, "targets": verdict}


def bench_recover(shares, runs: int, warmup: int):
    cands = {}
    for s in SCHEMES:
        ims, k = shares[s]["images"], default_params(s).k
        cands[f"{NAMES[s]} k={k}"] = partial(recover, ims[:k], verify=False)
        cands[f"{NAMES[s]} all n={len(ims)}, verified"] = partial(recover, ims, verify=True)
    cmp = compare(cands, runs=runs, warmup=warmup)
    print_table(cmp, "recovery of one image (client)")
    verdict = {}
    for s in SCHEMES:
        k = default_params(s).k
        ms = cmp[f"{NAMES[s]} k={k}"].median * 1e3
        verdict[s] = {
            "ms": ms,
            "paper_ms": PAPER_RECOVER_MS[s],
            "target_ms": RECOVER_TARGET_MS,
            "met": ms <= RECOVER_TARGET_MS,
        }
        print(
            f"  {NAMES[s]} from k = {k}: {ms:.1f} ms (paper {PAPER_RECOVER_MS[s]:.0f} ms, "
            f"target ≤ {RECOVER_TARGET_MS:g}): {'met' if ms <= RECOVER_TARGET_MS else 'MISSED'}"
        )
    return cmp, verdict


def _recover_steps(s: str, ims: list) -> dict:
    """The steps of ``<scheme>.recover(ims[:k], verify=False)``, each a separate call."""
    p = default_params(s)
    use = ims[: p.k]
    xs = tuple(im.x for im in use)
    op = use[0].opacity
    steps = {
        "recover(k shares), whole": partial(recover, use, verify=False),
        "check_images + opacity_consensus": lambda: (check_images(use), opacity_consensus(use)),
    }
    if s == "mpvr":
        yk = np.stack([im.values for im in use])
        value = shamir_reconstruct(yk, xs, p.q)
        limit, scale = mpvr_max_scaled_colour(p.d, p.f), 10 ** (p.d + p.f)

        def range_check():
            y = np.stack([im.values for im in use])
            return (y < 0).any() or (y >= p.q).any()

        steps |= {
            "stack + range check [0, q)": range_check,
            "stack k images": lambda: np.stack([im.values for im in use]),
            "shamir_reconstruct": partial(shamir_reconstruct, yk, xs, p.q),
            "value > limit, count": lambda: int((value > limit).sum()),
            "clip(value // 10^(d+f)) uint8": lambda: np.clip(value // scale, 0, 255).astype(
                np.uint8
            ),
        }
    elif s == "msss":
        yk = np.stack([im.values.astype(np.float64) for im in use])
        value = integer_reconstruct(yk, xs)

        def finite_check():
            return np.isfinite(np.stack([im.values.astype(np.float64) for im in use])).all()

        steps |= {
            "astype f64 + stack + isfinite": finite_check,
            "astype f64 + stack k": lambda: np.stack([im.values.astype(np.float64) for im in use]),
            "integer_reconstruct": partial(integer_reconstruct, yk, xs),
            "clip(floor) uint8": lambda: np.clip(np.floor(value), 0, 255).astype(np.uint8),
        }
    else:
        yk = np.stack([im.values[..., 0].astype(np.float64) for im in use])
        coef = ramp_reconstruct(yk, xs, p.t)
        sc = 10.0**p.g
        steps |= {
            "astype f64 + stack k": lambda: np.stack(
                [im.values[..., 0].astype(np.float64) for im in use]
            ),
            "ramp_reconstruct": partial(ramp_reconstruct, yk, xs, p.t),
            "clip(floor(moveaxis / 10^g)) uint8": lambda: np.clip(
                np.floor(np.moveaxis(coef, 0, -1) / sc), 0, 255
            ).astype(np.uint8),
        }
    steps["opacity / 255"] = lambda: op / 255.0
    return steps


def _verify_steps(shares) -> dict:
    """The verified recovery from all n and its main call, per scheme."""
    out = {}
    for s in SCHEMES:
        p, ims = default_params(s), shares[s]["images"]
        xs = tuple(im.x for im in ims)
        out[f"{NAMES[s]} recover(all n), whole"] = partial(recover, ims, verify=True)
        if s == "mpvr":
            y = np.stack([im.values for im in ims])
            out[f"{NAMES[s]} shamir_robust_decode"] = partial(shamir_robust_decode, y, xs, p.k, p.q)
        elif s == "msss":
            y = np.stack([im.values.astype(np.float64) for im in ims])
            out[f"{NAMES[s]} real_consistency_check"] = lambda y=y, xs=xs, p=p: (
                real_consistency_check(y, xs, p.k, precision=share_precision(y, p.precision))
            )
        else:
            y = np.stack([im.values[..., 0].astype(np.float64) for im in ims])
            out[f"{NAMES[s]} real_consistency_check"] = partial(
                real_consistency_check, y, xs, p.k, precision=0.5 + np.abs(y) * 1e-9
            )
    return out


def profile_recover(shares, runs: int, warmup: int) -> dict:
    out = {}
    for s in SCHEMES:
        cmp = compare(_recover_steps(s, shares[s]["images"]), runs=runs, warmup=warmup)
        print_table(
            cmp,
            f"where {NAMES[s]} recovery from k shares spends its time "
            f"(ratio = share of the whole call)",
        )
        parts = sum(t.median for t in cmp.timings[1:])
        whole = cmp.anchor.median
        print(f"  sum of the steps {parts * 1e3:.1f} ms, whole call {whole * 1e3:.1f} ms")
        out[s] = cmp
    cmp = compare(_verify_steps(shares), runs=runs, warmup=warmup)
    print_table(cmp, "verified recovery from all n: the whole call and its check")
    out["verify"] = cmp
    return out


def wire_bits(shares, pixels: int) -> dict:
    out = {}
    for s in SCHEMES:
        p, ims = default_params(s), shares[s]["images"]
        per = p.channels * p.image_value_bits
        row = {"b": p.image_value_bits, "paper_b": PAPER_B[s]}
        for label, m in (("k", p.k), ("n", p.n)):
            nbytes = len(encode_image(ims[0], with_opacity=True)) + sum(
                len(encode_image(im, with_opacity=False)) for im in ims[1:m]
            )
            row[f"bytes_{label}"] = nbytes
            row[f"bpp_{label}"] = 8 * nbytes / pixels
            row[f"formula_{label}"] = m * per + 8
        row["paper_formula_k"] = p.k * p.channels * PAPER_B[s] + 8
        row["overhead_vs_rgba8"] = row["bpp_k"] / 32 - 1
        out[s] = row
        form = "4b + 8" if s == "rss" else "3bk + 8"
        print(
            f"  {NAMES[s]}: k = {p.k}: {row['bpp_k']:.2f} bits/pixel measured, {form} = "
            f"{row['formula_k']} with b = {row['b']}, paper {row['paper_formula_k']} "
            f"(b = {PAPER_B[s]}); {row['overhead_vs_rgba8']:.1f}x more than RGBA8; "
            f"all n = {p.n}: {row['bpp_n']:.2f} bits/pixel"
        )
    return out


def _diff(rgb: np.ndarray, plain) -> dict:
    d = np.abs(rgb.astype(np.int16) - plain.rgb.astype(np.int16)).max(axis=-1)
    covered = plain.alpha > 0
    return {
        "max_abs_diff": int(d.max()),
        "frac_pixels_differ": float((d > 0).mean()),
        "frac_covered_pixels_differ": float((d[covered] > 0).mean()) if covered.any() else 0.0,
        "pixels_differ": int((d > 0).sum()),
    }


def accuracy(shares, plain) -> dict:
    out = {}
    for s in SCHEMES:
        p, ims = default_params(s), shares[s]["images"]
        rk, rn = recover(ims[: p.k], verify=False), recover(ims, verify=True)
        out[s] = {
            "k": _diff(rk.rgb, plain),
            "n_verified": _diff(rn.rgb, plain),
            "verdict_n": rn.summary(),
            "tampered_n": rn.tampered,
        }
        print(
            f"  {NAMES[s]}: from k max |err| {out[s]['k']['max_abs_diff']}, "
            f"{out[s]['k']['frac_pixels_differ']:.4%} of pixels differ; from all n: "
            f"max |err| {out[s]['n_verified']['max_abs_diff']}; {rn.summary()}"
        )
    return out


def precision_study(shares, plain) -> dict:
    out = {}
    for bits in (32, 64):
        ims = shares["msss"][f"images{bits}"]
        k = ims[0].params.k
        subsets = {}
        for sub in itertools.combinations(range(len(ims)), k):
            r = recover([ims[i] for i in sub], verify=False)
            subsets["".join(str(ims[i].x) for i in sub)] = _diff(r.rgb, plain)
        rn = recover(ims, verify=True)
        nbytes = len(encode_image(ims[0])) + sum(
            len(encode_image(im, with_opacity=False)) for im in ims[1:k]
        )
        worst = max(subsets, key=lambda x: subsets[x]["frac_pixels_differ"])
        out[f"float{bits}"] = {
            "subsets": subsets,
            "worst_subset": worst,
            "verified_n": rn.summary(),
            "tampered_n": rn.tampered,
            "unresolved_n": rn.unresolved,
            "wire_bytes_k": nbytes,
        }
        first = subsets["".join(str(x) for x in range(1, k + 1))]
        w = subsets[worst]
        print(
            f"  float{bits}: x = 1..{k}: {first['pixels_differ']} pixels differ "
            f"({first['frac_pixels_differ']:.4%}; {first['frac_covered_pixels_differ']:.4%} "
            f"of covered), max |err| {first['max_abs_diff']}; worst subset x = {worst}: "
            f"{w['pixels_differ']} ({w['frac_pixels_differ']:.4%}; "
            f"{w['frac_covered_pixels_differ']:.4%} of covered), max |err| "
            f"{w['max_abs_diff']}; all n: {rn.summary()} k images on the wire: {nbytes} bytes"
        )
    return out


# ----------------------------------------------------------------------------- memory
# module-level functions: peak_rss_child runs them in a fresh spawned process


def _child_share(rgba, scheme: str) -> int:
    """Bytes of the n share volumes' values (the opacity is the input's, not copied)."""
    return sum(sv.values.nbytes for sv in share_volume(rgba, default_params(scheme)))


def _child_render(sv, camera) -> None:
    render_share(sv, camera)


def _child_decode_render(buf: bytes, camera) -> None:
    render_share(decode_volume(buf), camera)


def _corner(rgba, m: int = 16):
    """The m³ corner of the volume (warm-up input)."""
    return replace(rgba, rgb=rgba.rgb[:m, :m, :m].copy(), alpha=rgba.alpha[:m, :m, :m].copy())


def _mib(b: float) -> str:
    return f"{b / 2**20:.0f} MiB"


def bench_memory(rgba, shares, cam) -> dict:
    """Peaks in fresh processes, each after a warm-up (``setup``) of the same call on a 16³
    corner that loads the numba kernels, so the peak is what the volume itself costs; the
    decode + render peak is also taken cold (the first call of a fresh datacenter process)."""
    tiny_rgba = _corner(rgba)
    out = {}
    for s in SCHEMES:
        mem, made = peak_rss_child(
            _child_share, rgba, s, return_result=True, setup=partial(_child_share, tiny_rgba, s)
        )
        out[f"create_{s}"] = {
            "peak": mem.peak,
            "baseline": mem.baseline,
            "output_bytes": made,
            "peak_over_output": mem.peak / made,
            "method": mem.method,
        }
        print(
            f"  {NAMES[s]} share_volume: peak +{_mib(mem.peak)} for {_mib(made)} of share "
            f"values ({mem.peak / made:.2f}x the output; working memory "
            f"{_mib(mem.peak - made)})"
        )
    sv = shares["mpvr"]["sv"]
    tiny = share_volume(tiny_rgba, default_params("mpvr"))[0]
    small = orbit(tiny.shape, tiny.spacing, tiny.origin, width=32, height=32)
    buf, tiny_buf = encode_volume(sv), encode_volume(tiny)
    mem, _ = peak_rss_child(_child_render, sv, cam, setup=partial(_child_render, tiny, small))
    warm, _ = peak_rss_child(
        _child_decode_render, buf, cam, setup=partial(_child_decode_render, tiny_buf, small)
    )
    cold, _ = peak_rss_child(_child_decode_render, buf, cam)
    size = sv.nbytes
    r = out["render_mpvr"] = {
        "share_volume_bytes": size,
        "wire_bytes": len(buf),
        "in_memory_peak": mem.peak,
        "in_memory_total_over_size": (size + mem.peak) / size,
        "decode_render_peak": warm.peak,
        "decode_render_over_size": warm.peak / size,
        "decode_render_cold_peak": cold.peak,
        "decode_render_cold_over_size": cold.peak / size,
        "target": MEMORY_TARGET,
        "method": mem.method,
    }
    ok = r["decode_render_over_size"] <= MEMORY_TARGET
    print(
        f"  SR-MPVR share volume {_mib(size)} in memory, {_mib(len(buf))} on the wire\n"
        f"  render_share, volume already in memory: +{_mib(mem.peak)} → volume + rendering = "
        f"{r['in_memory_total_over_size']:.2f}x the volume\n"
        f"  decode_volume + render_share from the wire bytes: +{_mib(warm.peak)} = "
        f"{r['decode_render_over_size']:.2f}x the volume (target ≤ {MEMORY_TARGET:g}x): "
        f"{'met' if ok else 'MISSED'}; cold (kernels not yet loaded): +{_mib(cold.peak)} = "
        f"{r['decode_render_cold_over_size']:.2f}x"
    )
    return out


def main(argv: list[str] | None = None) -> int:
    p = common_parser(__doc__.splitlines()[0])
    p.add_argument("--dataset", choices=("bonsai", "cthead", "phantom"), default="bonsai")
    p.add_argument("--size", type=int, default=512, help="image width = height (default 512)")
    p.add_argument("--no-memory", action="store_true", help="skip the child-process peaks")
    args = p.parse_args(argv)
    size = 128 if args.quick else args.size
    runs = (
        {"create": 2, "render": 3, "recover": 3}
        if args.quick
        else {"create": 5, "render": 15, "recover": 15}
    )
    if args.runs is not None:
        runs = dict.fromkeys(runs, args.runs)
    load0 = os.getloadavg()
    t_start = time.perf_counter()
    rgba, how, up = load_rgba(args)
    print(
        f"volume: {how}; {rgba.alpha.shape[::-1]} voxels, "
        f"{(rgba.alpha > 0).mean():.1%} with opacity > 0; load average {load0}"
    )
    cam = orbit(
        rgba.alpha.shape,
        rgba.spacing,
        rgba.origin,
        azimuth=30.0,
        elevation=15.0,
        width=size,
        height=size,
        up=up,
    )
    prep = PreparedOpacity.build(rgba.alpha, Geometry.of(rgba))
    tau = default_params("mpvr").tau
    plain = render(rgba, cam, tau=tau, prepared=prep)

    creation = bench_creation(rgba, runs["create"], args.warmup)
    shares: dict[str, dict] = {}
    for s in SCHEMES:  # one sharing per scheme, all n share images of the view
        svs = share_volume(rgba, default_params(s))
        shares[s] = {"sv": svs[0], "images": [render_share(sv, cam, prepared=prep) for sv in svs]}
        if s == "msss":
            for bits in (32, 64):
                pb = default_params("msss", precision=bits)
                shares[s][f"images{bits}"] = [
                    render_share(replace(sv, params=pb), cam, prepared=prep) for sv in svs
                ]
        del svs
    rendering, render_notes = bench_render(
        rgba, shares, cam, prep, tau, runs["render"], args.warmup
    )
    recovery, recover_verdict = bench_recover(shares, runs["recover"], args.warmup)
    profile = profile_recover(shares, runs["recover"], args.warmup)
    print("bits per pixel the client receives (encoded share images, opacity once):")
    bits = wire_bits(shares, size * size)
    print("accuracy against the plain render:")
    acc = accuracy(shares, plain)
    print("SR-MSSS share-image precision (same shares, same view):")
    prec = precision_study(shares, plain)
    memory = {}
    if not args.no_memory:
        print("peak memory (each in a fresh child process):")
        memory = bench_memory(rgba, shares, cam)
    load1 = os.getloadavg()
    print(
        f"done in {time.perf_counter() - t_start:.0f} s; load average {load0} → {load1} "
        f"on {os.cpu_count()} CPUs (shared machine: other processes compete for the cores)"
    )
    if args.json:
        payload = {
            "volume": how,
            "shape_zyx": list(rgba.alpha.shape),
            "image": [size, size],
            "params": {s: default_params(s).describe() for s in SCHEMES},
            "load_avg_start": load0,
            "load_avg_end": load1,
            "creation": creation,
            "rendering": rendering,
            "render_notes": render_notes,
            "recovery": recovery,
            "recovery_targets": recover_verdict,
            "recovery_profile": profile,
            "bits_per_pixel": bits,
            "accuracy": acc,
            "msss_precision": prec,
            "memory": memory,
            "pixels_covered": float((plain.alpha > 0).mean()),
            "notes": {
                "recover_paper_machine": "Core 2 Quad (paper 7.2.1)",
                "memory_kernel_load": "peaks include loading numba kernels once",
            },
        }
        print(f"figures written to {dump_json(args.json, payload)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
