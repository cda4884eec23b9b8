// SIMD lanes of the 8-corner gather (AVX-512 F/DQ/BW/VL: the kernels_avx512 build only).
//
// The time of a sample goes to the 8-corner channel sums (DESIGN §1, paper eq. 1). Two
// layouts, both bit-identical to the scalar code they replace:
//
// * channels as lanes (float compositing, fixed point): one masked load per corner reads
//   the voxel's C ≤ 4 channels into the lanes of one register (lanes ≥ C masked: they are
//   neither read nor faulted on), and the corner sum runs in every lane at once,
//     s = D_0·v_0;  s = s + D_1·v_1;  …;  s = s + D_7·v_7
//   in the scalar code's order, with the same IEEE operations per lane (no FMA: the build
//   has -ffp-contract=off and no fused intrinsic is used), so every lane holds exactly the
//   scalar result of its channel. Integer sums wrap mod 2^64 as the scalar uint64 sums do.
// * corners as lanes (the packed SR-MPVR pool): the two words of the 8 corners are gathered
//   into two 8-lane registers, unpacked lane-wise, multiplied by D^(d) and summed across
//   lanes: integer addition mod 2^64 is associative, so the order does not matter.
#pragma once

#if defined(__AVX512F__) && defined(__AVX512DQ__) && defined(__AVX512BW__) && defined(__AVX512VL__)
#define SC_LANES 1
#include <immintrin.h>

#include <cstdint>
#include <type_traits>

#include "isa.hpp"

SC_ISA_BEGIN

//: lanes 0 .. C−1 of a 4-lane register
inline __mmask8 lane_mask(int64_t C) { return static_cast<__mmask8>((1u << C) - 1u); }

//: the C ≤ 4 channels of one voxel (row pointer p) as float64 lanes, exactly
//: static_cast<double>(p[ch]) per lane; lanes ≥ C are 0 and their memory is not read
template <class V>
inline __m256d channels_pd(const V* p, __mmask8 m) {
  if constexpr (std::is_same_v<V, uint8_t>) {
    return _mm256_cvtepi32_pd(_mm_cvtepu8_epi32(_mm_maskz_loadu_epi8(m, p)));
  } else if constexpr (std::is_same_v<V, uint16_t>) {
    return _mm256_cvtepi32_pd(_mm_cvtepu16_epi32(_mm_maskz_loadu_epi16(m, p)));
  } else if constexpr (std::is_same_v<V, int16_t>) {
    return _mm256_cvtepi32_pd(_mm_cvtepi16_epi32(_mm_maskz_loadu_epi16(m, p)));
  } else if constexpr (std::is_same_v<V, int32_t>) {
    return _mm256_cvtepi32_pd(_mm_maskz_loadu_epi32(m, p));
  } else if constexpr (std::is_same_v<V, int64_t>) {
    return _mm256_cvtepi64_pd(_mm256_maskz_loadu_epi64(m, p));
  } else if constexpr (std::is_same_v<V, float>) {
    return _mm256_cvtps_pd(_mm_maskz_loadu_ps(m, p));
  } else {
    static_assert(std::is_same_v<V, double>);
    return _mm256_maskz_loadu_pd(m, p);
  }
}

//: Σ_c D_c·v_{c,ch} for every channel ch < C at once (channel_at's order per lane)
template <class V>
inline __m256d corner_sum_pd(const V* v, int64_t C, const uint64_t rows[8], const double w[8],
                             __mmask8 m) {
  __m256d s = _mm256_mul_pd(_mm256_set1_pd(w[0]), channels_pd(v + rows[0] * C, m));
  for (int c = 1; c < 8; ++c)
    s = _mm256_add_pd(s, _mm256_mul_pd(_mm256_set1_pd(w[c]), channels_pd(v + rows[c] * C, m)));
  return s;
}

//: Σ_c D_c^(d)·v_{c,ch} mod 2^64 for every int64 channel ch < C at once (channel_at_int)
inline __m256i corner_sum_epi64(const int64_t* v, int64_t C, const uint64_t rows[8],
                                const int64_t dv[8], __mmask8 m) {
  __m256i s = _mm256_setzero_si256();
  for (int c = 0; c < 8; ++c)
    s = _mm256_add_epi64(
        s, _mm256_mullo_epi64(_mm256_set1_epi64x(dv[c]), _mm256_maskz_loadu_epi64(m, v + rows[c] * C)));
  return s;
}

//: mulred_float per lane (field.hpp): x·c mod q for 0 <= x < 2^63 while x·c/q < 2^50
inline __m256i mulred_epi64(__m256i x, int64_t c, double c_over_q, int64_t q) {
  const __m256i h = _mm256_cvttpd_epi64(_mm256_mul_pd(_mm256_cvtepi64_pd(x), _mm256_set1_pd(c_over_q)));
  __m256i r = _mm256_sub_epi64(_mm256_mullo_epi64(x, _mm256_set1_epi64x(c)),
                               _mm256_mullo_epi64(h, _mm256_set1_epi64x(q)));
  const __m256i vq = _mm256_set1_epi64x(q);
  const __mmask8 neg = _mm256_cmplt_epi64_mask(r, _mm256_setzero_si256());
  const __mmask8 big = _mm256_cmpge_epi64_mask(r, vq);
  r = _mm256_mask_add_epi64(r, neg, r, vq);
  r = _mm256_mask_sub_epi64(r, big & static_cast<__mmask8>(~neg), r, vq);
  return r;
}

//: (acc + r) with one conditional subtraction of q per lane (acc, r in [0, q))
inline __m256i addmod1_epi64(__m256i acc, __m256i r, int64_t q) {
  const __m256i vq = _mm256_set1_epi64x(q);
  const __m256i s = _mm256_add_epi64(acc, r);
  return _mm256_mask_sub_epi64(s, _mm256_cmpge_epi64_mask(s, vq), s, vq);
}

SC_ISA_END

#endif
