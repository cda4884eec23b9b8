// Prime-field helpers of the fixed-point kernels (sharecast.field, numba before):
// exact a·b mod q (128-bit product), and the division-free float-quotient reductions whose
// exactness proofs are in src/sharecast/field/_floatmod.py.
#pragma once
#include <cstdint>

#include "isa.hpp"

SC_ISA_BEGIN

inline int64_t addmod(int64_t a, int64_t b, int64_t q) {
  int64_t s = a + b;  // a, b in [0, q), q < 2^62: no overflow
  return s >= q ? s - q : s;
}

//: a·b mod q for any int64 a, b and 2 <= q < 2^62, result in [0, q) (Python semantics).
inline int64_t mulmod(int64_t a, int64_t b, int64_t q) {
  if (a < 0 || a >= q) { a %= q; if (a < 0) a += q; }
  if (b < 0 || b >= q) { b %= q; if (b < 0) b += q; }
  unsigned __int128 p = static_cast<unsigned __int128>(static_cast<uint64_t>(a)) *
                        static_cast<uint64_t>(b);
  return static_cast<int64_t>(p % static_cast<uint64_t>(q));
}

//: x mod q for 0 <= x < 2^63 and 2^11 < q < 2^52 given qinv = 1/q (field.reduce_float).
inline int64_t reduce_float(int64_t x, int64_t q, double qinv) {
  int64_t h = static_cast<int64_t>(static_cast<double>(x) * qinv) - 1;
  if (h < 0) h = 0;
  int64_t r = x - h * q;
  while (r >= q) r -= q;
  return r;
}

//: x·c mod q for an unreduced 0 <= x < 2^63 while x·c/q < 2^50 (field.mulred_float).
inline int64_t mulred_float(int64_t x, int64_t c, double c_over_q, int64_t q) {
  int64_t h = static_cast<int64_t>(static_cast<double>(x) * c_over_q);
  int64_t r = static_cast<int64_t>(static_cast<uint64_t>(x) * static_cast<uint64_t>(c) -
                                   static_cast<uint64_t>(h) * static_cast<uint64_t>(q));
  if (r < 0)
    r += q;
  else if (r >= q)
    r -= q;
  return r;
}

SC_ISA_END
