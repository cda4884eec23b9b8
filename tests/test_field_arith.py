"""GF(q) arithmetic against Python's big integers (an independent, exact implementation).

Moduli: tiny primes, 2^31 - 1, the SR-MPVR default 2 560 000 000 013 (where a·b does not fit
int64, so the engine's ``mulmod`` needs its 128-bit product), the Mersenne prime 2^61 - 1 and
2^62 - 57, the largest prime below 2^62.
"""

from __future__ import annotations

import random

import numpy as np
import pytest

from sharecast.field import addmod, mulmod, mulmod_shoup, shoup_precompute
from sharecast.field._bounds import product_fits_int64
from sharecast.field._modarith import (
    MAX_MODULUS,
    addmod_array,
    invmod,
    invmod_array,
    mulhi64,
    mulmod_array,
    mulmod_const_array,
    negmod,
    powmod,
    powmod_array,
    submod,
    submod_array,
)

DEFAULT_Q = 2_560_000_000_013
PRIMES = [2, 3, 257, 65537, 2**31 - 1, DEFAULT_Q, 2**61 - 1, 2**62 - 57]


def operands(q: int, n: int, seed: int) -> list[int]:
    rnd = random.Random(seed)
    edge = [0, 1, 2, q - 1, q - 2, q // 2, (q + 1) // 2]
    return [v % q for v in edge] + [rnd.randrange(q) for _ in range(n)]


@pytest.mark.parametrize("q", PRIMES)
def test_scalar_ops_match_python_ints(q: int) -> None:
    ops = operands(q, 120, seed=q % 1000)
    for a in ops:
        for b in ops[:25]:
            assert mulmod(a, b, q) == a * b % q, (a, b, q)
            assert addmod(a, b, q) == (a + b) % q
            assert submod(a, b, q) == (a - b) % q
            assert mulmod_shoup(a, b, np.uint64(shoup_precompute(b, q)), q) == a * b % q
        assert negmod(a, q) == (-a) % q


@pytest.mark.parametrize("q", PRIMES)
def test_pow_and_inverse(q: int) -> None:
    for a in operands(q, 40, seed=7):
        for e in (0, 1, 2, 3, q - 2, q - 1, 12345):
            assert powmod(a, e, q) == pow(a, e, q)
        if a % q:
            inv = invmod(a, q)
            assert 0 <= inv < q and inv * a % q == 1
    with pytest.raises(ZeroDivisionError):
        invmod(0, q)
    with pytest.raises(ZeroDivisionError):
        invmod(q, q)


def test_mulmod_reduces_operands_outside_the_field() -> None:
    q = DEFAULT_Q
    for a, b in [(-1, -1), (q, 5), (-(q + 3), q * 3 + 7), (2**63 - 1, 2**63 - 1), (-(2**62), 3)]:
        assert mulmod(a, b, q) == a * b % q


@pytest.mark.parametrize("bits", [32, 40, 42, 48, 53, 56, 60, 61, 62])
def test_wide_products_every_bit_length(bits: int) -> None:
    """Products that do not fit int64, for moduli of every size up to 2^62, in the engine's
    array kernel (the 128-bit product) and the scalar (any odd q works: the reduction does
    not need primality)."""
    rnd = random.Random(bits)
    for _ in range(5):
        q = rnd.randrange(2 ** (bits - 1), 2**bits) | 1
        if q >= MAX_MODULUS:
            q = MAX_MODULUS - 1
        pairs = [(q - 1, q - 1), (q - 1, 1), (0, q - 1)] + [
            (rnd.randrange(q), rnd.randrange(q)) for _ in range(200)
        ]
        a = np.array([x for x, _ in pairs], dtype=np.int64)
        b = np.array([y for _, y in pairs], dtype=np.int64)
        want = [x * y % q for x, y in pairs]
        assert mulmod_array(a, b, q).tolist() == want
        assert [mulmod(x, y, q) for x, y in pairs] == want


def test_fast_path_boundary() -> None:
    """a·b just below and just above 2^63: both answers exact."""
    q = 2**62 - 57
    a = 3037000499  # a^2 = 9223372030926249001 < 2^63 - 1
    assert product_fits_int64(a, a) and not product_fits_int64(a + 1, a + 1)
    for x, y in [(a, a), (a + 1, a + 1), (2**31, 2**32 - 1), (2**31, 2**32), (2**32, 2**31)]:
        assert mulmod(x, y, q) == x * y % q


def test_mulhi64_against_python() -> None:
    rnd = random.Random(3)
    vals = [0, 1, 2**32 - 1, 2**32, 2**63, 2**64 - 1] + [rnd.getrandbits(64) for _ in range(300)]
    for a in vals:
        for b in vals[:20]:
            assert int(mulhi64(np.uint64(a), np.uint64(b))) == (a * b) >> 64


def test_shoup_precompute_known_values() -> None:
    q = DEFAULT_Q
    assert shoup_precompute(0, q) == 0
    assert shoup_precompute(1, q) == 2**64 // q
    assert shoup_precompute(q - 1, q) == ((q - 1) << 64) // q < 2**64


@pytest.mark.parametrize("q", [257, DEFAULT_Q, 2**62 - 57])
def test_array_versions(q: int) -> None:
    a = np.array(operands(q, 300, seed=1), dtype=np.int64)
    b = a[::-1].copy()
    pa, pb = [int(v) for v in a], [int(v) for v in b]
    pairs = list(zip(pa, pb, strict=True))
    np.testing.assert_array_equal(mulmod_array(a, b, q), [x * y % q for x, y in pairs])
    np.testing.assert_array_equal(addmod_array(a, b, q), [(x + y) % q for x, y in pairs])
    np.testing.assert_array_equal(submod_array(a, b, q), [(x - y) % q for x, y in pairs])
    np.testing.assert_array_equal(powmod_array(a, 5, q), [pow(x, 5, q) for x in pa])
    nz = a[a != 0]
    np.testing.assert_array_equal((invmod_array(nz, q).astype(object) * nz.astype(object)) % q, 1)
    c = q - 3
    np.testing.assert_array_equal(mulmod_const_array(a, c, q), [x * c % q for x in pa])
    # broadcasting and shape
    m = mulmod_array(a.reshape(-1, 1)[:4], b[:3].reshape(1, 3), q)
    assert m.shape == (4, 3) and m[2, 1] == pa[2] * pb[1] % q


def test_array_input_validation() -> None:
    with pytest.raises(ValueError):
        mulmod_array([1, 2], [3, 4], 2**62)
    with pytest.raises(ValueError):
        mulmod_array([1], [1], 1)
    with pytest.raises(TypeError):
        mulmod_array([1.5], [1], 7)
    with pytest.raises(ValueError):
        mulmod_const_array([0, 7], 3, 7)  # 7 is not an element of GF(7)
    with pytest.raises(ZeroDivisionError):
        invmod_array([1, 0], 7)


def test_array_kernels_refuse_bad_buffers() -> None:
    """The engine's boundary: the kernels check dtype, contiguity and sizes themselves."""
    from sharecast.engine import _numeric

    a = np.arange(8, dtype=np.int64)
    out = np.empty(8, dtype=np.int64)
    with pytest.raises(ValueError):
        _numeric.mulmod_flat(a, a[:4], 7, out)  # sizes differ
    with pytest.raises(ValueError):
        _numeric.mulmod_flat(a.astype(np.int32), a, 7, out)  # dtype
    with pytest.raises(ValueError):
        _numeric.mulmod_flat(a[::2], a[::2], 7, out[:4])  # not contiguous
    with pytest.raises(ValueError):
        _numeric.mulmod_flat(a, a, 7, np.empty(8, dtype=np.int64)[::-1])
    ro = np.empty(8, dtype=np.int64)
    ro.flags.writeable = False
    with pytest.raises(ValueError):
        _numeric.mulmod_flat(a, a, 7, ro)  # read-only output
    with pytest.raises(ValueError):
        _numeric.mulmod_flat(a, a, 2**62, out)  # modulus out of range
