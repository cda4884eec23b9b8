"""Packed SR-MPVR share values (three values below 2^42 in two int64 words) and the ray
loop's packed arithmetic: the packing against Python's own 128-bit integers, and share
images of a packed pool bit-identical to the unpacked pool on both arithmetic paths."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sharecast.field import choose_q, mpvr_fast_path_ok
from sharecast.render import Geometry, orbit, render_mod_q
from sharecast.render.bricks import bricked
from sharecast.render.packing import PackedShares, pack, packable, unpack
from sharecast.schemes.mpvr import DEFAULT_Q

V42 = st.integers(0, (1 << 42) - 1)


def _words_by_bigint(c0: int, c1: int, c2: int) -> tuple[int, int]:
    """The packing as one 128-bit Python integer c0 + c1·2^42 + c2·2^84, split into its
    low and high 64 bits, each read as a two's-complement int64."""
    w = c0 + (c1 << 42) + (c2 << 84)
    lo, hi = w & ((1 << 64) - 1), w >> 64

    def signed(u: int) -> int:
        return u - (1 << 64) if u >= 1 << 63 else u

    return signed(lo), signed(hi)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(V42, V42, V42), min_size=1, max_size=20))
def test_pack_is_the_128_bit_integer_and_unpack_inverts_it(triples):
    v = np.array(triples, dtype=np.int64)
    words = pack(v)
    assert words.dtype == np.int64 and words.shape == (len(triples), 2)
    assert [tuple(int(x) for x in w) for w in words] == [_words_by_bigint(*t) for t in triples]
    assert np.array_equal(unpack(words), v)


def test_pack_refuses_values_outside_42_bits_and_other_channel_counts():
    with pytest.raises(ValueError, match="2\\^42"):
        pack(np.array([[0, 1 << 42, 0]]))
    with pytest.raises(ValueError, match="2\\^42"):
        pack(np.array([[-1, 0, 0]]))
    with pytest.raises(ValueError, match="3"):
        pack(np.zeros((4, 2), np.int64))
    assert packable(DEFAULT_Q, 3) and packable(1 << 42, 3)
    assert not packable((1 << 42) + 1, 3) and not packable(DEFAULT_Q, 1)


def _volume(q: int):
    rng = np.random.default_rng(7)
    shape = (36, 40, 44)
    z, y, x = np.indices(shape)
    r2 = (z - 18) ** 2 + (y - 20) ** 2 + (x - 22) ** 2
    u8 = np.where(r2 < 13**2, (r2 % 200) + 20, 0).astype(np.uint8)
    u8[r2 < 4**2] = 255  # an opaque core: rays terminate
    alpha = u8.astype(np.float32) / np.float32(255)
    values = rng.integers(0, q, size=shape + (3,), dtype=np.int64)
    return values, alpha, Geometry(shape, (1.0, 0.9, 1.2))


@pytest.mark.parametrize(("d", "f"), [(4, 6), (7, 3)])
@pytest.mark.parametrize("size", [8, 16])
def test_packed_pool_renders_the_same_share_image(d, f, size):
    """(4, 6): the default q and the fused int64 path; (7, 3): a q below 2^42 whose int64
    products are not proven, so every product goes through ``mulmod``."""
    q = DEFAULT_Q if (d, f) == (4, 6) else choose_q(d, f)
    assert packable(q, 3)
    assert mpvr_fast_path_ok(q, d, f) == ((d, f) == (4, 6))
    values, alpha, geom = _volume(q)
    plain, prep = bricked(values, alpha, geom, size=size)
    packed, prep_p = bricked(values, alpha, geom, size=size, packed=True)
    assert isinstance(packed, PackedShares) and packed.shape == (plain.shape[0], 2)
    assert packed.nbytes * 3 == plain.nbytes * 2
    for az, el, proj in ((20.0, 10.0, "perspective"), (200.0, -40.0, "parallel")):
        cam = orbit(geom.shape, geom.spacing, geom.origin, azimuth=az, elevation=el,
                    width=40, height=32, projection=proj)  # fmt: skip
        want_c, want_a = render_mod_q(plain, prep, cam, q=q, d=d, f=f)
        got_c, got_a = render_mod_q(packed, prep_p, cam, q=q, d=d, f=f)
        assert want_c.any() and (want_c < q).all()
        assert np.array_equal(got_c, want_c) and np.array_equal(got_a, want_a)


def test_packed_pool_with_a_larger_q_is_refused():
    values, alpha, geom = _volume(DEFAULT_Q)
    packed, prep = bricked(values, alpha, geom, size=16, packed=True)
    cam = orbit(geom.shape, geom.spacing, geom.origin, width=8, height=8)
    q = choose_q(5, 6)  # above 2^42
    with pytest.raises(ValueError, match="2\\^42"):
        render_mod_q(packed, prep, cam, q=q, d=5, f=6)
    with pytest.raises(ValueError, match="3 channels"):
        bricked(values[..., :1], alpha, geom, size=16, packed=True)
