// The client's one-pass recovery from exactly k share images (formerly numba kernels of
// schemes/_fastrecover.py): SR-MPVR C' = Σ_p λ_p C'_p mod q and colour ⌊C'/10^(d+f)⌋;
// SR-MSSS / SR-RSS out = clip(⌊Σ_j nums[r, j]·y_j / (den_r·scale) + offset⌋, 0, 255).
// Float sums are evaluated in the numba kernels' order (no FMA: -ffp-contract=off).
#include <nanobind/stl/pair.h>

#include <vector>

#include "common.hpp"

namespace scn {
namespace {

//: numba's math.floor of a float64 as an int64, clipped to a uint8 as the kernels did:
//: floor, int conversion (NaN/out of range: INT64_MIN), then 0 below 0 and 255 above 255.
inline uint8_t clip_floor(double x) {
  // = f2i(floor(x)) clipped: that int64 is negative, so 0, unless 0 <= x < 2^63 (NaN: 0);
  // from 256 on it clips to 255, and below 256 floor is the truncation. No floor call, so
  // the loops vectorise (GCC keeps floor scalar under -ftrapping-math).
  const double c = (x >= 0.0 && x < 9223372036854775808.0) ? (x >= 256.0 ? 255.0 : x) : 0.0;
  return static_cast<uint8_t>(static_cast<int32_t>(c));
}

//: out = min(⌊acc / scale⌋, 255), the exact integer floor from a corrected float quotient.
inline uint8_t colour(i64 acc, i64 scale, double inv) {
  i64 c = f2i(static_cast<double>(acc) * inv);
  if (wmul(c, scale) > acc)
    c = wsub(c, 1);
  else if (wmul(wadd(c, 1), scale) <= acc)
    c = wadd(c, 1);
  return static_cast<uint8_t>(c > 255 ? 255 : c);
}

inline i64 add_term(i64 acc, i64 a, i64 lam, double f, i64 q) {
  return csub(wadd(acc, mulmod_float(a, lam, f, q)), q);
}

inline bool out_of_field(i64 a, i64 q) { return (a < 0) | (a >= q); }

//: acc[i] = (acc[i] + λ·y[i]) mod q over one share (float quotients, q < 2^50, or Shoup
//: products with y outside [0, q) read as 0); returns the number of y outside [0, q).
SCN_MULTIVERSION
int64_t lincomb_share(const i64* y, i64 lj, u64 lp, bool shoup, i64 q, i64* pa, int64_t n) {
  int64_t bad = 0;
  if (shoup) {
    for (int64_t i = 0; i < n; ++i) {
      const bool out = out_of_field(y[i], q);
      bad += out;
      pa[i] = csub(wadd(pa[i], mulmod_shoup(out ? 0 : y[i], lj, lp, q)), q);
    }
  } else {
    const double fj = static_cast<double>(lj) / static_cast<double>(q);
    for (int64_t i = 0; i < n; ++i) {
      bad += out_of_field(y[i], q);
      pa[i] = csub(wadd(pa[i], mulmod_float(y[i], lj, fj, q)), q);
    }
  }
  return bad;
}

SCN_MULTIVERSION
int64_t colours(const i64* __restrict pa, i64 scale, i64 limit, uint8_t* __restrict po,
                int64_t n) {
  const double inv = 1.0 / static_cast<double>(scale);
  int64_t over = 0;
  for (int64_t i = 0; i < n; ++i) {
    over += pa[i] > limit;
    po[i] = colour(pa[i], scale, inv);
  }
  return over;
}

//: K = 3 or 5 shares in one pass, the sum kept in a register (every pointer and constant
//: a local: the uint8 stores may alias anything, so nothing is re-read inside the loop).
template <int K>
SCN_MULTIVERSION void mpvr_fused(const i64* const* ys, const i64* lam, i64 q, i64 scale,
                                 i64 limit, uint8_t* __restrict out, int64_t n,
                                 int64_t& over_out, int64_t& bad_out) {
  const i64* __restrict y0 = ys[0];
  const i64* __restrict y1 = ys[1];
  const i64* __restrict y2 = ys[2];
  const i64* __restrict y3 = ys[K == 5 ? 3 : 0];
  const i64* __restrict y4 = ys[K == 5 ? 4 : 0];
  const i64 l0 = lam[0], l1 = lam[1], l2 = lam[2], l3 = lam[K == 5 ? 3 : 0],
            l4 = lam[K == 5 ? 4 : 0];
  const double dq = static_cast<double>(q);
  const double f0 = l0 / dq, f1 = l1 / dq, f2 = l2 / dq, f3 = l3 / dq, f4 = l4 / dq;
  const double inv = 1.0 / static_cast<double>(scale);
  int64_t bad = 0, over = 0;
  for (int64_t i = 0; i < n; ++i) {
    const i64 a0 = y0[i], a1 = y1[i], a2 = y2[i];
    bool b = out_of_field(a0, q) | out_of_field(a1, q) | out_of_field(a2, q);
    i64 acc = add_term(add_term(mulmod_float(a0, l0, f0, q), a1, l1, f1, q), a2, l2, f2, q);
    if constexpr (K == 5) {
      const i64 a3 = y3[i], a4 = y4[i];
      b = b | out_of_field(a3, q) | out_of_field(a4, q);
      acc = add_term(add_term(acc, a3, l3, f3, q), a4, l4, f4, q);
    }
    bad += b;
    over += acc > limit;
    out[i] = colour(acc, scale, inv);
  }
  over_out = over;
  bad_out = bad;
}

template <class T>
SCN_MULTIVERSION void rational_fused(const T* const* ys, const double* nums, const double* den,
                                     int64_t rows, double scale, double offset, uint8_t* out,
                                     int64_t n) {
  const T* __restrict y0 = ys[0];
  const T* __restrict y1 = ys[1];
  const T* __restrict y2 = ys[2];
  const T* __restrict y3 = ys[3];
  const T* __restrict y4 = ys[4];
  for (int64_t r = 0; r < rows; ++r) {
    const double* c = nums + r * 5;
    const double c0 = c[0], c1 = c[1], c2 = c[2], c3 = c[3], c4 = c[4];
    const double d = den[r] * scale;
    uint8_t* __restrict o = out + r * n;
    for (int64_t i = 0; i < n; ++i) {
      const double s = (((c0 * static_cast<double>(y0[i]) + c1 * static_cast<double>(y1[i])) +
                         c2 * static_cast<double>(y2[i])) +
                        c3 * static_cast<double>(y3[i])) +
                       c4 * static_cast<double>(y4[i]);
      o[i] = clip_floor(s / d + offset);
    }
  }
}

template <class T>
SCN_MULTIVERSION void axpy(double c, const T* __restrict y, double* __restrict acc, int64_t n) {
  for (int64_t i = 0; i < n; ++i) acc[i] += c * static_cast<double>(y[i]);
}

template <class T>
SCN_MULTIVERSION int64_t nonfinite(const T* __restrict y, int64_t n) {
  int64_t bad = 0;
  for (int64_t i = 0; i < n; ++i) bad += !std::isfinite(static_cast<double>(y[i]));
  return bad;
}

SCN_MULTIVERSION
void clip_rows(const double* __restrict acc, double d, double offset, uint8_t* __restrict o,
               int64_t n) {
  for (int64_t i = 0; i < n; ++i) o[i] = clip_floor(acc[i] / d + offset);
}

struct Share {
  In a;
  DT dt;
};

//: The arrays of a tuple: 1-D, C-contiguous, all of n elements, of a dtype in ``ok``.
std::vector<Share> shares_of(nb::handle ys_, int64_t& n, std::initializer_list<DT> ok) {
  std::vector<Share> out;
  n = -1;
  for (nb::handle h : ys_) {
    In a;
    if (!nb::try_cast(h, a, false)) fail("ys must hold numpy arrays");
    if (a.ndim() != 1) fail("ys must hold 1-D arrays");
    need_contig(a, "ys");
    const DT dt = dtype_of(a.dtype());
    bool good = false;
    for (DT d : ok) good |= d == dt;
    if (!good) fail("ys has an unsupported dtype");
    const int64_t len = count_of(a);
    if (n >= 0 && len != n) fail("ys must hold arrays of one size");
    n = len;
    out.push_back({a, dt});
  }
  if (out.empty()) fail("ys must not be empty");
  return out;
}

}  // namespace

void register_recover(nb::module_& m) {
  // SR-MPVR fused pass over K = 3 or 5 int64 share images (lam (K,)); returns (over, bad)
  m.def("mpvr_fused", [](nb::handle ys_, nb::handle lam_, i64 q, i64 scale, i64 limit,
                         nb::handle out_) -> std::pair<int64_t, int64_t> {
    int64_t n;
    std::vector<Share> ys = shares_of(ys_, n, {DT::i64});
    const int64_t k = static_cast<int64_t>(ys.size());
    if (k != 3 && k != 5) fail("the fused kernels take 3 or 5 shares");
    In lam = in_array(lam_, DT::i64, 1, "lam");
    Out out = out_array(out_, DT::u8, 1, "out");
    need_size(count_of(lam), k, "lam");
    need_size(count_of(out), n, "out");
    if (q < 1 || scale < 1) fail("q and scale must be positive");
    const i64* p[5];
    for (int64_t j = 0; j < k; ++j) p[j] = cdata<i64>(ys[j].a);
    const i64* pl = cdata<i64>(lam);
    uint8_t* po = wdata<uint8_t>(out);
    int64_t over = 0, bad = 0;
    {
      nb::gil_scoped_release rel;
      if (k == 3)
        mpvr_fused<3>(p, pl, q, scale, limit, po, n, over, bad);
      else
        mpvr_fused<5>(p, pl, q, scale, limit, po, n, over, bad);
    }
    return {over, bad};
  });

  // acc = Σ_j λ_j·ys_j mod q, float quotients (q < 2^50) or Shoup products (lam_pre given);
  // returns the number of share values outside [0, q)
  // (an empty lam_pre: float quotients)
  m.def("mpvr_lincomb", [](nb::handle ys_, nb::handle lam_, nb::handle pre_, i64 q,
                           nb::handle acc_) -> int64_t {
    int64_t n;
    std::vector<Share> ys = shares_of(ys_, n, {DT::i64});
    const int64_t k = static_cast<int64_t>(ys.size());
    In lam = in_array(lam_, DT::i64, 1, "lam");
    need_size(count_of(lam), k, "lam");
    Out acc = out_array(acc_, DT::i64, 1, "acc");
    need_size(count_of(acc), n, "acc");
    if (q < 1) fail("q must be positive");
    In pre = in_array(pre_, DT::u64, 1, "lam_pre");
    const bool shoup = count_of(pre) != 0;
    if (shoup) need_size(count_of(pre), k, "lam_pre");
    const i64* pl = cdata<i64>(lam);
    i64* pa = wdata<i64>(acc);
    nb::gil_scoped_release rel;
    for (int64_t i = 0; i < n; ++i) pa[i] = 0;
    int64_t bad = 0;
    for (int64_t j = 0; j < k; ++j)
      bad += lincomb_share(cdata<i64>(ys[j].a), pl[j], shoup ? cdata<u64>(pre)[j] : 0, shoup, q,
                           pa, n);
    return bad;
  });

  // out = min(⌊acc/scale⌋, 255); returns how many acc exceed limit
  m.def("mpvr_colours", [](nb::handle acc_, i64 scale, i64 limit, nb::handle out_) -> int64_t {
    In acc = in_array(acc_, DT::i64, 1, "acc");
    Out out = out_array(out_, DT::u8, 1, "out");
    const int64_t n = count_of(acc);
    need_size(count_of(out), n, "out");
    if (scale < 1) fail("scale must be positive");
    const i64* pa = cdata<i64>(acc);
    uint8_t* po = wdata<uint8_t>(out);
    nb::gil_scoped_release rel;
    return colours(pa, scale, limit, po, n);
  });

  // out (r, N) = clip(⌊Σ_j nums[r, j]·ys_j / (den_r·scale) + offset⌋, 0, 255): five shares
  // of one dtype in one pass per row (fused), or any m shares one pass per share (loop)
  m.def("rational", [](nb::handle ys_, nb::handle nums_, nb::handle den_, double scale,
                       double offset, nb::handle out_, bool fused) {
    int64_t n;
    std::vector<Share> ys = shares_of(ys_, n, {DT::i64, DT::f64, DT::f32});
    const int64_t mm = static_cast<int64_t>(ys.size());
    In nums = in_array(nums_, DT::f64, 2, "nums"), den = in_array(den_, DT::f64, 1, "den");
    Out out = out_array(out_, DT::u8, 2, "out");
    const int64_t rows = static_cast<int64_t>(nums.shape(0));
    need_size(static_cast<int64_t>(nums.shape(1)), mm, "nums");
    need_size(count_of(den), rows, "den");
    need_size(static_cast<int64_t>(out.shape(0)), rows, "out");
    need_size(static_cast<int64_t>(out.shape(1)), n, "out");
    if (fused) {
      if (mm != 5) fail("the fused kernel takes 5 shares");
      for (const Share& s : ys)
        if (s.dt != ys[0].dt) fail("the fused kernel takes shares of one dtype");
    }
    const double* pn = cdata<double>(nums);
    const double* pd = cdata<double>(den);
    uint8_t* po = wdata<uint8_t>(out);
    nb::gil_scoped_release rel;
    if (fused) {
      if (ys[0].dt == DT::i64) {
        const i64* p[5];
        for (int j = 0; j < 5; ++j) p[j] = cdata<i64>(ys[j].a);
        rational_fused<i64>(p, pn, pd, rows, scale, offset, po, n);
      } else if (ys[0].dt == DT::f64) {
        const double* p[5];
        for (int j = 0; j < 5; ++j) p[j] = cdata<double>(ys[j].a);
        rational_fused<double>(p, pn, pd, rows, scale, offset, po, n);
      } else {
        const float* p[5];
        for (int j = 0; j < 5; ++j) p[j] = cdata<float>(ys[j].a);
        rational_fused<float>(p, pn, pd, rows, scale, offset, po, n);
      }
      return;
    }
    std::vector<double> acc(static_cast<size_t>(n));
    for (int64_t r = 0; r < rows; ++r) {
      for (int64_t i = 0; i < n; ++i) acc[i] = 0.0;
      for (int64_t j = 0; j < mm; ++j) {
        const double c = pn[r * mm + j];
        if (ys[j].dt == DT::i64)
          axpy(c, cdata<i64>(ys[j].a), acc.data(), n);
        else if (ys[j].dt == DT::f64)
          axpy(c, cdata<double>(ys[j].a), acc.data(), n);
        else
          axpy(c, cdata<float>(ys[j].a), acc.data(), n);
      }
      clip_rows(acc.data(), pd[r] * scale, offset, po + r * n, n);
    }
  });

  // Number of non-finite values in a tuple of flat arrays (int64: none)
  m.def("nonfinite_count", [](nb::handle ys_) -> int64_t {
    int64_t total = 0;
    for (nb::handle h : ys_) {
      In a;
      if (!nb::try_cast(h, a, false)) fail("ys must hold numpy arrays");
      need_contig(a, "ys");
      const DT dt = dtype_of(a.dtype());
      const int64_t n = count_of(a);
      if (dt == DT::f64)
        total += nonfinite(cdata<double>(a), n);
      else if (dt == DT::f32)
        total += nonfinite(cdata<float>(a), n);
      else if (dt != DT::i64)
        fail("ys has an unsupported dtype");
    }
    return total;
  });
}

}  // namespace scn
