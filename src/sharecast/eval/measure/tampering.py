"""Section 3 — tampering (paper Fig. 9): one, two and all share images altered, and none;
the paper's k-subset comparison beside sharecast's verified recovery from all n.

sharecast's recovery here uses the largest correction radius ⌊(n − k)/2⌋ (``correct=``),
an explicit assumption that at most that many datacenters are faulty, to show what the
Reed–Solomon / residual structure can correct; its summary states the assumption.  The
client's default is the coalition-safe radius (:func:`sharecast.schemes.safe_correction`),
which for (3, 5) only detects.
"""

from __future__ import annotations

from collections.abc import Sequence

from ...schemes import SCHEMES, Recovery, ShareImage, recover
from ..context import Context
from ..datasets import Dataset
from ..metrics import compare_images
from ..results import TamperCase, Tampering, Verdict
from ..tamper import central_region, consistent_shift, randomize, subset_recoveries

CASES = ("none", "one", "two", "all")
#: colour offset of the consistent (homomorphic) attack: a green tint
DELTA = (0, 60, 0)


def _cases(imgs: Sequence[ShareImage], region: tuple[slice, slice]) -> dict[str, list[ShareImage]]:
    return {
        "none": list(imgs),
        "one": [randomize(imgs[0], region)] + list(imgs[1:]),
        "two": [randomize(imgs[0], region), randomize(imgs[1], region)] + list(imgs[2:]),
        "all": consistent_shift(imgs, region, DELTA),
    }


def verdict_text(tampered: bool, verified: bool, named: Sequence[int]) -> str:
    """sharecast's verdict in words: verified, corrected (naming), detected (naming)."""
    if not tampered:
        return "verified" if verified else "not verified"
    if verified:
        return f"corrected, named {list(named)}"
    who = f", named {list(named)}" if named else ", not attributed"
    return f"detected{who}"


def _verdict(r: Recovery) -> Verdict:
    named = tuple(int(x) for x in r.named)
    return Verdict(
        tampered=bool(r.tampered),
        verified=bool(r.verified),
        corrected=bool(r.corrected),
        named=named,
        unresolved=int(r.unresolved),
        summary=r.summary(),
        verdict=verdict_text(r.tampered, r.verified or r.corrected, named),
    )


def tampering(ctx: Context, ds: Dataset) -> Tampering:
    cam = ds.camera(ctx.config.size)
    plain = ds.plain(cam)
    h, w = plain.rgb.shape[:2]
    region = central_region(h, w)
    out: dict[str, dict[str, TamperCase]] = {}
    with ctx.rep.step(f"{ds.name}: tampering (Fig. 9)", total=len(SCHEMES) * len(CASES)) as tick:
        for s in SCHEMES:
            per = out.setdefault(s, {})
            for case, case_imgs in _cases(ctx.share_images[s], region).items():
                cmp = subset_recoveries(case_imgs)
                k = case_imgs[0].params.k
                r = recover(case_imgs, verify=True, correct=(len(case_imgs) - k) // 2)
                per[case] = TamperCase(
                    subsets=len(cmp.subsets),
                    distinct_images=cmp.distinct,
                    detected_by_subsets=cmp.detected,
                    first_subset=tuple(cmp.subsets[0]),
                    first_subset_quality=compare_images(cmp.first_rgb, plain.rgb, plain.alpha),
                    sharecast=_verdict(r),
                    sharecast_quality=compare_images(r.rgb, plain.rgb, plain.alpha),
                )
                ctx.images[f"tamper/{s}/{case}/subset"] = cmp.first_rgb
                ctx.images[f"tamper/{s}/{case}/sharecast"] = r.rgb
                tick()
    rows, cols = region
    return Tampering(
        dataset=ds.label,
        view=ds.view_text(ctx.config.size),
        delta=DELTA,
        region=(int(rows.start), int(rows.stop), int(cols.start), int(cols.stop)),
        schemes=out,
    )
