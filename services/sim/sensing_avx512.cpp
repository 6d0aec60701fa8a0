// The AVX-512 part of select_sensed_links_ranked (compiled with -mavx512f -mavx512vl and
// -ffp-contract=off; called only where the CPU has them). It multiplies and compares exactly
// as the portable code does, so every value is the same bits.
#include <immintrin.h>

#include <cstdint>
#include <limits>

#include "services/sim/sensing.hpp"

namespace isac::sim::avx512 {

namespace {

// Keeps the best q_max of the n candidates (v, l) in rank order (value descending, index
// ascending) at the front: one insertion pass, the kept ones sorted.
int keep_best(double* v, int* l, int n, int q_max) {
  int kept = 0;
  for (int r = 0; r < n; ++r) {
    const double x = v[r];
    const int xl = l[r];
    int p;
    if (kept < q_max) {
      p = kept++;
    } else {
      if (!(x > v[q_max - 1] || (x == v[q_max - 1] && xl < l[q_max - 1]))) continue;
      p = q_max - 1;
    }
    while (p > 0 && (x > v[p - 1] || (x == v[p - 1] && xl < l[p - 1]))) {
      v[p] = v[p - 1];
      l[p] = l[p - 1];
      --p;
    }
    v[p] = x;
    l[p] = xl;
  }
  return kept;
}

// rank[c] = #{d < n : v[d] >= v[c]} - 1 for the candidates of kVectors vectors of eight (v
// padded with -inf): each v[d], broadcast, adds one to the lanes it reaches, in kVectors
// independent counts.
template <int kVectors>
inline void count_ranks(const double* v, int n, int64_t* rank) {
  __m512d vc[kVectors];
  __m512i at_least[kVectors];
  for (int j = 0; j < kVectors; ++j) {
    vc[j] = _mm512_load_pd(v + 8 * j);
    at_least[j] = _mm512_set1_epi64(-1);
  }
  const __m512i one = _mm512_set1_epi64(1);
  for (int d = 0; d < n; ++d) {
    const __m512d vd = _mm512_set1_pd(v[d]);
    for (int j = 0; j < kVectors; ++j) {
      at_least[j] = _mm512_mask_add_epi64(at_least[j], _mm512_cmp_pd_mask(vd, vc[j], _CMP_GE_OQ), at_least[j], one);
    }
  }
  for (int j = 0; j < kVectors; ++j) _mm512_store_si512(rank + 8 * j, at_least[j]);
}

}  // namespace

// Returns how many links it wrote (the rule's result), or -1 with nothing written when it
// cannot decide alone: two of the final candidates have equal values (the index decides, which
// the count here ignores), or q_max is above kMaxCandidates - 16. When the candidates fill the
// buffer, the best q_max are kept and the cut rises to the q_max-th value (every later link
// below it is behind q_max links).
int select_sensed_links_ranked(const double* gain_by_target, const double* best_bs_target, const double* leg,
                               int num_bs, int num_targets, double threshold, int q_max, int* sensed_out,
                               double* sensed_snr_out) {
  constexpr int kMaxCandidates = 64;
  constexpr int kTargetBlock = 256;
  const int K = num_bs, q = num_targets;
  alignas(64) int targets[kTargetBlock + 8];
  alignas(64) double v[kMaxCandidates + 16];
  alignas(64) int l[kMaxCandidates + 16];
  if (q_max > kMaxCandidates - 16) return -1;
  __m512d cut = _mm512_set1_pd(threshold);
  const __mmask8 bs_mask = static_cast<__mmask8>((1u << K) - 1);
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i bs_offset = _mm256_mullo_epi32(lane, _mm256_set1_epi32(q));  // k * q
  int n = 0;
  for (int i0 = 0; i0 < q; i0 += kTargetBlock) {
    const int i1 = q < i0 + kTargetBlock ? q : i0 + kTargetBlock;
    // Targets whose best BS reaches the threshold.
    int nt = 0;
    for (int i = i0; i < i1; i += 8) {
      const int left = i1 - i;
      const __mmask8 in = left >= 8 ? static_cast<__mmask8>(0xff) : static_cast<__mmask8>((1u << left) - 1);
      const __m512d p =
          _mm512_mul_pd(_mm512_maskz_loadu_pd(in, best_bs_target + i), _mm512_maskz_loadu_pd(in, leg + i));
      const __mmask8 reach = _mm512_mask_cmp_pd_mask(in, p, cut, _CMP_GE_OQ);
      _mm256_mask_compressstoreu_epi32(targets + nt, reach, _mm256_add_epi32(lane, _mm256_set1_epi32(i)));
      nt += __builtin_popcount(reach);
    }
    // Their links that reach it.
    for (int t = 0; t < nt; ++t) {
      const int i = targets[t];
      if (n + 8 > kMaxCandidates) {
        n = keep_best(v, l, n, q_max);
        cut = _mm512_set1_pd(v[q_max - 1]);
      }
      const __m512d g = _mm512_maskz_loadu_pd(bs_mask, gain_by_target + static_cast<size_t>(i) * K);
      const __m512d value = _mm512_mul_pd(g, _mm512_set1_pd(leg[i]));
      const __mmask8 reach = _mm512_mask_cmp_pd_mask(bs_mask, value, cut, _CMP_GE_OQ);
      _mm512_mask_compressstoreu_pd(v + n, reach, value);
      _mm256_mask_compressstoreu_epi32(l + n, reach, _mm256_add_epi32(bs_offset, _mm256_set1_epi32(i)));
      n += __builtin_popcount(reach);
    }
  }
  // rank(c) = #{d : v_d >= v_c} - 1: the ranks are 0 .. n - 1 when the values are distinct.
  // Counted eight candidates c at a time: each v_d, broadcast, adds one to the lanes it reaches.
  for (int d = n; d < n + 8; ++d) v[d] = -std::numeric_limits<double>::infinity();
  alignas(64) int64_t rank[kMaxCandidates + 8];
  switch ((n + 7) / 8) {
    case 0:
      break;
    case 1:
      count_ranks<1>(v, n, rank);
      break;
    case 2:
      count_ranks<2>(v, n, rank);
      break;
    case 3:
      count_ranks<3>(v, n, rank);
      break;
    case 4:
      count_ranks<4>(v, n, rank);
      break;
    case 5:
      count_ranks<5>(v, n, rank);
      break;
    case 6:
      count_ranks<6>(v, n, rank);
      break;
    case 7:
      count_ranks<7>(v, n, rank);
      break;
    default:
      count_ranks<8>(v, n, rank);
      break;
  }
  uint64_t seen = 0;
  for (int c = 0; c < n; ++c) seen |= uint64_t{1} << rank[c];
  if (seen != (n == 64 ? ~uint64_t{0} : (uint64_t{1} << n) - 1)) return -1;
  for (int c = 0; c < n; ++c) {
    if (rank[c] < q_max) {
      sensed_out[rank[c]] = l[c];
      sensed_snr_out[rank[c]] = v[c];
    }
  }
  return n < q_max ? n : q_max;
}

}  // namespace isac::sim::avx512
