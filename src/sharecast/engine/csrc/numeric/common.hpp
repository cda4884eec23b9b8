// Shared helpers of sharecast.engine._numeric: the arithmetic the former numba kernels of
// field/, sharing/, schemes/, wire/ and eval/ did, with numba's semantics spelled out.
//
// numba compiled int64 arithmetic as wrapping two's-complement machine arithmetic, ``%`` and
// ``//`` with Python's signs (floor division), uint64 casts as bit casts and int(x) of a
// float64 as x86's cvttsd2si (NaN or out of range: INT64_MIN). The helpers here reproduce
// each of those without undefined behaviour, so a kernel gives the numba kernel's result for
// every input, valid or not.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace scn {

namespace nb = nanobind;

using i64 = int64_t;
using u64 = uint64_t;
using u128 = unsigned __int128;
using i128 = __int128;

// ---------------------------------------------------------------- numba's integer semantics

inline i64 wadd(i64 a, i64 b) { return static_cast<i64>(static_cast<u64>(a) + static_cast<u64>(b)); }
inline i64 wsub(i64 a, i64 b) { return static_cast<i64>(static_cast<u64>(a) - static_cast<u64>(b)); }
inline i64 wmul(i64 a, i64 b) { return static_cast<i64>(static_cast<u64>(a) * static_cast<u64>(b)); }

//: Python's a % b (the sign of b) for b != 0; numba's int64 ``%``.
inline i64 pymod(i64 a, i64 b) {
  if (b == -1) return 0;  // INT64_MIN % -1 would trap
  const i64 r = a % b;
  return (r != 0 && ((r < 0) != (b < 0))) ? r + b : r;
}

//: Python's a // b (floor) for b != 0; numba's int64 ``//``.
inline i64 pyfloordiv(i64 a, i64 b) {
  if (b == -1) return wsub(0, a);
  const i64 d = a / b;
  const i64 r = a % b;
  return (r != 0 && ((r < 0) != (b < 0))) ? d - 1 : d;
}

//: numba's int(x) / np.int64(x) of a float64 (LLVM fptosi as x86 executes it): NaN or out
//: of range gives INT64_MIN.
inline i64 f2i(double x) {
  // branch-free (the conversion always sees an in-range value), so loops vectorise
  const bool ok = x >= -9223372036854775808.0 && x < 9223372036854775808.0;
  const i64 v = static_cast<i64>(ok ? x : 0.0);
  return ok ? v : INT64_MIN;
}

//: v − q if v >= q, else v (signed compare, wrapping subtraction), without a branch: the
//: kernels' conditional corrections see random data, where a branch mispredicts half the time.
inline i64 csub(i64 v, i64 q) {
  return static_cast<i64>(static_cast<u64>(v) - (static_cast<u64>(q) & (0 - static_cast<u64>(v >= q))));
}

// ---------------------------------------------------------------- run-time instruction sets

//: The hot loops are compiled three times (x86-64-v4: AVX-512; v3: AVX2; the portable
//: baseline) and the loader picks the best the CPU has (GCC function multiversioning, an
//: ifunc). Never -march=native: the wheel runs on any x86-64, and elsewhere (aarch64) the
//: attribute is empty. The instruction set changes speed only: integer results are exact and
//: the float kernels keep their order of operations (no contraction, no reassociation).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define SCN_MULTIVERSION __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define SCN_MULTIVERSION
#endif

// ---------------------------------------------------------------- GF(q) (sharecast.field)

//: High 64 bits of the exact 128-bit product of two uint64 (field._modarith.mulhi64),
//: schoolbook on 32-bit limbs: each limb product is < 2^64 and mid < 3·2^32, nothing wraps
//: (the form SIMD lanes can evaluate).
inline u64 mulhi64(u64 a, u64 b) {
  const u64 m32 = 0xFFFFFFFFu;
  const u64 a_lo = a & m32, a_hi = a >> 32, b_lo = b & m32, b_hi = b >> 32;
  const u64 ll = a_lo * b_lo, lh = a_lo * b_hi, hl = a_hi * b_lo, hh = a_hi * b_hi;
  const u64 mid = (ll >> 32) + (lh & m32) + (hl & m32);
  return hh + (lh >> 32) + (hl >> 32) + (mid >> 32);
}

//: a·c mod q given c_pre = floor(c·2^64 / q) (Shoup; field._modarith.mulmod_shoup): the
//: exact a·c − h·q lies in [0, 2q) for a, c in [0, q), computed modulo 2^64.
inline i64 mulmod_shoup(i64 a, i64 c, u64 c_pre, i64 q) {
  const u64 ua = static_cast<u64>(a);
  const u64 uq = static_cast<u64>(q);
  const u64 h = mulhi64(ua, c_pre);
  u64 r = ua * static_cast<u64>(c) - h * uq;
  r -= uq & (0 - static_cast<u64>(r >= uq));
  return static_cast<i64>(r);
}

//: a·c mod q for a, c in [0, q), q < 2^50, given c/q (field._floatmod.mulmod_float): the
//: float quotient is within ±1, so a·c − h·q in [−q, 2q) is exact modulo 2^64.
inline i64 mulmod_float(i64 a, i64 c, double c_over_q, i64 q) {
  const i64 h = f2i(static_cast<double>(a) * c_over_q);
  i64 r = static_cast<i64>(static_cast<u64>(a) * static_cast<u64>(c) -
                           static_cast<u64>(h) * static_cast<u64>(q));
  // if r < 0: r += q, elif r >= q: r -= q (r + q < q after the first, so one of the two)
  r = static_cast<i64>(static_cast<u64>(r) + (static_cast<u64>(q) & (0 - static_cast<u64>(r < 0))));
  return csub(r, q);
}

//: a·b mod q for any int64 a, b and 2 <= q < 2^62 (field._modarith.mulmod): operands
//: reduced with Python's sign rule, then the exact 128-bit product reduced.
inline i64 mulmod(i64 a, i64 b, i64 q) {
  if (a < 0 || a >= q) a = pymod(a, q);
  if (b < 0 || b >= q) b = pymod(b, q);
  return static_cast<i64>((static_cast<u128>(a) * static_cast<u128>(b)) % static_cast<u128>(q));
}

// ---------------------------------------------------------------- the boundary

[[noreturn]] inline void fail(const std::string& what) { throw nb::value_error(what.c_str()); }

using In = nb::ndarray<nb::ro, nb::device::cpu>;
using Out = nb::ndarray<nb::device::cpu>;

enum class DT { u8, b1, u32, i64, u64, f32, f64, i32, other };

inline DT dtype_of(const nb::dlpack::dtype& d) {
  using C = nb::dlpack::dtype_code;
  const auto code = static_cast<C>(d.code);
  if (d.lanes != 1) return DT::other;
  if (code == C::UInt && d.bits == 8) return DT::u8;
  if (code == C::Bool && d.bits == 8) return DT::b1;
  if (code == C::UInt && d.bits == 32) return DT::u32;
  if (code == C::UInt && d.bits == 64) return DT::u64;
  if (code == C::Int && d.bits == 32) return DT::i32;
  if (code == C::Int && d.bits == 64) return DT::i64;
  if (code == C::Float && d.bits == 32) return DT::f32;
  if (code == C::Float && d.bits == 64) return DT::f64;
  return DT::other;
}

template <class A>
void need_contig(const A& a, const char* name) {
  for (size_t k = 0; k < a.ndim(); ++k)
    if (a.shape(k) == 0) return;  // no element to read (strides of empty arrays vary)
  int64_t expect = 1;
  for (size_t k = a.ndim(); k-- > 0;) {
    if (a.shape(k) != 1 && a.stride(k) != expect) fail(std::string(name) + " must be C-contiguous");
    expect *= static_cast<int64_t>(a.shape(k));
  }
}

template <class A>
int64_t count_of(const A& a) {
  int64_t n = 1;
  for (size_t k = 0; k < a.ndim(); ++k) n *= static_cast<int64_t>(a.shape(k));
  return n;
}

//: A read-only C-contiguous array of dtype ``want`` and ``ndim`` dimensions (-1: any).
inline In in_array(nb::handle h, DT want, int ndim, const char* name) {
  In a;
  if (!nb::try_cast(h, a, false)) fail(std::string(name) + " must be a numpy array");
  if (dtype_of(a.dtype()) != want) fail(std::string(name) + " has the wrong dtype");
  if (ndim >= 0 && static_cast<int>(a.ndim()) != ndim)
    fail(std::string(name) + " has the wrong number of dimensions");
  need_contig(a, name);
  return a;
}

//: As in_array, writeable.
inline Out out_array(nb::handle h, DT want, int ndim, const char* name) {
  Out a;
  if (!nb::try_cast(h, a, false)) fail(std::string(name) + " must be a writeable numpy array");
  if (dtype_of(a.dtype()) != want) fail(std::string(name) + " has the wrong dtype");
  if (ndim >= 0 && static_cast<int>(a.ndim()) != ndim)
    fail(std::string(name) + " has the wrong number of dimensions");
  need_contig(a, name);
  return a;
}

template <class T, class A>
const T* cdata(const A& a) {
  return static_cast<const T*>(a.data());
}

template <class T>
T* wdata(const Out& a) {
  return static_cast<T*>(a.data());
}

inline void need_size(int64_t got, int64_t want, const char* name) {
  if (got != want) fail(std::string(name) + " has the wrong size");
}

void register_field(nb::module_& m);
void register_shamir(nb::module_& m);
void register_bits(nb::module_& m);
void register_recover(nb::module_& m);
void register_eval(nb::module_& m);

}  // namespace scn
