"""``sharecast share``, ``render-share`` and ``recover``: the three schemes through files.

``share`` writes ``DIR/params.json`` (public parameters only) and one folder per
datacenter, ``DIR/share_<p>/share.bin``; ``render-share`` renders one of them into a
share image file; ``recover`` recovers the image from any ≥ k share image files.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import SharecastError
from ._common import (
    Command,
    Timer,
    add_image_args,
    add_view_args,
    add_volume_args,
    blame_options,
    camera_from_args,
    check_image_path,
    load_from_args,
    options_from_args,
    parse_view_controls,
    progress_bar,
    random_volume_id,
    refuse_image_extension,
    write_image,
)
from ._volume_cmds import add_classify_args, classify_from_args
from ._withhold import add_withhold_args, withheld_slabs_from_args, withhold_from_args
from ._xray_args import add_attenuation_args, add_xray_view_args, owner_input, xray_picture

if TYPE_CHECKING:
    from ..schemes import SchemeParams

SHARE_FILE = "share.bin"


def _configure_share(p: argparse.ArgumentParser) -> None:
    add_volume_args(p)
    add_classify_args(p)
    add_withhold_args(p)
    add_attenuation_args(p)
    add_scheme_args(p)
    p.add_argument(
        "--volume-id",
        default=None,
        help="id of the volume: random (128 bits) unless given, and only a random id "
        "(32 hex digits) is accepted; a name goes in --label of publish",
    )
    p.add_argument("-o", "--output", required=True, help="folder for the share folders")
    g = p.add_argument_group(
        "streaming",
        "By default the volume is read lazily (memory-mapped where the format allows), "
        "classified slab by slab and shared brick by brick into sparse share volumes "
        "(only bricks with opacity, public; wire format version 2), in bounded memory.",
    )
    g.add_argument(
        "--dense",
        action="store_true",
        help="the whole-volume path instead: everything in memory, dense version-1 share "
        "files (every voxel)",
    )
    g.add_argument(
        "--no-sparse",
        action="store_true",
        help="streamed, but write every brick (the X-ray scheme always does)",
    )
    g.add_argument(
        "--brick-size",
        type=int,
        default=32,
        choices=[16, 32, 64, 128],
        help="brick edge in voxels (default 32: fewer empty voxels shared than 64, and "
        "faster end to end)",
    )
    g.add_argument(
        "--profile",
        action="store_true",
        help="print the seconds spent per stage (read + classify, share + encode, write, "
        "close and fsync) and the process's CPU time",
    )
    g.add_argument(
        "--workers",
        type=int,
        default=2,
        help="threads sharing and encoding bricks (default 2)",
    )
    p.set_defaults(func=cmd_share)


def _configure_render_share(p: argparse.ArgumentParser) -> None:
    p.add_argument("share", help="a share folder (DIR/share_<p>) or its share.bin")
    add_view_args(p)
    p.add_argument("--no-opacity", action="store_true", help="leave the opacity out")
    p.add_argument("--png", default=None, help="also write a picture of the share image")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        help="share image file to write (not a picture: e.g. img_1.share; see --png)",
    )
    p.set_defaults(func=cmd_render_share)


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0 (a one-line usage error otherwise)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def add_correct_arg(p: argparse.ArgumentParser) -> None:
    """``--correct T``: the correction radius, an explicit assumption above the default."""
    p.add_argument(
        "--correct",
        type=nonnegative_int,
        default=None,
        metavar="T",
        help="correct up to T wrong share images per pixel, ASSUMING at most T datacenters "
        "are faulty (default: the coalition-safe max(0, r - 2k + 1) for r share images: "
        "no coalition of k - 1 can then make a wrong image look verified or corrected); the "
        "result states the assumption and is never called verified",
    )


#: the guarantee levels ``--require`` orders, weakest first: verified > corrected > unchecked
REQUIRE_LEVELS = ("unchecked", "corrected", "verified")
#: exit status of a result below ``--require`` (tampering detected stays 3)
BELOW_REQUIRED_EXIT = 5


def add_require_args(p: argparse.ArgumentParser, *, default_help: str) -> None:
    """``--require LEVEL`` and ``--write-anyway``: exit 5 and no image below the level."""
    p.add_argument(
        "--require",
        choices=REQUIRE_LEVELS[::-1],
        default=None,
        help="the least guarantee accepted (verified > corrected > unchecked); below it: "
        f"exit 5 and no image written unless --write-anyway (default: {default_help}); "
        "tampering detected exits 3",
    )
    p.add_argument(
        "--write-anyway",
        action="store_true",
        help="write the image even below --require (the exit status is still 5)",
    )


def required_level(args: argparse.Namespace, *, checked: bool) -> str:
    """The ``--require`` level, or its default: verified when more than k share images were
    asked for and checked, unchecked otherwise (fast mode, ``--no-verify``, exactly k)."""
    req = getattr(args, "require", None)
    return str(req) if req else ("verified" if checked else "unchecked")


def meets(level: str, required: str) -> bool:
    """Whether a guarantee ``level`` is at least ``required`` (detected and failed: never)."""
    lv = str(level)
    return lv in REQUIRE_LEVELS and REQUIRE_LEVELS.index(lv) >= REQUIRE_LEVELS.index(required)


def should_write(res: Any, args: argparse.Namespace, required: str) -> bool:
    """Whether the recovered image is written: never when tampering was detected; below
    ``required`` only with ``--write-anyway``."""
    level = res.guarantee.level
    if level == "detected":
        return False
    return meets(level, required) or bool(getattr(args, "write_anyway", False))


def report_guarantee(res: Any, *, required: str = "unchecked", wrote: bool = True) -> int:
    """Print a recovery's guarantee (and warnings) and return the exit status it implies:
    3 tampering detected (no image was written); 5 below ``required`` (one stderr line naming
    both levels; ``wrote``: the image was written anyway); 0 otherwise (corrected under an
    assumption and unchecked are said so on stderr)."""
    g = res.guarantee
    if g.level == "detected":
        print(
            "error: tampering detected and not corrected; the image is NOT verified and "
            "was not written",
            file=sys.stderr,
        )
        return 3
    if g.level == "corrected":
        print(
            f"warning: the image was corrected under the assumption that at most {g.t} "
            "datacenter(s) are faulty; it is NOT verified",
            file=sys.stderr,
        )
    if g.level == "unchecked":
        print("note: the image is NOT verified (nothing could be cross-checked)", file=sys.stderr)
    if not meets(g.level, required):
        done = "written anyway (--write-anyway)" if wrote else "not written (--write-anyway)"
        print(
            f"error: the result is {g.level}, below the required {required} (--require); "
            f"image {done}; exit status {BELOW_REQUIRED_EXIT}",
            file=sys.stderr,
        )
        return BELOW_REQUIRED_EXIT
    return 0


def _configure_recover(p: argparse.ArgumentParser) -> None:
    p.add_argument("images", nargs="+", help="share image files")
    p.add_argument("--no-verify", action="store_true", help="use k shares, check nothing")
    add_correct_arg(p)
    add_require_args(
        p, default_help="verified from more than k share images, unchecked from k or --no-verify"
    )
    add_image_args(p, default=None, marker=False)
    add_xray_view_args(p)
    p.set_defaults(func=cmd_recover)


COMMANDS = (
    Command("share", "owner: pre-classify a volume and split it into n shares", _configure_share),
    Command("render-share", "datacenter: render one share volume", _configure_render_share),
    Command("recover", "client: recover the image from >= k share images", _configure_recover),
)


def add_scheme_args(p: argparse.ArgumentParser) -> None:
    """--scheme, -k, -n and the scheme's own parameters."""
    from ..schemes import schemes

    g = p.add_argument_group("scheme")
    g.add_argument(
        "--scheme",
        choices=[s.name for s in schemes()],
        default="mpvr",
        help="mpvr (perfect secrecy), msss (lossless), rss (smallest), xray (ray sums, "
        "nothing but the box public)",
    )
    g.add_argument("-k", type=int, default=None, help="shares needed (default 3; 4 for rss)")
    g.add_argument("-n", type=int, default=5, help="shares made (default 5)")
    g.add_argument(
        "-d", type=int, default=None, help="SR-MPVR: decimals of D_v (default 4); xray: of μ (5)"
    )
    g.add_argument(
        "-f",
        type=int,
        default=None,
        help="SR-MPVR: decimals of O_i (default 6); xray: of the step weights (5)",
    )
    g.add_argument("-g", type=int, default=None, help="SR-RSS: decimals of C_p (default 2)")
    g.add_argument(
        "--precision",
        type=int,
        choices=[32, 64],
        default=None,
        help="SR-MSSS: share-image float bits (default 64)",
    )


def params_from_args(args: argparse.Namespace) -> SchemeParams:
    """Validated scheme parameters from the options."""
    from ..schemes import default_params

    kw = {
        key: getattr(args, key)
        for key in ("d", "f", "g", "precision")
        if getattr(args, key) is not None
    }
    with blame_options("scheme options (--scheme, -k, -n, -d, -f, -g, --precision)"):
        return default_params(args.scheme, args.k, args.n, **kw)


class ShareError(SharecastError):
    """``sharecast share`` could not finish (memory, disk, interrupted); nothing was left
    behind."""


def cmd_share(args: argparse.Namespace) -> int:
    """Share into a temporary folder beside ``--output`` and move the result into place
    at the end; on any failure (out of memory, disk full, Ctrl-C) remove it and say so."""
    args.volume_id = random_volume_id(args.volume_id)  # before anything is written
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # the folder we hand over gets the usual permissions
    try:
        try:
            msg = _share_dense(args, tmp) if args.dense else _share_streamed(args, tmp)
            _move_into_place(tmp, out)
        except MemoryError:
            raise ShareError(
                f"out of memory while sharing into {out}: nothing was written; free memory, "
                "or drop --dense (it holds the whole volume in memory)"
            ) from None
        except KeyboardInterrupt:
            raise ShareError(f"interrupted: nothing was written to {out}") from None
        except OSError as exc:
            if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
                raise ShareError(
                    f"disk full (or file size limit) while writing the shares into {out}: "
                    f"{exc.strerror}; nothing was written"
                ) from None
            raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(msg.replace(str(tmp), str(out)))
    return 0


def _move_into_place(tmp: Path, out: Path) -> None:
    """Move every entry of ``tmp`` into ``out`` (replacing entries of the same name)."""
    if not out.exists():
        os.replace(tmp, out)
        return
    if not out.is_dir():
        raise ShareError(f"--output {out} exists and is not a folder")
    for item in sorted(tmp.iterdir()):
        target = out / item.name
        if target.is_dir() and not target.is_symlink():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            os.replace(target, old)
            os.replace(item, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(item, target)


def _public_json(args: argparse.Namespace, params: Any, shape: Any, spacing: Any,
                 origin: Any, vol: Any, extra: dict[str, Any]) -> str:  # fmt: skip
    public = {
        "volume_id": args.volume_id,
        "params": params.to_dict(),
        "shape_zyx": list(shape),
        "spacing": list(spacing),
        "origin": list(origin),
        "direction": None if vol.direction is None else [list(r) for r in vol.direction],
        "index_x_reversed": bool(vol.meta.get("index_x_reversed", False)),
        **extra,
        "note": "public parameters only: no colours, no randomness",
    }
    return json.dumps(public, indent=2) + "\n"


def _share_dense(args: argparse.Namespace, out: Path) -> str:
    """The whole-volume path: classify and share in memory, dense version-1 files."""
    from ..schemes import files as share_files
    from ..schemes import get_scheme, share_volume

    params = params_from_args(args)
    vol = load_from_args(args)
    scheme = get_scheme(params.scheme)
    rgba = (
        withhold_from_args(args, vol, classify_from_args(args, vol))
        if scheme.pre_classified
        else owner_input(args, vol, params)
    )
    name = scheme.display_name
    with progress_bar(f"share ({name} {params.k}-of-{params.n})") as update:
        shares = share_volume(rgba, params, volume_id=args.volume_id, progress=update)
    extra = {"format": {"wire_version": 1, "sparse": False}}
    (out / "params.json").write_text(
        _public_json(args, params, rgba.shape, rgba.spacing, rgba.origin, vol, extra)
    )
    with progress_bar("write share volumes") as update:
        for i, sv in enumerate(shares):
            share_files.write_volume(out / f"share_{sv.x}" / SHARE_FILE, sv)
            update((i + 1) / len(shares))
    return f"{params.describe()}: wrote {len(shares)} share folders and params.json to {out}"


def _slab_classifier(args: argparse.Namespace, volume: Any) -> Any:
    """The options' classification, slab by slab (as ``classify_from_args``)."""
    from ..classify import Highlight, SlabClassifier

    preset = args.preset or ("colour-coded" if "lesion_range" in volume.meta else "ct-bone")
    lesion = None if args.lesion_range is None else tuple(args.lesion_range)
    highlight = [Highlight.parse(h) for h in getattr(args, "highlight", [])]
    return SlabClassifier(
        volume,
        preset,
        shading=not args.no_shading,
        lesion_range=lesion,
        highlight=highlight,
        mapping=getattr(args, "mapping", "auto"),
    ), preset


def _share_streamed(args: argparse.Namespace, out: Path) -> str:
    """Read lazily, classify slab by slab, share and write brick by brick (sparse)."""
    from ..schemes import get_scheme
    from ..schemes.stream import (
        attenuation_slabs,
        classified_slabs,
        share_slabs,
    )

    params = params_from_args(args)
    scheme = get_scheme(params.scheme)
    b = args.brick_size
    vol = load_from_args(args, lazy=True)
    withheld: Any = None
    clipped = [0]
    if not scheme.pre_classified:
        slabs: Any = attenuation_slabs(
            vol, params, mapping=args.attenuation, hu_offset=args.hu_offset, brick_size=b,
            clipped=clipped,
        )  # fmt: skip
        shape, spacing, origin, what = vol.shape, vol.spacing, vol.origin, "attenuation"
    else:
        classifier, preset = _slab_classifier(args, vol)
        withheld = withheld_slabs_from_args(args, vol, classifier)
        if withheld is not None:  # --mask / --crop, slab by slab
            slabs = classified_slabs(withheld, b)
            shape, spacing, origin = withheld.shape, vol.spacing, withheld.origin
            what = f"{preset}, withheld"
        else:
            slabs = classified_slabs(classifier, b)
            shape, spacing, origin, what = vol.shape, vol.spacing, vol.origin, preset
    n = params.n
    paths = [out / f"share_{x}" / SHARE_FILE for x in range(1, n + 1)]
    for path in paths:
        path.parent.mkdir(parents=True, exist_ok=True)
    label = f"share ({scheme.display_name} {params.k}-of-{n}, {what}, bricks of {b})"
    with progress_bar(label) as update:
        res = share_slabs(
            slabs,
            params,
            shape=shape,
            outputs=paths,
            volume_id=args.volume_id,
            spacing=spacing,
            origin=origin,
            brick_size=b,
            sparse=not args.no_sparse,
            progress=update,
            workers=max(1, args.workers),
        )
    extra = {
        "format": {
            "wire_version": 2,
            "sparse": bool(res.present < res.grid.nbricks),
            "brick_size": b,
            "bricks": res.grid.nbricks,
            "bricks_present": res.present,
            "voxels_present": res.present_voxels,
            "voxels_nonzero_opacity": res.nonzero_voxels,
            "note": "brick occupancy is public: it follows from the opacity",
        }
    }
    (out / "params.json").write_text(_public_json(args, params, shape, spacing, origin, vol, extra))
    total = sum(res.file_bytes)
    if getattr(args, "profile", False):
        t = res.timings
        cpu = time.process_time()
        print(
            f"profile: total {t['total']:.2f} s wall, {cpu:.2f} s CPU (process); "
            f"read + classify {t['slabs']:.2f} s (its own thread), share + encode "
            f"{t['share_encode']:.2f} s (summed over {max(1, args.workers)} workers), write "
            f"{t['write']:.2f} s, close + fsync {t['close']:.2f} s",
            file=sys.stderr,
        )
    if withheld is not None and not getattr(args, "quiet", False):
        print(
            f"withheld: {withheld.cut_voxels} voxels cut away, {withheld.masked} visible "
            f"voxels masked inside the box, {res.nonzero_voxels} visible voxels shared"
        )
    if clipped[0]:
        print(f"note: {clipped[0]} voxels had μ above mu_max and were clipped", file=sys.stderr)
    return (
        f"{params.describe()}: wrote {n} share folders and params.json to {out} "
        f"({res.present} of {res.grid.nbricks} bricks present, "
        f"{res.present_voxels} voxels, {total / n / 2**20:.1f} MiB per share)"
    )


def _share_path(arg: str) -> Path:
    p = Path(arg)
    return p / SHARE_FILE if p.is_dir() else p


def refuse_share_png(path: str) -> None:
    """``--png`` must name a PNG (the picture of a share image)."""
    from ._common import UsageError

    if Path(path).suffix.lower() != ".png":
        raise UsageError(f"--png {path}: give a .png file name")


def _public_direction(share_file: Path) -> list[list[float]] | None:
    """The volume's orientation ``D`` from the ``params.json`` that ``share`` wrote beside
    the share folders (public geometry), or None (orientation unknown)."""
    meta = share_file.parent.parent / "params.json"
    if not meta.is_file():
        return None
    try:
        d = json.loads(meta.read_text()).get("direction")
    except (ValueError, AttributeError):
        return None
    return d if isinstance(d, list) else None


def _public_x_reversed(share_file: Path) -> bool:
    """Whether ``share`` reversed the file's index x to make it right-handed (the
    ``index_x_reversed`` flag of ``params.json``; False when absent)."""
    meta = share_file.parent.parent / "params.json"
    try:
        return bool(json.loads(meta.read_text()).get("index_x_reversed", False))
    except (OSError, ValueError, AttributeError):
        return False


def cmd_render_share(args: argparse.Namespace) -> int:
    from ..render import Geometry
    from ..schemes import files as share_files
    from ..schemes import get_scheme, render_share

    refuse_image_extension(args.output)
    if args.png:
        refuse_share_png(args.png)
    from ..render.patient import PatientFrame

    parse_view_controls(args)  # malformed or empty bounds: refused before reading anything
    path_in = _share_path(args.share)
    sv = share_files.read_volume(path_in)
    direction = _public_direction(path_in)
    cam = camera_from_args(
        args,
        Geometry(sv.shape, sv.spacing, sv.origin),
        direction=direction,
        alpha=sv.alpha if get_scheme(sv.params.scheme).pre_classified else None,
    )
    opts = options_from_args(
        args,
        frame=PatientFrame(sv.shape, sv.spacing, sv.origin, direction),
        x_reversed=_public_x_reversed(path_in),
    )
    with Timer() as t:
        im = render_share(sv, cam, step=args.step, with_opacity=not args.no_opacity, options=opts)
    path = share_files.write_image(args.output, im, with_opacity=not args.no_opacity)
    if args.png:
        from ..render import save_png
        from ..schemes.preview import share_preview

        save_png(args.png, share_preview(im))
    print(
        f"share {sv.x} ({get_scheme(sv.params.scheme).display_name}): rendered "
        f"{cam.width}x{cam.height} in "
        f"{t.ms:.0f} ms -> {path} ({path.stat().st_size} bytes)"
    )
    return 0


def cmd_recover(args: argparse.Namespace) -> int:
    from ..schemes import XRayRecovery, recover
    from ..schemes import files as share_files

    check_image_path(args)
    images = [share_files.read_image(p) for p in args.images]
    with Timer() as t:  # IncompatibleShares (other volume, sharing or view): exit 2, no PNG
        res = recover(images, verify=not args.no_verify, correct=args.correct)
    k = res.guarantee.k
    required = required_level(args, checked=not args.no_verify and len(images) > k)
    write = should_write(res, args, required)
    if not write:
        print(f"recovered in {t.ms:.1f} ms (not written)")
    else:
        rgb = res.rgb
        if isinstance(res, XRayRecovery):
            rgb = xray_picture(args, res.ray_sum)
        out = write_image(args, rgb, res.alpha)
        print(f"recovered in {t.ms:.1f} ms -> {out}")
    print(res.summary())
    for x, c in res.wrong.items():
        print(f"  share {x}: {c} wrong value(s)")
    return report_guarantee(res, required=required, wrote=write)
