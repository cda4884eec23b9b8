"""Primality: deterministic Miller–Rabin and ``next_prime``.

Miller–Rabin with the first twelve primes 2, 3, ..., 37 as witnesses is a proof of primality
for every n < 3 317 044 064 679 887 385 961 981 (> 2^81; Sorenson & Webster 2015, "Strong
pseudoprimes to twelve prime bases"), which covers every modulus the project can use (< 2^62).
Larger n are refused rather than answered probabilistically.
"""

from __future__ import annotations

import operator

__all__ = ["MR_DETERMINISTIC_LIMIT", "is_prime", "next_prime"]

_WITNESSES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37)

#: The twelve-prime witness set is deterministic below this bound (exclusive).
MR_DETERMINISTIC_LIMIT = 3_317_044_064_679_887_385_961_981


def is_prime(n: int) -> bool:
    """True iff n is prime.  Deterministic for n < MR_DETERMINISTIC_LIMIT, ValueError above.

    n = 2^s·d + 1 (d odd); n is a strong probable prime to base a iff a^d ≡ 1 or
    a^(2^r·d) ≡ -1 (mod n) for some 0 <= r < s.
    """
    n = operator.index(n)
    if n >= MR_DETERMINISTIC_LIMIT:
        raise ValueError(f"is_prime is deterministic only below {MR_DETERMINISTIC_LIMIT}")
    if n < 2:
        return False
    for p in _WITNESSES:
        if n % p == 0:
            return n == p
    d = n - 1
    s = 0
    while d % 2 == 0:
        d //= 2
        s += 1
    for a in _WITNESSES:
        x = pow(a, d, n)
        if x == 1 or x == n - 1:
            continue
        for _ in range(s - 1):
            x = x * x % n
            if x == n - 1:
                break
        else:
            return False
    return True


def next_prime(x: int) -> int:
    """The smallest prime strictly greater than x (x may be any integer)."""
    x = operator.index(x)
    if x < 2:
        return 2
    c = x + 1
    if c % 2 == 0 and c != 2:
        c += 1
    while not is_prime(c):
        c += 2
    return c
