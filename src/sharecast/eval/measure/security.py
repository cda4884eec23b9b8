"""Section 6 — security (paper 7.1), measured with :mod:`sharecast.eval.security`.

On the head: SR-MPVR share uniformity (χ²), the leakage of one share of each scheme
(mutual information against a permutation baseline, the exact value, the best guess), the
paper's T of eq. 20 for SR-MSSS (checked against brute-force counts here, on small cases),
the two-datacenter SR-RSS attack ((3, 4, 5) → (3, 3, 5)) and what one datacenter sees of
the opacity — the same for every scheme.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...classify import RGBAVolume
from ...render import over_background, render
from ..context import Context
from ..datasets import Dataset
from ..results import BruteForceChecks, Security

#: brute-force checks: eq. 20 for every share value below this, k = 2, 3, x = 1..5
EQ20_SHARES = 120
#: (k, coefficient range, secret_max) of the brute-force check of the guessing figures
GUESS_CASES: tuple[tuple[int, tuple[int, int], int], ...] = (
    (2, (0, 15), 15),
    (2, (3, 9), 15),
    (3, (0, 5), 7),
    (3, (2, 6), 7),
)
#: progress steps of :func:`security`
STEPS = 2


def brute_force_checks() -> BruteForceChecks:
    """eq. 20 (closed form) against its printed sum and an enumeration, and the exact
    guessing figures against full enumeration, on small cases."""
    from ..guessing import eq20_count_bruteforce, eq20_count_literal
    from ..security import eq20_count, msss_guess_count, msss_guess_count_bruteforce

    n_eq, bad_eq = 0, []
    for k in (2, 3):
        for x in range(1, 6):
            for f in range(EQ20_SHARES):
                t = eq20_count(f, x, k)
                ok = t == eq20_count_bruteforce(f, x, k)
                if k == 3:
                    ok = ok and t == eq20_count_literal(f, x)
                n_eq += 1
                if not ok:
                    bad_eq.append((k, x, f))
    n_g, bad_g = 0, []
    for k, rng, smax in GUESS_CASES:
        for x in range(1, 6):
            a = dataclasses.asdict(msss_guess_count(k, rng, x=x, secret_max=smax))
            b = dataclasses.asdict(msss_guess_count_bruteforce(k, rng, x=x, secret_max=smax))
            n_g += 1
            same = all(
                abs(a[key] - b[key]) <= 1e-12 if isinstance(a[key], float) else a[key] == b[key]
                for key in a
            )
            if not same:
                bad_g.append((k, rng, x))
    return BruteForceChecks(n_eq, tuple(bad_eq), n_g, tuple(bad_g), EQ20_SHARES, GUESS_CASES)


def security(ctx: Context, ds: Dataset) -> Security:
    from ..security import measure_security

    cfg = ctx.config
    cam = ds.camera(cfg.size)
    with ctx.rep.step(
        f"{ds.name}: security — leakage of one share, eq. 20 table, two-datacenter SR-RSS attack"
    ):
        m = measure_security(
            ds.rgba,
            camera=cam,
            max_voxels=cfg.security_voxels,
            permutations=cfg.security_permutations,
        )
    with ctx.rep.step(
        f"{ds.name}: security — brute-force checks, opacity view, attack images",
        total=2 + len(m.attack_guess),
    ) as tick:
        checks = brute_force_checks()
        tick()
        # what one datacenter sees: the opacity of its share image, in every scheme
        ops = [imgs[0].opacity for imgs in ctx.share_images.values()]
        if not ops or any(o is None for o in ops):
            raise ValueError("the share images of the security section carry no opacity")
        first = ops[0]
        assert first is not None
        plain = ds.plain(cam)
        plain_op = np.clip(np.floor(plain.alpha * 255.0 + 0.5), 0, 255).astype(np.uint8)
        identical = bool(all(o is not None and np.array_equal(o, first) for o in ops))
        equals_plain = bool(np.array_equal(first, plain_op))
        ctx.images["security/opacity"] = np.repeat(first[..., None], 3, axis=-1)
        ctx.images["security/plain"] = over_background(plain.rgb, plain.alpha, "black")
        tick()
        for (xi, xj), guess in m.attack_guess.items():
            vol = RGBAVolume(
                np.ascontiguousarray(guess), ds.rgba.alpha, ds.rgba.spacing, ds.rgba.origin
            )
            img = render(vol, cam, prepared=ds.prepared)
            ctx.images[f"security/attack/{xi},{xj}"] = over_background(img.rgb, img.alpha, "black")
            tick()
    return Security(
        dataset=ds.label,
        view=ds.view_text(cfg.size),
        numbers=m.numbers,
        checks=checks,
        opacity_images_identical=identical,
        opacity_equals_plain=equals_plain,
    )
