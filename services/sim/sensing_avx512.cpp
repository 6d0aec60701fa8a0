// The AVX-512 part of select_sensed_links_ranked (compiled with -mavx512f -mavx512vl and
// -ffp-contract=off; called only where the CPU has them). It multiplies and compares exactly
// as the portable code does, so every value is the same bits.
// GCC 12's AVX-512 gather, shuffle and compress intrinsics start from _mm512_undefined_*(),
// which -Wmaybe-uninitialized reports when they inline (GCC bug 105593).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>

#include <cstdint>
#include <limits>

#include "services/sim/sensing.hpp"

namespace isac::sim::avx512 {

namespace {

// Writes the lanes of `v` selected by `keep` to p[0..popcount), and junk to the rest of
// p[0..8): a compress in registers and a full store, which later loads of p can forward from
// (a compressing store to memory cannot, and is slower). p needs room for eight.
inline void compress_store(double* p, __mmask8 keep, __m512d v) {
  _mm512_storeu_pd(p, _mm512_maskz_compress_pd(keep, v));
}
inline void compress_store(int* p, __mmask8 keep, __m256i v) {
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), _mm256_maskz_compress_epi32(keep, v));
}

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

// Mask of the first `left` of eight lanes.
inline __mmask8 first_lanes(int left) {
  return left >= 8 ? static_cast<__mmask8>(0xff) : static_cast<__mmask8>((1u << left) - 1);
}

// The links of the targets that reach the cut, fed target by target in ascending order, and
// their ranking: the second half of both entry points below.
class LinkRanker {
 public:
  static constexpr int kMaxCandidates = 64;

  LinkRanker(const double* gain_by_target, int num_bs, int num_targets, double threshold, int q_max)
      : gain_by_target_(gain_by_target),
        q_max_(q_max),
        bs_mask_(static_cast<__mmask8>((1u << num_bs) - 1)),
        num_bs_(num_bs),
        cut_(_mm512_set1_pd(threshold)) {
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    bs_offset_ = _mm256_mullo_epi32(lane, _mm256_set1_epi32(num_targets));  // k * q
  }

  // The current cut (the threshold, or the q_max-th value once the buffer filled).
  __m512d cut() const { return cut_; }

  // Adds the links at or above the cut of targets[0..count), in order; legs[t] is the 1 / d^2
  // of targets[t] (legs[targets[t]] when kLegsByTarget). The count stays in a register, so
  // a target's stores wait only for the previous target's popcount.
  template <bool kLegsByTarget>
  void add(const int* targets, const double* legs, int count) {
    int n = n_;
    __m512d cut = cut_;
    for (int t = 0; t < count; ++t) {
      if (n + 8 > kMaxCandidates) [[unlikely]] {
        n = keep_best(v_, l_, n, q_max_);
        cut = _mm512_set1_pd(v_[q_max_ - 1]);
      }
      const int i = targets[t];
      const __m512d g = _mm512_maskz_loadu_pd(bs_mask_, gain_by_target_ + static_cast<size_t>(i) * num_bs_);
      const __m512d value = _mm512_mul_pd(g, _mm512_set1_pd(kLegsByTarget ? legs[i] : legs[t]));
      const __mmask8 reach = _mm512_mask_cmp_pd_mask(bs_mask_, value, cut, _CMP_GE_OQ);
      compress_store(v_ + n, reach, value);
      compress_store(l_ + n, reach, _mm256_add_epi32(bs_offset_, _mm256_set1_epi32(i)));
      n += __builtin_popcount(reach);
    }
    n_ = n;
    cut_ = cut;
  }

  // Writes the best min(n, q_max) links in rank order and returns how many, or returns -1
  // with nothing written when two of them have equal values (the index decides, which the
  // count ignores).
  int finish(int* sensed_out, double* sensed_snr_out) {
    for (int d = n_; d < n_ + 8; ++d) v_[d] = -std::numeric_limits<double>::infinity();
    if (n_ > 16 && q_max_ <= 16) drop_behind_q_max();
    const int n = n_;
    if (n <= 16) return finish_up_to_16(sensed_out, sensed_snr_out);
    // rank(c) = #{d : v_d >= v_c} - 1: the ranks are 0 .. n - 1 when the values are distinct.
    // Counted eight candidates c at a time: each v_d, broadcast, adds one to the lanes it reaches.
    alignas(64) int64_t rank[kMaxCandidates + 8];
    switch ((n + 7) / 8) {
      case 0:
        break;
      case 1:
        count_ranks<1>(v_, n, rank);
        break;
      case 2:
        count_ranks<2>(v_, n, rank);
        break;
      case 3:
        count_ranks<3>(v_, n, rank);
        break;
      case 4:
        count_ranks<4>(v_, n, rank);
        break;
      case 5:
        count_ranks<5>(v_, n, rank);
        break;
      case 6:
        count_ranks<6>(v_, n, rank);
        break;
      case 7:
        count_ranks<7>(v_, n, rank);
        break;
      default:
        count_ranks<8>(v_, n, rank);
        break;
    }
    uint64_t seen = 0;
    for (int c = 0; c < n; ++c) seen |= uint64_t{1} << rank[c];
    if (seen != (n == 64 ? ~uint64_t{0} : (uint64_t{1} << n) - 1)) return -1;
    // Every candidate to its rank's place (no branch: whether a rank is kept is a coin toss to
    // the predictor), then the first q_max out.
    alignas(64) double by_rank_v[kMaxCandidates + 16];
    alignas(64) int by_rank_l[kMaxCandidates + 16];
    for (int c = 0; c < n; ++c) {
      by_rank_v[rank[c]] = v_[c];
      by_rank_l[rank[c]] = l_[c];
    }
    const int kept = n < q_max_ ? n : q_max_;
    for (int r = 0; r < kept; ++r) {
      sensed_out[r] = by_rank_l[r];
      sensed_snr_out[r] = by_rank_v[r];
    }
    return kept;
  }

 private:
  // finish() for at most 16 candidates, all in two registers: the counts, the check that the
  // ranks are distinct and the placing of the first q_max by scatter, without a loop over
  // candidates.
  int finish_up_to_16(int* sensed_out, double* sensed_snr_out) {
    const int n = n_;
    const __m512d v0 = _mm512_load_pd(v_), v1 = _mm512_load_pd(v_ + 8);
    __m512i rank0 = _mm512_set1_epi64(-1), rank1 = _mm512_set1_epi64(-1);
    const __m512i one = _mm512_set1_epi64(1);
    for (int d = 0; d < n; ++d) {
      const __m512d vd = _mm512_set1_pd(v_[d]);
      rank0 = _mm512_mask_add_epi64(rank0, _mm512_cmp_pd_mask(vd, v0, _CMP_GE_OQ), rank0, one);
      rank1 = _mm512_mask_add_epi64(rank1, _mm512_cmp_pd_mask(vd, v1, _CMP_GE_OQ), rank1, one);
    }
    const __mmask8 in0 = first_lanes(n), in1 = n > 8 ? first_lanes(n - 8) : static_cast<__mmask8>(0);
    const uint64_t seen = static_cast<uint64_t>(_mm512_reduce_or_epi64(
        _mm512_or_si512(_mm512_maskz_sllv_epi64(in0, one, rank0), _mm512_maskz_sllv_epi64(in1, one, rank1))));
    if (seen != (uint64_t{1} << n) - 1) return -1;
    const __m512i q_max = _mm512_set1_epi64(q_max_);
    const __mmask8 keep0 = in0 & _mm512_cmp_epi64_mask(rank0, q_max, _MM_CMPINT_LT);
    const __mmask8 keep1 = in1 & _mm512_cmp_epi64_mask(rank1, q_max, _MM_CMPINT_LT);
    _mm512_mask_i64scatter_pd(sensed_snr_out, keep0, rank0, v0, 8);
    _mm512_mask_i64scatter_pd(sensed_snr_out, keep1, rank1, v1, 8);
    _mm512_mask_i64scatter_epi32(sensed_out, keep0, rank0, _mm256_load_si256(reinterpret_cast<const __m256i*>(l_)), 4);
    _mm512_mask_i64scatter_epi32(sensed_out, keep1, rank1, _mm256_load_si256(reinterpret_cast<const __m256i*>(l_ + 8)),
                                 4);
    return n < q_max_ ? n : q_max_;
  }

  // With more than 16 candidates and q_max <= 16: drops those that cannot be among the best
  // q_max. Dealt into 16 groups by position (c mod 16; each has a candidate), the groups'
  // maxima are 16 distinct links; the largest maximum that q_max of them reach bounds the
  // q_max-th best value from below, and a candidate below it is behind q_max links. Equal ones
  // stay (the index decides). The survivors keep their order; v_ is padded with -inf again.
  void drop_behind_q_max() {
    const int vectors = (n_ + 7) / 8;
    __m512d group_max[2] = {_mm512_load_pd(v_), _mm512_load_pd(v_ + 8)};
    for (int j = 2; j < vectors; ++j) group_max[j & 1] = _mm512_max_pd(group_max[j & 1], _mm512_load_pd(v_ + 8 * j));
    alignas(64) double maxima[16];
    _mm512_store_pd(maxima, group_max[0]);
    _mm512_store_pd(maxima + 8, group_max[1]);
    __m512i reached[2] = {_mm512_setzero_si512(), _mm512_setzero_si512()};
    const __m512i one = _mm512_set1_epi64(1);
    for (int b = 0; b < 16; ++b) {
      const __m512d m = _mm512_set1_pd(maxima[b]);
      for (int h = 0; h < 2; ++h) {
        reached[h] =
            _mm512_mask_add_epi64(reached[h], _mm512_cmp_pd_mask(m, group_max[h], _CMP_GE_OQ), reached[h], one);
      }
    }
    const __m512i need = _mm512_set1_epi64(q_max_);
    const __mmask8 bounds0 = _mm512_cmp_epi64_mask(reached[0], need, _MM_CMPINT_NLT);
    const __mmask8 bounds1 = _mm512_cmp_epi64_mask(reached[1], need, _MM_CMPINT_NLT);
    const double minus_inf = -std::numeric_limits<double>::infinity();
    const double bound =
        _mm512_reduce_max_pd(_mm512_max_pd(_mm512_mask_mov_pd(_mm512_set1_pd(minus_inf), bounds0, group_max[0]),
                                           _mm512_mask_mov_pd(_mm512_set1_pd(minus_inf), bounds1, group_max[1])));
    const __m512d cut = _mm512_set1_pd(bound);
    int kept = 0;
    for (int j = 0; j < vectors; ++j) {
      const __m512d v = _mm512_load_pd(v_ + 8 * j);
      const __m256i l = _mm256_load_si256(reinterpret_cast<const __m256i*>(l_ + 8 * j));
      const __mmask8 keep = _mm512_cmp_pd_mask(v, cut, _CMP_GE_OQ);
      compress_store(v_ + kept, keep, v);
      compress_store(l_ + kept, keep, l);
      kept += __builtin_popcount(keep);
    }
    n_ = kept;
    for (int d = n_; d < n_ + 8; ++d) v_[d] = minus_inf;
  }

  const double* gain_by_target_;
  int q_max_;
  __mmask8 bs_mask_;
  int num_bs_;
  __m512d cut_;
  __m256i bs_offset_;
  int n_ = 0;
  alignas(64) double v_[kMaxCandidates + 16];
  alignas(64) int l_[kMaxCandidates + 16];
};

}  // namespace

// Returns how many links it wrote (the rule's result), or -1 with nothing written when it
// cannot decide alone: two of the final candidates have equal values (the index decides, which
// the count here ignores), or q_max is above kMaxCandidates - 16. When the candidates fill the
// buffer, the best q_max are kept and the cut rises to the q_max-th value (every later link
// below it is behind q_max links).
int select_sensed_links_ranked(const double* gain_by_target, const double* best_bs_target, const double* leg,
                               int num_bs, int num_targets, double threshold, int q_max, int* sensed_out,
                               double* sensed_snr_out) {
  constexpr int kTargetBlock = 256;
  const int q = num_targets;
  alignas(64) int targets[kTargetBlock + 8];
  if (q_max > LinkRanker::kMaxCandidates - 16) return -1;
  LinkRanker ranker(gain_by_target, num_bs, num_targets, threshold, q_max);
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (int i0 = 0; i0 < q; i0 += kTargetBlock) {
    const int i1 = q < i0 + kTargetBlock ? q : i0 + kTargetBlock;
    // Targets whose best BS reaches the cut.
    const __m512d cut = ranker.cut();
    int nt = 0;
    for (int i = i0; i < i1; i += 8) {
      const __mmask8 in = first_lanes(i1 - i);
      const __m512d p =
          _mm512_mul_pd(_mm512_maskz_loadu_pd(in, best_bs_target + i), _mm512_maskz_loadu_pd(in, leg + i));
      const __mmask8 reach = _mm512_mask_cmp_pd_mask(in, p, cut, _CMP_GE_OQ);
      compress_store(targets + nt, reach, _mm256_add_epi32(lane, _mm256_set1_epi32(i)));
      nt += __builtin_popcount(reach);
    }
    // Their links that reach it.
    ranker.add<true>(targets, leg, nt);
  }
  return ranker.finish(sensed_out, sensed_snr_out);
}

// The same links as select_sensed_links_ranked on leg[i] = 1 / max(|u - t_i|^2, min_d2), with
// the division done only for the targets that pass a division-free test first:
// best * (1 + 2^-40) >= cut * d^2 holds for every target whose exact best * (1 / d^2) >= cut
// (the two differ by a few roundings, far below 2^-40), so no target is lost, and the exact
// test then runs on the same bits as the portable code. Returns -1 as that function does.
int sense_uav_links(const double* gain_by_target, const double* best_bs_target, const double* target_x,
                    const double* target_y, const double* target_z, const double* uav_xyz, double min_d2, int num_bs,
                    int num_targets, double threshold, int q_max, int* sensed_out, double* sensed_snr_out) {
  constexpr int kTargetBlock = 256;
  const int q = num_targets;
  alignas(64) int maybe[kTargetBlock + 8];
  alignas(64) double maybe_d2[kTargetBlock + 8];
  alignas(64) int targets[kTargetBlock + 8];
  alignas(64) double legs[kTargetBlock + 8];
  if (q_max > LinkRanker::kMaxCandidates - 16) return -1;
  LinkRanker ranker(gain_by_target, num_bs, num_targets, threshold, q_max);
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m512d ux = _mm512_set1_pd(uav_xyz[0]), uy = _mm512_set1_pd(uav_xyz[1]), uz = _mm512_set1_pd(uav_xyz[2]);
  const __m512d floor_d2 = _mm512_set1_pd(min_d2), margin = _mm512_set1_pd(1.0 + 0x1p-40);
  for (int i0 = 0; i0 < q; i0 += kTargetBlock) {
    const int i1 = q < i0 + kTargetBlock ? q : i0 + kTargetBlock;
    const __m512d cut = ranker.cut();
    // d^2 as the scalar code has it: (dx dx + dy dy) + dz dz, floored; the targets that may reach.
    int nm = 0;
    for (int i = i0; i < i1; i += 8) {
      const __mmask8 in = first_lanes(i1 - i);
      const __m512d dx = _mm512_sub_pd(ux, _mm512_maskz_loadu_pd(in, target_x + i));
      const __m512d dy = _mm512_sub_pd(uy, _mm512_maskz_loadu_pd(in, target_y + i));
      const __m512d dz = _mm512_sub_pd(uz, _mm512_maskz_loadu_pd(in, target_z + i));
      const __m512d d2 = _mm512_max_pd(
          _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz)), floor_d2);
      const __m512d best = _mm512_maskz_loadu_pd(in, best_bs_target + i);
      const __mmask8 may = _mm512_mask_cmp_pd_mask(in, _mm512_mul_pd(best, margin), _mm512_mul_pd(cut, d2), _CMP_GE_OQ);
      compress_store(maybe_d2 + nm, may, d2);
      compress_store(maybe + nm, may, _mm256_add_epi32(lane, _mm256_set1_epi32(i)));
      nm += __builtin_popcount(may);
    }
    // Their exact 1 / d^2 and the exact test of select_sensed_links_ranked.
    int nt = 0;
    for (int c = 0; c < nm; c += 8) {
      const __mmask8 in = first_lanes(nm - c);
      const __m256i index = _mm256_maskz_loadu_epi32(in, maybe + c);
      const __m512d leg =
          _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_mask_loadu_pd(_mm512_set1_pd(1.0), in, maybe_d2 + c));
      const __m512d best = _mm512_mask_i32gather_pd(_mm512_setzero_pd(), in, index, best_bs_target, 8);
      const __mmask8 reach = _mm512_mask_cmp_pd_mask(in, _mm512_mul_pd(best, leg), cut, _CMP_GE_OQ);
      compress_store(legs + nt, reach, leg);
      compress_store(targets + nt, reach, index);
      nt += __builtin_popcount(reach);
    }
    ranker.add<false>(targets, legs, nt);
  }
  return ranker.finish(sensed_out, sensed_snr_out);
}

void scale_gains_by_target4(const double* bs_target_gain, const double* rcs_lin, int num_targets,
                            double* gain_by_target, double* best_bs_target) {
  const int q = num_targets;
  const __m512i first_halves = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11);
  const __m512i second_halves = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
  int i = 0;
  for (; i + 8 <= q; i += 8) {
    const __m512d r = _mm512_loadu_pd(rcs_lin + i);
    const __m512d v0 = _mm512_mul_pd(_mm512_loadu_pd(bs_target_gain + i), r);
    const __m512d v1 = _mm512_mul_pd(_mm512_loadu_pd(bs_target_gain + q + i), r);
    const __m512d v2 = _mm512_mul_pd(_mm512_loadu_pd(bs_target_gain + 2 * q + i), r);
    const __m512d v3 = _mm512_mul_pd(_mm512_loadu_pd(bs_target_gain + 3 * q + i), r);
    // std::max(b, v) from b = 0: the largest (the values are positive, never NaN).
    const __m512d best =
        _mm512_max_pd(_mm512_max_pd(_mm512_max_pd(_mm512_max_pd(_mm512_setzero_pd(), v0), v1), v2), v3);
    _mm512_storeu_pd(best_bs_target + i, best);
    // Transposed to target-major: [a0 b0 c0 d0 a1 b1 c1 d1], ... for BS a, b, c, d.
    const __m512d t0 = _mm512_unpacklo_pd(v0, v1), t1 = _mm512_unpackhi_pd(v0, v1);
    const __m512d t2 = _mm512_unpacklo_pd(v2, v3), t3 = _mm512_unpackhi_pd(v2, v3);
    const __m512d u0 = _mm512_permutex2var_pd(t0, first_halves, t2), u1 = _mm512_permutex2var_pd(t1, first_halves, t3);
    const __m512d u2 = _mm512_permutex2var_pd(t0, second_halves, t2),
                  u3 = _mm512_permutex2var_pd(t1, second_halves, t3);
    double* out = gain_by_target + static_cast<size_t>(i) * 4;
    _mm512_storeu_pd(out, _mm512_shuffle_f64x2(u0, u1, 0x44));
    _mm512_storeu_pd(out + 8, _mm512_shuffle_f64x2(u0, u1, 0xee));
    _mm512_storeu_pd(out + 16, _mm512_shuffle_f64x2(u2, u3, 0x44));
    _mm512_storeu_pd(out + 24, _mm512_shuffle_f64x2(u2, u3, 0xee));
  }
  for (; i < q; ++i) {
    double b = 0;
    for (int k = 0; k < 4; ++k) {
      const double v = bs_target_gain[k * q + i] * rcs_lin[i];
      gain_by_target[i * 4 + k] = v;
      b = b < v ? v : b;  // std::max(b, v), without instantiating it in this unit
    }
    best_bs_target[i] = b;
  }
}

void split_coordinates(const double* xyz, int n, double* x, double* y, double* z) {
  // Eight points are three vectors a = x0 y0 z0 x1 y1 z1 x2 y2, b = z2 x3 y3 z3 x4 y4 z4 x5,
  // c = y5 z5 x6 y6 z6 x7 y7 z7; each axis is two two-source permutes.
  const __m512i x_ab = _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0), x_c = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13);
  const __m512i y_ab = _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0), y_c = _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14);
  const __m512i z_ab = _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0), z_c = _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m512d a = _mm512_loadu_pd(xyz + 3 * i), b = _mm512_loadu_pd(xyz + 3 * i + 8),
                  c = _mm512_loadu_pd(xyz + 3 * i + 16);
    _mm512_storeu_pd(x + i, _mm512_permutex2var_pd(_mm512_permutex2var_pd(a, x_ab, b), x_c, c));
    _mm512_storeu_pd(y + i, _mm512_permutex2var_pd(_mm512_permutex2var_pd(a, y_ab, b), y_c, c));
    _mm512_storeu_pd(z + i, _mm512_permutex2var_pd(_mm512_permutex2var_pd(a, z_ab, b), z_c, c));
  }
  for (; i < n; ++i) {
    x[i] = xyz[3 * i];
    y[i] = xyz[3 * i + 1];
    z[i] = xyz[3 * i + 2];
  }
}

}  // namespace isac::sim::avx512
