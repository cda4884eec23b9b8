// The sample arithmetics of the one traversal (was render/_float.py, _fixed.py,
// _fixed_packed.py, _raysum.py, _xray.py). Each is a struct with
//   Acc         the accumulators' type (one per channel, zeroed per ray),
//   COMPOSITES  true: front-to-back compositing by opacity, skipping and termination;
//               false: every sample of the ray's interval, weight 1, no opacity read,
//   PACKED      the pool holds 3 values in 2 int64 words (channels != pool columns),
//   add(p, acc, nch, vox, b, w, weight)   the sample's contribution,
//   merge(p, total, part)                 two consecutive stretches of a ray combined.
#pragma once
#include <cstdint>

#include "field.hpp"
#include "lanes.hpp"
#include "traverse.hpp"

#include "isa.hpp"

SC_ISA_BEGIN

//: rows of the 8 corners of the cell whose corner 0 is row b (corner_row, c = 0 .. 7)
template <class V, class AL>
inline void corner_rows(const Vox<V, AL>& x, uint64_t b, uint64_t rows[8]) {
  for (int c = 0; c < 8; ++c) rows[c] = corner_row(x, b, c);
}

//: Float compositing C = Σ_i O_i·C_{s_i}, C_s = Σ_v D_v C_v (paper eqs. 1, 3, 5): the plain
//: renderer and the SR-MSSS / SR-RSS share renderers.
struct FloatArith {
  using Acc = double;
  static constexpr bool COMPOSITES = true;
  static constexpr bool PACKED = false;
  template <class V, class AL>
  static inline void add(const Params&, Acc* acc, int nch, const Vox<V, AL>& x, uint64_t b,
                         const double w[8], double o) {
#ifdef SC_LANES
    if (nch >= 2 && nch <= 4 && x.C == nch) {  // channels as lanes (lanes.hpp)
      uint64_t rows[8];
      corner_rows(x, b, rows);
      const __mmask8 m = lane_mask(nch);
      const __m256d s = corner_sum_pd(x.v, x.C, rows, w, m);
      const __m256d a = _mm256_maskz_loadu_pd(m, acc);
      _mm256_mask_storeu_pd(acc, m, _mm256_add_pd(a, _mm256_mul_pd(_mm256_set1_pd(o), s)));
      return;
    }
#endif
    for (int ch = 0; ch < nch; ++ch) acc[ch] += o * channel_at(x, ch, b, w);
  }
  static inline Acc merge(const Params&, Acc t, Acc p) { return t + p; }
};

//: Fixed point mod q (SR-MPVR datacenter, paper eqs. 7, 8, 10, 11, 17, 18):
//:   D_v^(d) = round(D_v·10^d),  O_i^(f) = round(O_i·10^f),
//:   C'_{s,p} = Σ_v C_{v,p} D_v^(d) mod q,  C'_p = Σ_i C'_{s_i,p} O_i^(f) mod q.
//: Fast path (!wide, proven by the caller): the int64 8-corner sum times O^(f) reduced in one
//: step by mulred_float; wide: every product through the exact mulmod.
struct FixedArith {
  using Acc = int64_t;
  static constexpr bool COMPOSITES = true;
  static constexpr bool PACKED = false;
  template <class V, class AL>
  static inline int64_t channel_mod(const Vox<V, AL>& x, int ch, uint64_t b, const int64_t dv[8],
                                    int64_t q) {
    int64_t cs = 0;
    for (int c = 0; c < 8; ++c)
      if (dv[c] != 0)
        cs = addmod(cs, mulmod(static_cast<int64_t>(x.v[corner_row(x, b, c) * x.C + ch]), dv[c], q), q);
    return cs;
  }
  template <class V, class AL>
  static inline void add(const Params& p, Acc* acc, int nch, const Vox<V, AL>& x, uint64_t b,
                         const double w[8], double o) {
    const int64_t o_f = static_cast<int64_t>(o * p.scale_f + 0.5);
    if (o_f <= 0) return;
    int64_t dv[8];
    fixed_weights(w, p.scale_d, dv);
    const int64_t q = p.q;
    if (p.wide) {
      for (int ch = 0; ch < nch; ++ch)
        acc[ch] = addmod(acc[ch], mulmod(channel_mod(x, ch, b, dv, q), o_f, q), q);
    } else {
      const double o_over_q = static_cast<double>(o_f) * p.qinv;
#ifdef SC_LANES
      if (nch >= 2 && nch <= 4 && x.C == nch) {  // channels as lanes (lanes.hpp)
        uint64_t rows[8];
        corner_rows(x, b, rows);
        const __mmask8 m = lane_mask(nch);
        const __m256i s = corner_sum_epi64(reinterpret_cast<const int64_t*>(x.v), x.C, rows, dv, m);
        const __m256i r = mulred_epi64(s, o_f, o_over_q, q);
        const __m256i a = _mm256_maskz_loadu_epi64(m, acc);
        _mm256_mask_storeu_epi64(acc, m, addmod1_epi64(a, r, q));
        return;
      }
#endif
      for (int ch = 0; ch < nch; ++ch) {
        int64_t r = acc[ch] + mulred_float(channel_at_int(x, ch, b, dv), o_f, o_over_q, q);
        if (r >= q) r -= q;
        acc[ch] = r;
      }
    }
  }
  static inline Acc merge(const Params& p, Acc t, Acc part) {
    if (p.wide) return addmod(t, part, p.q);
    const int64_t r = t + part;
    return r >= p.q ? r - p.q : r;
  }
};

//: Fixed point mod q over a packed pool: three 42-bit values in two int64 words per voxel,
//: c0 = w0 & M42, c1 = ((w0 >> 42) & M22) | (w1 & M20) << 22, c2 = w1 >> 20 (render/packing.py)
struct PackedArith {
  using Acc = int64_t;
  static constexpr bool COMPOSITES = true;
  static constexpr bool PACKED = true;
  static constexpr int64_t M42 = (int64_t(1) << 42) - 1, M22 = (int64_t(1) << 22) - 1,
                           M20 = (int64_t(1) << 20) - 1;
  template <class AL>
  static inline void unpack(const Vox<int64_t, AL>& x, uint64_t k, int64_t& c0, int64_t& c1,
                            int64_t& c2) {
    const int64_t w0 = x.v[k * 2], w1 = x.v[k * 2 + 1];
    c0 = w0 & M42;
    c1 = ((w0 >> 42) & M22) | ((w1 & M20) << 22);
    c2 = w1 >> 20;
  }
  template <class V, class AL>
  static inline void add(const Params& p, Acc* acc, int, const Vox<V, AL>& x, uint64_t b,
                         const double w[8], double o) {
    static_assert(std::is_same_v<V, int64_t>);
    const int64_t o_f = static_cast<int64_t>(o * p.scale_f + 0.5);
    if (o_f <= 0) return;
    int64_t dv[8];
    fixed_weights(w, p.scale_d, dv);
    const int64_t q = p.q;
    if (p.wide) {
      int64_t s0 = 0, s1 = 0, s2 = 0;
      for (int c = 0; c < 8; ++c) {
        if (dv[c] == 0) continue;
        int64_t c0, c1, c2;
        unpack(x, corner_row(x, b, c), c0, c1, c2);
        s0 = addmod(s0, mulmod(c0, dv[c], q), q);
        s1 = addmod(s1, mulmod(c1, dv[c], q), q);
        s2 = addmod(s2, mulmod(c2, dv[c], q), q);
      }
      acc[0] = addmod(acc[0], mulmod(s0, o_f, q), q);
      acc[1] = addmod(acc[1], mulmod(s1, o_f, q), q);
      acc[2] = addmod(acc[2], mulmod(s2, o_f, q), q);
    } else {
#ifdef SC_LANES
      {  // corners as lanes (lanes.hpp): gather both words of the 8 corners
        uint64_t rows[8];
        corner_rows(x, b, rows);
        const __m512i r0 = _mm512_slli_epi64(_mm512_loadu_si512(rows), 1);  // word 0 of row k: 2k
        const long long* base = reinterpret_cast<const long long*>(x.v);
        const __m512i w0 = _mm512_i64gather_epi64(r0, base, 8);
        const __m512i w1 = _mm512_i64gather_epi64(_mm512_add_epi64(r0, _mm512_set1_epi64(1)), base, 8);
        const __m512i d = _mm512_loadu_si512(dv);
        const __m512i c0 = _mm512_and_si512(w0, _mm512_set1_epi64(M42));
        const __m512i c1 = _mm512_or_si512(
            _mm512_and_si512(_mm512_srai_epi64(w0, 42), _mm512_set1_epi64(M22)),
            _mm512_slli_epi64(_mm512_and_si512(w1, _mm512_set1_epi64(M20)), 22));
        const __m512i c2 = _mm512_srai_epi64(w1, 20);
        const __m256i s = _mm256_set_epi64x(0, _mm512_reduce_add_epi64(_mm512_mullo_epi64(c2, d)),
                                            _mm512_reduce_add_epi64(_mm512_mullo_epi64(c1, d)),
                                            _mm512_reduce_add_epi64(_mm512_mullo_epi64(c0, d)));
        const double o_over_q = static_cast<double>(o_f) * p.qinv;
        const __mmask8 m = lane_mask(3);
        const __m256i r = mulred_epi64(s, o_f, o_over_q, q);
        _mm256_mask_storeu_epi64(acc, m, addmod1_epi64(_mm256_maskz_loadu_epi64(m, acc), r, q));
        return;
      }
#endif
      uint64_t s0 = 0, s1 = 0, s2 = 0;
      for (int c = 0; c < 8; ++c) {
        int64_t c0, c1, c2;
        unpack(x, corner_row(x, b, c), c0, c1, c2);
        const uint64_t d = static_cast<uint64_t>(dv[c]);
        s0 += d * static_cast<uint64_t>(c0);
        s1 += d * static_cast<uint64_t>(c1);
        s2 += d * static_cast<uint64_t>(c2);
      }
      const double o_over_q = static_cast<double>(o_f) * p.qinv;
      int64_t r = acc[0] + mulred_float(static_cast<int64_t>(s0), o_f, o_over_q, q);
      acc[0] = r >= q ? r - q : r;
      r = acc[1] + mulred_float(static_cast<int64_t>(s1), o_f, o_over_q, q);
      acc[1] = r >= q ? r - q : r;
      r = acc[2] + mulred_float(static_cast<int64_t>(s2), o_f, o_over_q, q);
      acc[2] = r >= q ? r - q : r;
    }
  }
  static inline Acc merge(const Params& p, Acc t, Acc part) { return FixedArith::merge(p, t, part); }
};

//: Float ray sum S = Σ_i Δ·Σ_v D_v μ_v (the plain X-ray reference; a line integral).
struct RaySumArith {
  using Acc = double;
  static constexpr bool COMPOSITES = false;
  static constexpr bool PACKED = false;
  template <class V, class AL>
  static inline void add(const Params& p, Acc* acc, int nch, const Vox<V, AL>& x, uint64_t b,
                         const double w[8], double) {
    for (int ch = 0; ch < nch; ++ch) acc[ch] += p.step * channel_at(x, ch, b, w);
  }
  static inline Acc merge(const Params&, Acc t, Acc p) { return t + p; }
};

//: Secret-shared X-ray ray sum: S'_p += Σ_v round(D_v·Δ·10^f)·s_{v,p} mod q per sample
//: (a sum of reduced terms; the caller reduces mod q after the ray and proves c·q < 2^63).
struct XRayArith {
  using Acc = int64_t;
  static constexpr bool COMPOSITES = false;
  static constexpr bool PACKED = false;
  template <class V, class AL>
  static inline void add(const Params& p, Acc* acc, int nch, const Vox<V, AL>& x, uint64_t b,
                         const double w[8], double) {
    int64_t dv[8];
    fixed_weights(w, p.scale, dv);
    for (int ch = 0; ch < nch; ++ch) acc[ch] += reduce_float(channel_at_int(x, ch, b, dv), p.q, p.qinv);
  }
  static inline Acc merge(const Params&, Acc t, Acc p) { return t + p; }
};

SC_ISA_END
