// The AVX-512 part of evaluate_radio (compiled with -mavx512f -mavx512vl and -ffp-contract=off;
// called only where the CPU has them): a block of eight receivers' interference, one receiver
// per lane, with the portable block's multiplies and adds in the same order, so every value is
// the same bits.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "services/sim/radio.hpp"

namespace isac::sim::avx512 {

// interference_block_portable (radio.cpp) on registers: lanes are the receivers j0 .. j0 + 7.
void interference_block(const RadioModel& radio, const uint8_t* transmits, int j0, int lanes, double* mw, double* slab,
                        double* prefix, double* suffix) {
  constexpr int B = 8;
  const int M = radio.num_uavs;
  const __mmask8 live = static_cast<__mmask8>(lanes >= B ? 0xFF : (1u << lanes) - 1);
  // The block's powers, copied to a contiguous slab, and their prefix sums on the way.
  __m512d run = _mm512_setzero_pd();
  _mm512_storeu_pd(prefix, run);
  for (int l = 0; l < M; ++l) {
    const __m512d p = _mm512_maskz_loadu_pd(live, mw + static_cast<size_t>(l) * M + j0);
    _mm512_storeu_pd(slab + l * B, p);
    run = _mm512_add_pd(run, p);
    _mm512_storeu_pd(prefix + (l + 1) * B, run);
  }
  run = _mm512_setzero_pd();
  _mm512_storeu_pd(suffix + M * B, run);
  for (int l = M - 1; l >= 0; --l) {
    run = _mm512_add_pd(run, _mm512_loadu_pd(slab + l * B));
    _mm512_storeu_pd(suffix + l * B, run);
  }
  const __m512d placeholder = _mm512_set1_pd(1.5);
  const __m512d near_gain = _mm512_set1_pd(radio.near_gain), far_gain = _mm512_set1_pd(radio.far_gain);
  const __m512d noise_mw = _mm512_set1_pd(radio.noise_mw);
  for (int m = 0; m < M; ++m) {
    double* out = mw + static_cast<size_t>(m) * M + j0;
    if (!transmits[m]) {
      _mm512_mask_storeu_pd(out, live, placeholder);
      continue;
    }
    const double* att = &radio.attenuation_gain[static_cast<size_t>(m) * M];
    const int tb = radio.table_begin[m], te = radio.table_end[m], nb = radio.near_begin[m], ne = radio.near_end[m];
    __m512d acc = _mm512_setzero_pd();
    for (int l = tb; l < m; ++l) {
      acc = _mm512_add_pd(acc, _mm512_mul_pd(_mm512_loadu_pd(slab + l * B), _mm512_set1_pd(att[l])));
    }
    for (int l = m + 1; l < te; ++l) {
      acc = _mm512_add_pd(acc, _mm512_mul_pd(_mm512_loadu_pd(slab + l * B), _mm512_set1_pd(att[l])));
    }
    const __m512d near_sum =
        _mm512_add_pd(_mm512_sub_pd(_mm512_loadu_pd(prefix + tb * B), _mm512_loadu_pd(prefix + nb * B)),
                      _mm512_sub_pd(_mm512_loadu_pd(suffix + te * B), _mm512_loadu_pd(suffix + ne * B)));
    acc = _mm512_add_pd(acc, _mm512_mul_pd(near_gain, near_sum));
    const __m512d far_sum = _mm512_add_pd(_mm512_loadu_pd(prefix + nb * B), _mm512_loadu_pd(suffix + ne * B));
    acc = _mm512_add_pd(acc, _mm512_mul_pd(far_gain, far_sum));
    __m512d result = _mm512_add_pd(acc, noise_mw);
    const int own_lane = m - j0;
    if (own_lane >= 0 && own_lane < B) {
      result = _mm512_mask_blend_pd(static_cast<__mmask8>(1u << own_lane), result, placeholder);
    }
    _mm512_mask_storeu_pd(out, live, result);
  }
}

}  // namespace isac::sim::avx512
