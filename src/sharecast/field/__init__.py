"""sharecast.field: prime-field arithmetic for Shamir sharing and the fixed-point renderer.

* ``_modarith``: numba scalar ``addmod``/``submod``/``mulmod``/``powmod``/``invmod`` (any prime
  q < 2^62, int64 fast path only where it provably fits, checked wide path otherwise), Shoup
  constant multiplication, and array versions.
* ``_bounds``: SR-MPVR error bound (eq. 15), Theorem 1, ``choose_q``, int64 fast-path checks.
* ``_primes``: deterministic Miller–Rabin, ``next_prime``.
* ``_random``: exactly uniform integers from ``os.urandom`` (rejection sampling).
"""

from ._bounds import (
    DEFAULT_D,
    DEFAULT_EPS_MAX,
    DEFAULT_F,
    INT64_MAX,
    choose_q,
    epsilon_bound,
    max_samples_eq15,
    max_samples_theorem1,
    mpvr_fast_path_ok,
    mpvr_max_scaled_colour,
    product_fits_int64,
)
from ._floatmod import FLOAT_MULMOD_LIMIT, FLOAT_REDUCE_LIMIT, mulmod_float, reduce_float
from ._modarith import (
    MAX_MODULUS,
    addmod,
    addmod_array,
    check_modulus,
    invmod,
    invmod_array,
    mulhi64,
    mulmod,
    mulmod_array,
    mulmod_const_array,
    mulmod_shoup,
    negmod,
    powmod,
    powmod_array,
    shoup_precompute,
    submod,
    submod_array,
)
from ._primes import MR_DETERMINISTIC_LIMIT, is_prime, next_prime
from ._random import sampling_plan, uniform_below, uniform_int_range, uniform_mod_q

__all__ = [
    "DEFAULT_D",
    "DEFAULT_EPS_MAX",
    "DEFAULT_F",
    "FLOAT_MULMOD_LIMIT",
    "FLOAT_REDUCE_LIMIT",
    "INT64_MAX",
    "MAX_MODULUS",
    "MR_DETERMINISTIC_LIMIT",
    "addmod",
    "addmod_array",
    "check_modulus",
    "choose_q",
    "epsilon_bound",
    "invmod",
    "invmod_array",
    "is_prime",
    "max_samples_eq15",
    "max_samples_theorem1",
    "mpvr_fast_path_ok",
    "mpvr_max_scaled_colour",
    "mulhi64",
    "mulmod",
    "mulmod_array",
    "mulmod_const_array",
    "mulmod_float",
    "mulmod_shoup",
    "negmod",
    "next_prime",
    "powmod",
    "powmod_array",
    "product_fits_int64",
    "reduce_float",
    "sampling_plan",
    "shoup_precompute",
    "submod",
    "submod_array",
    "uniform_below",
    "uniform_int_range",
    "uniform_mod_q",
]
