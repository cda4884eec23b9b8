"""sharecast.field: prime-field arithmetic for Shamir sharing and the fixed-point renderer.

Elements of GF(q) are int64 in [0, q) for a prime q < 2^62. The scalar functions below are
plain Python on Python ints, the exact statement of what the compiled kernels
(``sharecast.engine``, ``csrc/field.hpp`` and ``csrc/numeric/``) compute; the array
versions run in the engine or in numpy. Nothing is compiled when a process starts. Public
API:

Scalar arithmetic in GF(q) (``_modarith``; exact products, never an overflow):

* :func:`addmod`, :func:`mulmod` — (a + b) mod q, a·b mod q;
* :func:`shoup_precompute`, :func:`mulmod_shoup` — a·c mod q for a fixed constant c
  (Shoup's precomputed quotient; Lagrange coefficients, share numbers);
* :func:`check_modulus` — validate 2 ≤ q < 2^62.

Division-free reductions from a float64 quotient (``_floatmod``; the kernels' int64
semantics, scalar):

* :func:`reduce_float` — x mod q for 0 ≤ x < 2^63, q < :data:`FLOAT_REDUCE_LIMIT` (2^52);
* :func:`mulmod_float` — a·c mod q given c/q, q < :data:`FLOAT_MULMOD_LIMIT` (2^50);
* :func:`mulred_float` — x·c mod q for an unreduced x < 2^63 given c/q, while x·c/q <
  :data:`FLOAT_QUOTIENT_LIMIT` (2^50).

SR-MPVR parameters and bounds (``_bounds``; paper §5, eqs. 13–15, Theorem 1):

* :data:`DEFAULT_D`, :data:`DEFAULT_F`, :data:`DEFAULT_EPS_MAX` — d = 4, f = 6, ε_max = 1;
* :func:`choose_q` — the smallest prime q > (255 + ε_max)·10^(d+f);
* :func:`mpvr_max_scaled_colour` — ⌊(255 + ε_max)·10^(d+f)⌋, the largest honest C';
* :func:`max_samples_eq15` — the largest sample count with eq. 15's |ε| below ε_max;
* :func:`mpvr_fast_path_ok` — whether the share renderer's int64 products cannot overflow;
* :func:`mpvr_fused_ok` — whether its one-reduction sample step (:func:`mulred_float`) is
  exact.

Primes and randomness:

* :func:`is_prime` — deterministic Miller–Rabin (``_primes``);
* :func:`uniform_below`, :func:`uniform_mod_q`, :func:`uniform_int_range` — exactly uniform
  integers from ``os.urandom`` by rejection sampling (``_random``; the word assembly and
  acceptance test compiled in the engine, the bytes from the CSPRNG); ``_random`` also holds
  the coefficient sources of sharing: ``SystemRandomness`` (ChaCha20 keyed from
  ``os.urandom``, the same rejection sampling) and the test-only ``SeededRandomness``.

Further helpers (array versions ``*_array``, ``powmod``/``invmod``, ``next_prime``,
``epsilon_bound``, ``max_samples_theorem1`` …) live in the private modules named above.
"""

from ._bounds import (
    DEFAULT_D,
    DEFAULT_EPS_MAX,
    DEFAULT_F,
    choose_q,
    max_samples_eq15,
    mpvr_fast_path_ok,
    mpvr_fused_ok,
    mpvr_max_scaled_colour,
)
from ._floatmod import (
    FLOAT_MULMOD_LIMIT,
    FLOAT_QUOTIENT_LIMIT,
    FLOAT_REDUCE_LIMIT,
    mulmod_float,
    mulred_float,
    reduce_float,
)
from ._modarith import addmod, check_modulus, mulmod, mulmod_shoup, shoup_precompute
from ._primes import is_prime
from ._random import uniform_below, uniform_int_range, uniform_mod_q

__all__ = [
    "addmod",
    "check_modulus",
    "choose_q",
    "DEFAULT_D",
    "DEFAULT_EPS_MAX",
    "DEFAULT_F",
    "FLOAT_MULMOD_LIMIT",
    "FLOAT_QUOTIENT_LIMIT",
    "FLOAT_REDUCE_LIMIT",
    "is_prime",
    "max_samples_eq15",
    "mpvr_fast_path_ok",
    "mpvr_fused_ok",
    "mpvr_max_scaled_colour",
    "mulmod",
    "mulmod_float",
    "mulmod_shoup",
    "mulred_float",
    "reduce_float",
    "shoup_precompute",
    "uniform_below",
    "uniform_int_range",
    "uniform_mod_q",
]
