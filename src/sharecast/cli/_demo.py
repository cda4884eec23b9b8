"""``sharecast demo``: the whole chain through real networked services.

On the embedded phantom (or ``--volume FILE``): render the volume conventionally from three
viewpoints; start 6 datacenter processes on free loopback ports (HTTPS with a throwaway CA
made at start, a fresh owner and client Ed25519 key pair; the datacenters get the public keys
only), publish the volume with each of SR-MPVR, SR-MSSS and SR-RSS to datacenters 1–5 and
once more as SR-MPVR (3, 6) to all six (random volume ids, signed manifests), render one view
through the network, write for each scheme the plain image, one share image, the recovered
image and a side-by-side figure to ``--out``, print a table (quality, bytes, overhead, time
per frame) and every recovery's guarantee, then

* stop one datacenter (the image is still recovered);
* restart datacenter 4 as a TEST/DEMO ADVERSARY (``--tamper pixels``): with n = 5 every
  scheme *detects* it under the coalition-safe default (t = max(0, r − 2k + 1) = 0);
  correcting it needs the printed assumption ``correct=1``; with n = 6 (k = 3) the safe
  radius is 1, so SR-MPVR corrects and names it by default;
* restart datacenters 2 and 4 as one colluding coalition (``--tamper collude``, the
  coordinated forgery of issue 9: shares 1–4 on P(x) + c(x − 1)(x − 3)): detected with
  n = 5 and with n = 6, never verified or corrected (with ``correct=1`` at n = 5 the
  decoder would blame the honest datacenter 5 — why that radius is not the default);

and shut every process down.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._common import Command

if TYPE_CHECKING:
    import numpy as np

FRAMES = 3
#: (azimuth, elevation) of the three plain views of the volume
VIEWS = ((30.0, 15.0), (120.0, 30.0), (250.0, -20.0))


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--volume", default=None, help="a volume file instead of the phantom")
    p.add_argument("--phantom-size", type=int, default=128, help="phantom size (default 128)")
    p.add_argument(
        "--preset",
        default=None,
        help="transfer function (default colour-coded for the phantom, else ct-bone)",
    )
    p.add_argument("--size", type=int, default=384, help="image size (default 384)")
    p.add_argument("--azimuth", type=float, default=30.0)
    p.add_argument("--elevation", type=float, default=15.0)
    p.add_argument("--up", default="+z", choices=["+x", "-x", "+y", "-y", "+z", "-z"])
    p.add_argument("--out", default="demo-output", help="output folder (default demo-output)")
    p.set_defaults(func=cmd_demo)


COMMANDS = (Command("demo", "the whole chain: 6 datacenters, 3 schemes, faults", _configure),)


def _figure(path: Path, title: str, panels: list[tuple[str, np.ndarray]]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.6), dpi=110)
    for ax, (cap, img) in zip(axes, panels, strict=True):
        ax.imshow(img, interpolation="nearest", cmap="magma" if img.ndim == 2 else None)
        ax.set_title(cap, fontsize=9)
        ax.set_axis_off()
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, facecolor="white")
    plt.close(fig)
    return path


def _table(rows: list[dict[str, Any]]) -> None:
    from rich.console import Console
    from rich.table import Table

    from ..eval.overhead import CONVENTIONAL_BITS

    t = Table(title="sharecast through 5 loopback datacenters")
    cols = [
        ("scheme", "scheme"),
        ("max err", "max"),
        ("exact px", "exact"),
        ("PSNR", "psnr"),
        ("bits/px fast", "bpp"),
        ("3bk+8 / 4b+8", "formula"),
        ("overhead", "overhead"),
        ("paper", "paper"),
        ("KB fast", "fast_kb"),
        ("KB verify", "verify_kb"),
        ("ms/frame", "ms"),
    ]
    for head, _ in cols:
        t.add_column(head, justify="left" if head == "scheme" else "right")
    for r in rows:
        t.add_row(*[str(r[key]) for _, key in cols])
    con = Console(width=max(Console().width, 120))
    con.print(t)
    con.print(
        "fast: k share images, opacity from one; verify: all 5, opacity from all. "
        f"Conventional rendering sends {CONVENTIONAL_BITS} bits/px; overhead = bits/32 − 1 "
        "(paper 7.2.2). ms/frame: median of the verify-mode frames."
    )
    for r in rows:
        con.print(f"  {r['scheme']}: {r['integrity']}")


def _relaunch(*procs: Any) -> None:
    """Stop (if running) and start datacenter processes, waiting for all at once."""
    for p in procs:
        p.stop()
        p.launch()
    for p in procs:
        p.wait_ready(90.0)


def cmd_demo(args: argparse.Namespace) -> int:
    import numpy as np

    from ..classify import classify
    from ..eval.metrics import compare_images
    from ..eval.overhead import overhead
    from ..eval.paper import OVERHEAD as PAPER_OVERHEAD
    from ..net import Client, publish, start_datacenters
    from ..render import Geometry, PreparedOpacity, orbit, over_background, render, save_png
    from ..schemes import get_scheme, schemes
    from ..schemes.preview import share_preview
    from ..volume import load_volume, shepp_logan_phantom

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    vol = load_volume(args.volume) if args.volume else shepp_logan_phantom(args.phantom_size)
    preset = args.preset or ("colour-coded" if "lesion_range" in vol.meta else "ct-bone")
    print(f"volume: {vol.source}, dims {vol.dims}, preset {preset}")
    rgba = classify(vol, preset)
    geom = Geometry.of(rgba)
    cam = orbit(
        geom.shape,
        geom.spacing,
        geom.origin,
        azimuth=args.azimuth,
        elevation=args.elevation,
        width=args.size,
        height=args.size,
        up=args.up,
    )
    prep = PreparedOpacity.build(rgba.alpha, geom)
    rows, written = [], []
    for az, el in VIEWS:  # the conventional renderer R(V), as the owner sees the volume
        c = orbit(
            geom.shape,
            geom.spacing,
            geom.origin,
            azimuth=az,
            elevation=el,
            width=args.size,
            height=args.size,
            up=args.up,
        )
        img = render(rgba, c, prepared=prep)
        written.append(
            save_png(
                out / f"plain_az{az:g}_el{el:g}.png", over_background(img.color, img.alpha, "black")
            )
        )
    print(f"plain renders from {len(VIEWS)} viewpoints written")
    with (
        tempfile.TemporaryDirectory(prefix="sharecast-demo-") as tmp,
        start_datacenters(6, tmp, tls=True) as dcs,
    ):
        print("datacenters (TLS, signed requests): " + ", ".join(dcs.endpoints))
        print(f"owner key {dcs.owner_key.id}, client key {dcs.client_key.id}, CA {dcs.ca}")

        def client(manifest: Any, **kw: Any) -> Client:
            return Client(manifest, key=dcs.client_key, owner_key=dcs.owner_public, ca=dcs.ca, **kw)

        five = dcs.endpoints[:5]
        manifests, plains = {}, {}
        for sch in schemes():
            if not sch.pre_classified:  # the xray row: μ, not colours (cli/_demo_xray.py)
                from ._demo_xray import xray_row

                def publish_to(data: Any, params: Any, label: str) -> Any:
                    tty = sys.stdout.isatty()
                    return publish(
                        data, five, key=dcs.owner_key, ca=dcs.ca, params=params,
                        label=label, progress=tty,
                    )  # fmt: skip

                row, files, manifests[sch.name], plains[sch.name] = xray_row(
                    vol, cam, out, publish_to, client, _figure, FRAMES
                )
                rows.append(row)
                written += files
                continue
            scheme, params = sch.name, sch.params()
            res = publish(
                rgba,
                five,
                key=dcs.owner_key,
                ca=dcs.ca,
                params=params,
                label=f"demo {scheme}",
                progress=sys.stdout.isatty(),
            )
            manifests[scheme] = res.manifest
            plain = plains[scheme] = render(rgba, cam, tau=params.tau, prepared=prep)
            with client(res.manifest) as cl:
                fast = cl.view(cam, mode="fast")
                views = [cl.view(cam, mode="verify") for _ in range(FRAMES)]
            view = views[-1]
            q = compare_images(view.rgb, plain.rgb, plain.alpha)
            name = sch.display_name
            plain_png = over_background(plain.color, plain.alpha, "black")
            rec_png = over_background(view.rgb, view.alpha, "black")
            share_png = share_preview(view.images[0])
            diff = np.abs(view.rgb.astype(int) - plain.rgb.astype(int)).max(axis=-1)
            written += [
                save_png(out / f"{scheme}_plain.png", plain_png),
                save_png(out / f"{scheme}_share_{view.images[0].x}.png", share_png),
                save_png(out / f"{scheme}_recovered.png", rec_png),
                _figure(
                    out / f"{scheme}_side_by_side.png",
                    f"{name} {params.k}-of-{params.n}: what each party sees",
                    [
                        ("plain render R(V) (owner only)", plain_png),
                        (f"share image of datacenter {view.images[0].x}", share_png),
                        (f"recovered from {len(view.answered)} shares", rec_png),
                        (f"|recovered − plain|, max {int(diff.max())}", diff),
                    ],
                ),
            ]
            bpp = fast.bits_per_pixel
            rows.append(
                {
                    "scheme": name,
                    "max": q.max_error,
                    "exact": f"{q.exact_pixels:.2%}",
                    "psnr": "∞" if q.identical else q.psnr_text(),
                    "bpp": f"{bpp:.1f}",
                    "formula": params.bits_per_pixel,
                    "overhead": f"{overhead(bpp):.2f}x",
                    "paper": f"~{PAPER_OVERHEAD[scheme]:g}x",
                    "fast_kb": f"{fast.bytes_received / 1024:.0f}",
                    "verify_kb": f"{view.bytes_received / 1024:.0f}",
                    "ms": f"{statistics.median(v.elapsed_ms for v in views):.0f}",
                    "integrity": view.recovery.summary(),
                }
            )
        _table(rows)
        mpvr = get_scheme("mpvr")
        m6 = publish(
            rgba,
            dcs.endpoints,
            key=dcs.owner_key,
            ca=dcs.ca,
            params=mpvr.params(3, 6),
            label="demo mpvr (3, 6)",
            progress=sys.stdout.isatty(),
        ).manifest
        print(f"\nalso published as {m6.params.describe()} to all 6 datacenters")

        def show(label: str, manifest: Any, scheme: str, **kw: Any) -> Any:
            with client(manifest) as cl:
                v = cl.view(cam, mode="verify", **kw)
            g = v.guarantee
            err = int(np.abs(v.rgb.astype(int) - plains[scheme].rgb.astype(int)).max())
            print(
                f"{label:<26} {g.level.value:<9} named {list(v.tampering) or '-'}; {g.text} "
                f"(max error vs plain: {err})"
            )
            return v

        print("\n-- availability: datacenter 2 is stopped (killed) --")
        dcs[1].kill()
        for scheme in manifests:
            with client(manifests[scheme], timeout=10.0) as cl:
                v = cl.view(cam, mode="verify")
            print(f"{get_scheme(scheme).display_name:8s} {v.summary()}")
        dcs[3].tamper = "pixels"  # restarted together with datacenter 2 (honest again)
        _relaunch(dcs[1], dcs[3])

        print(
            "\n-- integrity: datacenter 4 is restarted as a TAMPERING adversary "
            "(--tamper pixels, TEST/DEMO ADVERSARY) --\n"
            "   coalition-safe default t = max(0, r - 2k + 1): never a wrong image labelled "
            "verified or corrected while at most k - 1 datacenters collude"
        )
        for scheme, m in manifests.items():
            sch = get_scheme(scheme)
            show(f"{sch.display_name} {m.params.k}-of-{m.params.n}", m, scheme)
        show("SR-MPVR 3-of-5 --correct 1", manifests["mpvr"], "mpvr", correct=1)
        v6 = show("SR-MPVR 3-of-6", m6, "mpvr")
        written.append(
            save_png(
                out / "mpvr_recovered_with_tampering_dc4.png",
                over_background(v6.rgb, v6.alpha, "black"),
            )
        )

        print(
            "\n-- integrity: datacenters 2 and 4 are restarted as ONE COALITION "
            "(--tamper collude: shares 1-4 on P(x) + c(x-1)(x-3), TEST/DEMO ADVERSARY) --"
        )
        dcs[1].tamper = dcs[3].tamper = "collude"
        _relaunch(dcs[1], dcs[3])
        for scheme in ("mpvr", "msss"):
            m = manifests[scheme]
            show(f"{get_scheme(scheme).display_name} {m.params.k}-of-{m.params.n}", m, scheme)
        show("SR-MPVR 3-of-5 --correct 1", manifests["mpvr"], "mpvr", correct=1)
        show("SR-MPVR 3-of-6", m6, "mpvr")
        print("\nshutting the datacenters down")
    print("wrote:")
    for p in written:
        print(f"  {p}")
    return 0
