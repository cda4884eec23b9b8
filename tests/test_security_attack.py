"""The two-datacenter attack on SR-RSS (paper §7.1.1: (3, 4, 5) → (3, 3, 5)), and what one
datacenter sees of the opacity."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_file

from sharecast.classify import RGBAVolume, classify
from sharecast.eval.attacks import equal_value_components, rss_candidates, rss_two_share_attack
from sharecast.eval.security import opacity_view
from sharecast.render import orbit, render
from sharecast.schemes import default_params, share_volume
from sharecast.sharing._ramp import rss_split
from sharecast.volume import load_volume, shepp_logan_phantom

A0 = (0, 26010)


def _reference(fi, fj, xs, a0=A0):
    """All (R, G, B) with F'(x_i), F'(x_j) both reachable by one a_0 in range: enumerate
    (G, B), take R from F'(x_j) − F'(x_i), check a_0 directly (no derived interval)."""
    xi, xj = xs
    g, b = np.meshgrid(np.arange(256), np.arange(256), indexing="ij")
    g, b = g.ravel(), b.ravel()
    num = fj - fi - g * (xj**2 - xi**2) - b * (xj**3 - xi**3)
    ok = num % (xj - xi) == 0
    r = num // (xj - xi)
    ok &= (r >= 0) & (r <= 255)
    a0i = fi - (r * xi + g * xi**2 + b * xi**3)
    ok &= (a0i >= a0[0]) & (a0i <= a0[1])
    return np.stack([r[ok], g[ok], b[ok]], axis=1)


def _shares(rgb: np.ndarray) -> np.ndarray:
    """(5, ...) SR-RSS shares of colours (..., 3)."""
    return rss_split(rgb).astype(np.int64)


@pytest.mark.parametrize("xs", [(1, 2), (2, 5), (4, 5)])
def test_candidates_match_enumeration(xs):
    rng = np.random.default_rng(1)
    cols = rng.integers(0, 256, (12, 3)).astype(np.uint8)
    cols[0], cols[1], cols[2] = (0, 0, 0), (255, 255, 255), (3, 250, 1)
    sh = _shares(cols)
    fi, fj = sh[xs[0] - 1], sh[xs[1] - 1]
    xi, xj = xs
    e = (fj - fi) // (xj - xi)
    xij = xi * xj
    ulo = -((-(A0[0] - fi + xi * e)) // xij)
    uhi = (A0[1] - fi + xi * e) // xij
    count, guess, cmin, cmax = rss_candidates(e, ulo, uhi, xs=xs)
    for v in range(cols.shape[0]):
        ref = _reference(int(fi[v]), int(fj[v]), xs)
        assert count[v] == len(ref), v
        assert any((ref == cols[v]).all(axis=1))  # the truth is always a candidate
        assert np.array_equal(cmin[v], ref.min(axis=0)) and np.array_equal(cmax[v], ref.max(0))
        centroid = ref.mean(axis=0)
        d = ((ref - centroid) ** 2).sum(axis=1)
        assert any((ref == guess[v]).all(axis=1))
        assert ((guess[v] - centroid) ** 2).sum() == pytest.approx(d.min())
    assert count[0] == 1 and count[1] == 1  # black and white: no secret left (§6.4.1)


def test_components():
    v = np.array([[[1, 1, 2], [3, 1, 2], [3, 3, 9]]])
    lab = equal_value_components(v)
    assert lab[0, 0, 0] == lab[0, 0, 1] == lab[0, 1, 1]
    assert lab[0, 0, 2] == lab[0, 1, 2] and lab[0, 1, 0] == lab[0, 2, 0] == lab[0, 2, 1]
    assert len(np.unique(lab)) == 4
    # 26-connectivity: diagonal neighbours across planes join
    d = np.zeros((2, 2, 2), int)
    d[0, 0, 0] = d[1, 1, 1] = 5
    lab = equal_value_components(d)
    assert lab[0, 0, 0] == lab[1, 1, 1] and len(np.unique(lab)) == 2


def test_black_and_white_voxels_are_recovered_exactly():
    """Predicted rate: at least the fraction of black and white voxels is recovered with
    certainty from two shares, whatever a_0 (E = 0 or E = 255(1 + s + t) has one solution)."""
    rng = np.random.default_rng(7)
    shape = (10, 12, 14)
    rgb = rng.integers(0, 256, shape + (3,)).astype(np.uint8)
    pick = rng.random(shape)
    rgb[pick < 0.2] = 0
    rgb[(pick >= 0.2) & (pick < 0.3)] = 255
    sh = _shares(rgb)
    extreme = float(np.mean(pick < 0.3))
    for xs in [(1, 2), (3, 5)]:
        res = rss_two_share_attack(sh[xs[0] - 1], sh[xs[1] - 1], xs=xs, rgb=rgb, coherence=False)
        assert res.truth_consistent == 1.0
        assert res.certain >= extreme and res.exact >= extreme
        assert res.exact < extreme + 0.02  # random colours are not guessed
        assert np.array_equal(res.guess[pick < 0.2], np.zeros(((pick < 0.2).sum(), 3)))


def test_constant_colour_region_pins_u_to_a_line():
    """One colour everywhere: the component of equal E spans the volume, the a_0 intervals of
    its 24³ voxels intersect to the true u = G + sB, and the candidates are the lattice line
    (R, G, B) + m (x_i x_j, −s, 1) in the cube. For (100, 50, 30) and xs = (4, 5): direction
    (20, −9, 1), m ∈ [−5, 5] → 11 colours (hand count; a miss needs no a_0 within 20 of an
    end of the range in 13824 draws, probability < 1e-4)."""
    shape = (24, 24, 24)
    rgb = np.empty(shape + (3,), np.uint8)
    rgb[...] = (100, 50, 30)
    sh = _shares(rgb)
    loose = rss_two_share_attack(sh[3], sh[4], xs=(4, 5), rgb=rgb, coherence=False)
    tight = rss_two_share_attack(sh[3], sh[4], xs=(4, 5), rgb=rgb, coherence=True)
    assert loose.median_candidates > 100
    assert tight.median_candidates == 11 and tight.truth_consistent == 1.0
    assert tight.mean_log2_candidates == pytest.approx(np.log2(11))
    # the guess is the middle of the line, m = 0: the colour itself
    assert tight.exact == 1.0


def test_palette_prior_recovers_grey_volumes():
    """§6.4.1: a grey image is not hidden. E = (1 + s + t)·c for grey c, so an adversary who
    assumes grey colours recovers every voxel exactly from two shares."""
    rng = np.random.default_rng(3)
    c = rng.integers(0, 256, (8, 9, 10)).astype(np.uint8)
    rgb = np.repeat(c[..., None], 3, axis=-1)
    sh = _shares(rgb)
    greys = np.repeat(np.arange(256, dtype=np.uint8)[:, None], 3, axis=1)
    res = rss_two_share_attack(sh[0], sh[1], xs=(1, 2), rgb=rgb, coherence=False, palette=greys)
    assert res.exact == 1.0
    blind = rss_two_share_attack(sh[0], sh[1], xs=(1, 2), rgb=rgb, coherence=False)
    assert blind.exact < 0.1


def test_attack_on_classified_volume():
    """ironprot, CT bone, the visible voxels: coherence shrinks what is left to guess, and
    a palette of the colours in use recovers most of them."""
    rgba = classify(load_volume(data_file("ironprot", "ironprot_68x68x68_uint8.raw")), "ct-bone")
    sub = RGBAVolume(
        np.ascontiguousarray(rgba.rgb[10:50, 10:50, 10:50]),
        np.ascontiguousarray(rgba.alpha[10:50, 10:50, 10:50]),
    )
    shares = share_volume(sub, default_params("rss"))
    vis = sub.alpha > 0
    every = [
        rss_two_share_attack(
            shares[3].values, shares[4].values, xs=(4, 5), rgb=sub.rgb, coherence=coh
        )
        for coh in (False, True)
    ]
    assert every[0].truth_consistent == 1.0 and every[1].truth_consistent > 0.99
    assert every[1].mean_log2_candidates < every[0].mean_log2_candidates - 1
    assert every[0].mean_log2_candidates < 12  # of 24 bits before the attack
    u, cnt = np.unique(sub.rgb[vis], axis=0, return_counts=True)
    pal = rss_two_share_attack(
        shares[3].values,
        shares[4].values,
        xs=(4, 5),
        rgb=sub.rgb,
        mask=vis,
        palette=u,
        palette_weights=cnt,
    )
    assert pal.exact > 0.5
    with pytest.raises(ValueError, match="divisible"):
        rss_two_share_attack(
            shares[2].values, shares[4].values.astype(np.int64) + 1, xs=(3, 5), rgb=sub.rgb
        )


def test_opacity_view_is_the_same_for_every_scheme():
    rgba = classify(shepp_logan_phantom(24), "colour-coded")
    cam = orbit(
        rgba.shape, rgba.spacing, rgba.origin, azimuth=40, elevation=10, width=32, height=24
    )
    plain = render(rgba, cam)
    views = []
    for scheme in ("mpvr", "msss", "rss"):
        sv = share_volume(rgba, default_params(scheme))[1]
        views.append(opacity_view(sv, camera=cam))
    for v in views:
        assert np.array_equal(v.image, views[0].image)
        assert v.nonzero_fraction == pytest.approx(float(np.mean(rgba.alpha > 0)))
    assert np.allclose(views[0].image, plain.alpha, atol=1e-12)
    assert views[0].image.shape == (24, 32) and views[0].image.max() > 0.5
    assert opacity_view(rgba, camera=cam).opaque_fraction == views[0].opaque_fraction
