// The AVX-512 part of evaluate_radio (compiled with -mavx512f -mavx512vl and -ffp-contract=off;
// called only where the CPU has them): a block of eight receivers' interference, one receiver
// per lane, and the received dBm and the SINRs and statuses eight links at a time, with the
// portable code's multiplies, adds and comparisons in the same order, so every value is the
// same bits.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <limits>

#include "services/sim/fast_math.hpp"
#include "services/sim/radio.hpp"

namespace isac::sim::avx512 {

namespace {

// Lanes j0 .. j0 + 7 that are below M and not the diagonal entry `own`.
inline __mmask8 links_mask(int j0, int M, int own) {
  const int lanes = M - j0;
  __mmask8 m = static_cast<__mmask8>(lanes >= 8 ? 0xFF : (1u << lanes) - 1);
  if (own >= j0 && own < j0 + 8) m = static_cast<__mmask8>(m & ~(1u << (own - j0)));
  return m;
}

}  // namespace

// interference_block_portable (radio.cpp) on registers: lanes are the receivers j0 .. j0 + 7.
void interference_block(const RadioModel& radio, const uint8_t* transmits, int j0, int lanes, double* mw, double* slab,
                        double* prefix, double* suffix) {
  constexpr int B = kRadioReceiverBlock;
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

// received_dbm_portable (radio.cpp) on registers.
void received_dbm(const RadioModel& radio, const double* tx_power_dbm, const double* shadowing_db, double* rx,
                  double* sinr_db) {
  const int M = radio.num_uavs;
  const CommConfig& comm = radio.comm;
  const double gains_dbi = 2 * comm.antenna_gain_dbi;
  const __m512d intercept = _mm512_set1_pd(comm.path_loss_intercept_db);
  const __m512d slope = _mm512_set1_pd(comm.path_loss_slope_db);
  const __m512d ln10_over_10 = _mm512_set1_pd(kLn10Over10), placeholder = _mm512_set1_pd(-1.0);
  for (int l = 0; l < M; ++l) {
    const __m512d base = _mm512_set1_pd(tx_power_dbm[l] + gains_dbi);
    double* rx_l = rx + static_cast<size_t>(l) * M;
    double* sinr_l = sinr_db + static_cast<size_t>(l) * M;
    const double* shadow_l = shadowing_db + static_cast<size_t>(l) * M;
    for (int j0 = 0; j0 < M; j0 += 8) {
      const __mmask8 in = links_mask(j0, M, -1), links = links_mask(j0, M, l);
      const __m512d mean_loss = _mm512_add_pd(intercept, _mm512_mul_pd(slope, _mm512_maskz_loadu_pd(in, rx_l + j0)));
      const __m512d dbm = _mm512_sub_pd(base, _mm512_add_pd(mean_loss, _mm512_maskz_loadu_pd(in, shadow_l + j0)));
      _mm512_mask_storeu_pd(sinr_l + j0, links, dbm);
      _mm512_mask_storeu_pd(rx_l + j0, in, _mm512_mask_blend_pd(links, placeholder, _mm512_mul_pd(dbm, ln10_over_10)));
    }
  }
}

// sinr_and_status_portable (radio.cpp) on registers.
void sinr_and_status(const RadioModel& radio, const uint8_t* transmits, const double* rx, double* sinr_db,
                     LinkStatus* status) {
  const int M = radio.num_uavs;
  const CommConfig& comm = radio.comm;
  const __m512d ten = _mm512_set1_pd(10.0), minus_inf = _mm512_set1_pd(-std::numeric_limits<double>::infinity());
  const __m512d decoded_db = _mm512_set1_pd(comm.sinr_decoded_db), lost_db = _mm512_set1_pd(comm.sinr_lost_db);
  const __m512i lost = _mm512_set1_epi64(static_cast<int>(LinkStatus::kLost));
  const __m512i detected = _mm512_set1_epi64(static_cast<int>(LinkStatus::kDetected));
  const __m512i decoded = _mm512_set1_epi64(static_cast<int>(LinkStatus::kDecoded));
  for (int m = 0; m < M; ++m) {
    double* sinr_m = sinr_db + static_cast<size_t>(m) * M;
    int8_t* status_m = reinterpret_cast<int8_t*>(status) + static_cast<size_t>(m) * M;
    const double* rx_m = rx + static_cast<size_t>(m) * M;
    for (int j0 = 0; j0 < M; j0 += 8) {
      const __mmask8 links = links_mask(j0, M, m);
      if (!transmits[m]) {
        _mm512_mask_storeu_pd(sinr_m + j0, links, minus_inf);
        _mm512_mask_cvtepi64_storeu_epi8(status_m + j0, links, lost);
        continue;
      }
      const __m512d sinr = _mm512_sub_pd(_mm512_maskz_loadu_pd(links, sinr_m + j0),
                                         _mm512_mul_pd(ten, _mm512_maskz_loadu_pd(links, rx_m + j0)));
      _mm512_mask_storeu_pd(sinr_m + j0, links, sinr);
      // link_status: decoded iff sinr >= g2, else detected iff sinr > g1, else lost.
      __m512i st = _mm512_mask_mov_epi64(lost, _mm512_cmp_pd_mask(sinr, lost_db, _CMP_GT_OQ), detected);
      st = _mm512_mask_mov_epi64(st, _mm512_cmp_pd_mask(sinr, decoded_db, _CMP_GE_OQ), decoded);
      _mm512_mask_cvtepi64_storeu_epi8(status_m + j0, links, st);
    }
  }
}

}  // namespace isac::sim::avx512
