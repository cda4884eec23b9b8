"""sharecast.sharing: secret sharing as pure functions over numpy arrays (no I/O).

* ``_shamir``: Shamir (k, n) over GF(q) at x = 1..n (SR-MPVR): split, reconstruct.
* ``_integer``: Shamir without the modulus (SR-MSSS).
* ``_ramp``: ramp sharing, t random + l secret coefficients; SR-RSS (3, 4, 5) 16-bit shares.
* ``_lagrange``: exact Lagrange / Vandermonde coefficients, cached per x-set.
* ``_robust``: Reed–Solomon style decoding of GF(q) shares: correct and name wrong shares.
* ``_residual``: residual-based consistency checks for real-valued shares.

Share p (1-based share number, x = p) is row p - 1 of every split's output.

Public API: :func:`shamir_split`, :func:`shamir_reconstruct`, :func:`shamir_robust_decode`
(→ :class:`RobustDecodeResult`); :func:`integer_split`, :func:`integer_reconstruct`,
:func:`integer_share_bound`, :data:`DEFAULT_COEFF_RANGE`; :func:`ramp_split`,
:func:`ramp_reconstruct`, :func:`ramp_share_bound`, :func:`ramp_default_coeff_range`;
:func:`lagrange_coefficients_at_zero`, :func:`exact_lagrange_coefficients`,
:func:`exact_vandermonde_inverse`; :func:`real_consistency_check`
(→ :class:`ResidualCheckResult`).  The other helpers (``shamir_split_with``, ``integer_split_with``,
``ramp_split_with``: the same splits with the caller's random coefficients, for streamed
sharing; ``rss_split``, ``shamir_evaluate``,
``lagrange_coefficients_at``, ...) stay in their modules.
"""

from ._integer import DEFAULT_COEFF_RANGE, integer_reconstruct, integer_share_bound, integer_split
from ._lagrange import (
    exact_lagrange_coefficients,
    exact_vandermonde_inverse,
    lagrange_coefficients_at_zero,
)
from ._ramp import (
    ramp_default_coeff_range,
    ramp_reconstruct,
    ramp_share_bound,
    ramp_split,
)
from ._residual import ResidualCheckResult, real_consistency_check
from ._robust import RobustDecodeResult, shamir_robust_decode
from ._shamir import shamir_reconstruct, shamir_split

__all__ = [
    "DEFAULT_COEFF_RANGE",
    "ResidualCheckResult",
    "RobustDecodeResult",
    "exact_lagrange_coefficients",
    "exact_vandermonde_inverse",
    "integer_reconstruct",
    "integer_share_bound",
    "integer_split",
    "lagrange_coefficients_at_zero",
    "ramp_default_coeff_range",
    "ramp_reconstruct",
    "ramp_share_bound",
    "ramp_split",
    "real_consistency_check",
    "shamir_reconstruct",
    "shamir_robust_decode",
    "shamir_split",
]
