// sharecast.field's array kernels (formerly numba ufuncs and njit loops of _modarith.py and
// _random.py). Elements of GF(q) are int64 in [0, q), 2 <= q < 2^62.
#include "common.hpp"

namespace scn {
namespace {

//: a^e mod q, e >= 0, by square-and-multiply with the exact mulmod (0^0 = 1).
i64 powmod(i64 a, i64 e, i64 q) {
  i64 result = pymod(1, q);
  i64 base = pymod(a, q);
  while (e > 0) {
    if (e & 1) result = mulmod(result, base, q);
    base = mulmod(base, base, q);
    e >>= 1;
  }
  return result;
}

//: a^(-1) mod q by the extended Euclidean algorithm (intermediates bounded by q); false if
//: gcd(a, q) != 1.
bool invmod(i64 a, i64 q, i64& out) {
  i64 r0 = q, r1 = pymod(a, q), t0 = 0, t1 = 1;
  while (r1 != 0) {
    const i64 quo = pyfloordiv(r0, r1);
    const i64 r2 = r0 - quo * r1;
    r0 = r1;
    r1 = r2;
    const i64 t2 = t0 - quo * t1;
    t0 = t1;
    t1 = t2;
  }
  if (r0 != 1) return false;
  if (t0 < 0) t0 += q;
  out = t0;
  return true;
}

SCN_MULTIVERSION
void addsub(const i64* pa, const i64* pb, i64 q, i64* po, int64_t n, bool sub) {
  if (sub) {
    for (int64_t i = 0; i < n; ++i) {
      const i64 d = pymod(pa[i], q) - pymod(pb[i], q);
      po[i] = d < 0 ? d + q : d;
    }
  } else {
    for (int64_t i = 0; i < n; ++i) po[i] = csub(pymod(pa[i], q) + pymod(pb[i], q), q);
  }
}

//: Shoup products by one constant for a in [0, q); returns how many a lie outside (the
//: caller's second pass reduces those).
SCN_MULTIVERSION
int64_t mulmod_const(const i64* pa, i64 c, u64 c_pre, i64 q, i64* po, int64_t n) {
  int64_t bad = 0;
  for (int64_t i = 0; i < n; ++i) {
    const i64 v = pa[i];
    const bool out = (v < 0) | (v >= q);
    bad += out;
    po[i] = mulmod_shoup(out ? 0 : v, c, c_pre, q);
  }
  return bad;
}

void need_q(i64 q) {
  if (q < 2 || q >= (i64(1) << 62)) fail("modulus q must satisfy 2 <= q < 2^62");
}

//: The checked operands of an elementwise kernel: flat int64 a (and b, named bname, when
//: given) and an int64 out, all of a's size. The arrays stay referenced by the struct.
struct Flat {
  In a, b;
  Out out;
  int64_t n = 0;
  const i64* pa = nullptr;
  const i64* pb = nullptr;
  i64* po = nullptr;
};

Flat flat_i64(nb::handle a_, nb::handle b_, const char* bname, nb::handle out_) {
  Flat f;
  f.a = in_array(a_, DT::i64, 1, "a");
  if (b_.is_valid()) f.b = in_array(b_, DT::i64, 1, bname);
  f.out = out_array(out_, DT::i64, 1, "out");
  f.n = count_of(f.a);
  if (b_.is_valid()) need_size(count_of(f.b), f.n, bname);
  need_size(count_of(f.out), f.n, "out");
  f.pa = cdata<i64>(f.a);
  if (b_.is_valid()) f.pb = cdata<i64>(f.b);
  f.po = wdata<i64>(f.out);
  return f;
}

}  // namespace

void register_field(nb::module_& m) {
  // out = a·b mod q elementwise (flat, equal sizes; operands reduced first)
  m.def("mulmod_flat", [](nb::handle a_, nb::handle b_, i64 q, nb::handle out_) {
    need_q(q);
    const Flat f = flat_i64(a_, b_, "b", out_);
    nb::gil_scoped_release rel;
    for (int64_t i = 0; i < f.n; ++i) f.po[i] = mulmod(f.pa[i], f.pb[i], q);
  });

  // out = (a ± b) mod q elementwise (flat, equal sizes; operands reduced first, so the sum
  // lies in [0, 2q) and the difference in (−q, q): int64 holds both for q < 2^62)
  m.def("addmod_flat", [](nb::handle a_, nb::handle b_, i64 q, nb::handle out_, bool sub) {
    need_q(q);
    const Flat f = flat_i64(a_, b_, "b", out_);
    nb::gil_scoped_release rel;
    addsub(f.pa, f.pb, q, f.po, f.n, sub);
  });

  // out = a^e mod q elementwise; returns the first index with e < 0, or -1
  m.def("powmod_flat", [](nb::handle a_, nb::handle e_, i64 q, nb::handle out_) -> int64_t {
    need_q(q);
    const Flat f = flat_i64(a_, e_, "e", out_);
    nb::gil_scoped_release rel;
    for (int64_t i = 0; i < f.n; ++i) {
      if (f.pb[i] < 0) return i;
      f.po[i] = powmod(f.pa[i], f.pb[i], q);
    }
    return -1;
  });

  // out = a^(-1) mod q elementwise; returns the first index without an inverse, or -1
  m.def("invmod_flat", [](nb::handle a_, i64 q, nb::handle out_) -> int64_t {
    need_q(q);
    const Flat f = flat_i64(a_, nb::handle(), "", out_);
    nb::gil_scoped_release rel;
    for (int64_t i = 0; i < f.n; ++i)
      if (!invmod(f.pa[i], q, f.po[i])) return i;
    return -1;
  });

  // out = a·c mod q (Shoup, c_pre = floor(c·2^64/q)); elements outside [0, q) are reduced
  // first and counted (the count is returned)
  m.def("mulmod_const", [](nb::handle a_, i64 c, u64 c_pre, i64 q, nb::handle out_) -> int64_t {
    need_q(q);
    const Flat f = flat_i64(a_, nb::handle(), "", out_);
    const i64* pa = f.pa;
    i64* po = f.po;
    const int64_t n = f.n;
    nb::gil_scoped_release rel;
    const int64_t bad = mulmod_const(pa, c, c_pre, q, po, n);
    if (bad)  // the caller raises; the values are still the reduced elements' products
      for (int64_t i = 0; i < n; ++i)
        if (pa[i] < 0 || pa[i] >= q) po[i] = mulmod_shoup(pymod(pa[i], q), c, c_pre, q);
    return bad;
  });

  // Rejection sampling (field._random): assemble w-byte little-endian words v from buf and
  // store v % m for every v <= limit_m1 into out[pos:], until out is full; returns the new pos.
  m.def("accept", [](nb::handle buf_, int w, u64 limit_m1, u64 um, nb::handle out_,
                     int64_t pos) -> int64_t {
    In buf = in_array(buf_, DT::u8, 1, "buf");
    Out out = out_array(out_, DT::i64, 1, "out");
    if (w < 1 || w > 8) fail("w must be 1..8 bytes");
    if (um == 0) fail("m must be positive");
    const int64_t n = count_of(out);
    if (pos < 0) fail("pos must be >= 0");
    const int64_t nwords = count_of(buf) / w;
    const uint8_t* pb = cdata<uint8_t>(buf);
    i64* po = wdata<i64>(out);
    nb::gil_scoped_release rel;
    for (int64_t i = 0; i < nwords; ++i) {
      if (pos >= n) break;
      u64 v = 0;
      const int64_t base = i * w;
      for (int j = w - 1; j >= 0; --j) v = (v << 8) | static_cast<u64>(pb[base + j]);
      if (v <= limit_m1) po[pos++] = static_cast<i64>(v % um);
    }
    return pos;
  });
}

}  // namespace scn
