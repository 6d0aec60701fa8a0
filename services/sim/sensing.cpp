#include "services/sim/sensing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace isac::sim {

double sensing_constant_db(double carrier_hz) {
  const double four_pi = 4.0 * M_PI;
  return 10.0 *
         std::log10(kSpeedOfLightMps * kSpeedOfLightMps / (four_pi * four_pi * four_pi * carrier_hz * carrier_hz));
}

double sensing_budget_db(const SensingConfig& sensing, double uav_gain_dbi) {
  return sensing.bs_tx_power_dbm + sensing.bs_gain_dbi + uav_gain_dbi - sensing.noise_dbm +
         sensing_constant_db(sensing.carrier_hz);
}

double sensing_snr_db(double budget_db, double rcs_dbsm, double bs_target_distance_m, double target_uav_distance_m) {
  return budget_db + rcs_dbsm - 20.0 * std::log10(bs_target_distance_m * target_uav_distance_m);
}

double distance_m(const Vec3& a, const Vec3& b) {
  const double dx = a.x_m - b.x_m, dy = a.y_m - b.y_m, dz = a.z_m - b.z_m;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

namespace {

// Inserts link l (SNR v) at or before slot p of the rank-sorted list, behind equal SNRs.
inline void insert_ranked(const double* snr, int* sorted, int p, int l, double v) {
  while (p > 0 && v > snr[sorted[p - 1]]) {
    sorted[p] = sorted[p - 1];
    --p;
  }
  sorted[p] = l;
}

}  // namespace

int select_sensed_links(const double* snr, int num_links, double threshold, int q_max, int* sensed_out) {
  // One pass in ascending link index keeps the best q_max candidates sorted by rank. A new
  // link has a higher index than every kept one, so it goes behind equal SNRs (tie-break)
  // and displaces the last kept link only when strictly better.
  int n = 0, l = 0;
  for (; l < num_links && n < q_max; ++l) {
    if (snr[l] >= threshold) insert_ranked(snr, sensed_out, n++, l, snr[l]);
  }
  if (n < q_max) return n;
  double cutoff = snr[sensed_out[q_max - 1]];
  constexpr int kBlock = 16;
  for (; l < num_links; l += kBlock) {
    const int end = l + kBlock < num_links ? l + kBlock : num_links;
    // Branch-free scan of a block; most blocks hold no better link.
    int better = 0;
    for (int b = l; b < end; ++b) better += snr[b] > cutoff ? 1 : 0;
    if (better == 0) continue;
    for (int b = l; b < end; ++b) {
      if (snr[b] > cutoff) {
        insert_ranked(snr, sensed_out, q_max - 1, b, snr[b]);
        cutoff = snr[sensed_out[q_max - 1]];
      }
    }
  }
  return n;
}

namespace {

// The one-pass selection of the best q_max links: a target whose best BS cannot reach the
// cutoff is skipped with all its links, the others are inserted into the kept links sorted by
// (SNR descending, index ascending); links arrive target-major, so the index is compared
// explicitly on ties. gain(i, k) is BS k's gain x RCS to target i, in either layout.
template <class Gain>
inline int select_by_insertion(const Gain& gain, const double* best_bs_target, const double* leg, int num_bs,
                               int num_targets, double threshold, int q_max, int* sensed_out, double* sensed_snr_out) {
  int n = 0;
  double cutoff = threshold;  // while n < q_max: the threshold; then the worst kept SNR
  for (int i = 0; i < num_targets; ++i) {
    const double li = leg[i];
    if (best_bs_target[i] * li < cutoff) continue;
    for (int k = 0; k < num_bs; ++k) {
      const int l = k * num_targets + i;
      const double v = gain(i, k) * li;
      if (v < cutoff) continue;
      int p;
      if (n < q_max) {
        p = n++;
      } else {
        if (v == cutoff && l > sensed_out[q_max - 1]) continue;
        p = q_max - 1;
      }
      while (p > 0 && (v > sensed_snr_out[p - 1] || (v == sensed_snr_out[p - 1] && l < sensed_out[p - 1]))) {
        sensed_out[p] = sensed_out[p - 1];
        sensed_snr_out[p] = sensed_snr_out[p - 1];
        --p;
      }
      sensed_out[p] = l;
      sensed_snr_out[p] = v;
      if (n == q_max) cutoff = sensed_snr_out[q_max - 1];
    }
  }
  return n;
}

}  // namespace

int select_sensed_links_factored(const double* bs_target, const double* best_bs_target, const double* leg, int num_bs,
                                 int num_targets, double threshold, int q_max, int* sensed_out,
                                 double* sensed_snr_out) {
  const auto by_bs = [&](int i, int k) { return bs_target[k * num_targets + i]; };
  return select_by_insertion(by_bs, best_bs_target, leg, num_bs, num_targets, threshold, q_max, sensed_out,
                             sensed_snr_out);
}

namespace {

// A gathered link: its value and index, ordered by (value descending, index ascending).
struct Candidate {
  double v;
  int l;
};

inline bool ranks_before(const Candidate& a, const Candidate& b) { return a.v > b.v || (a.v == b.v && a.l < b.l); }

// Keeps the best min(n, q_max) of c[0..n) in c[0..), in rank order; returns how many. One pass
// that holds the kept ones sorted and inserts a candidate only when it beats the last kept.
inline int keep_best(Candidate* c, int n, int q_max) {
  int kept = 0;
  for (int r = 0; r < n; ++r) {
    const Candidate x = c[r];
    int p;
    if (kept < q_max) {
      p = kept++;
    } else {
      if (!ranks_before(x, c[q_max - 1])) continue;
      p = q_max - 1;
    }
    while (p > 0 && ranks_before(x, c[p - 1])) {
      c[p] = c[p - 1];
      --p;
    }
    c[p] = x;
  }
  return kept;
}

// With n > q_max candidates, all at or above `cut`: drops candidates that cannot be among the
// best q_max. Dealt round-robin into q_max groups, the candidates' group maxima are q_max
// distinct links, so the lowest of them bounds the q_max-th best value from below: a
// candidate below it is behind q_max links (one equal to it stays: the index decides). Repeats
// while that removes candidates. Returns the new count and raises `cut` to the bound.
inline int drop_behind_q_max(Candidate* c, int n, int q_max, double& cut) {
  if (n <= q_max) return n;
  double group_max[kMaxRankedSelection];
  for (int g = 0; g < q_max; ++g) group_max[g] = c[g].v;
  for (int r = q_max, g = 0; r < n; ++r) {
    group_max[g] = std::max(group_max[g], c[r].v);
    g = g + 1 == q_max ? 0 : g + 1;
  }
  double bound = group_max[0];
  for (int g = 1; g < q_max; ++g) bound = std::min(bound, group_max[g]);
  if (!(bound > cut)) return n;
  cut = bound;
  int kept = 0;
  for (int r = 0; r < n; ++r) {
    c[kept] = c[r];
    kept += c[r].v >= bound ? 1 : 0;
  }
  return kept;
}

// Ranks up to 64 candidates by counting: rank(c) = #{d : v_d >= v_c} - 1, which orders them by
// value descending when no two values are equal. Writes the first min(n, q_max) in rank order
// and returns how many, or returns -1 (nothing written) when two values are equal (the index
// must decide) so that the caller ranks them exactly.
inline int rank_distinct(const Candidate* c, int n, int q_max, int* out_l, double* out_v) {
  double v[64];
  for (int r = 0; r < n; ++r) v[r] = c[r].v;
  int rank[64];
  uint64_t seen = 0;
  for (int a = 0; a < n; ++a) {
    const double va = v[a];
    int at_least = 0;
    for (int d = 0; d < n; ++d) at_least += v[d] >= va ? 1 : 0;
    rank[a] = at_least - 1;
    seen |= uint64_t{1} << rank[a];
  }
  if (seen != (n == 64 ? ~uint64_t{0} : (uint64_t{1} << n) - 1)) return -1;
  for (int a = 0; a < n; ++a) {
    if (rank[a] < q_max) {
      out_l[rank[a]] = c[a].l;
      out_v[rank[a]] = c[a].v;
    }
  }
  return n < q_max ? n : q_max;
}

}  // namespace

int select_sensed_links_ranked_portable(const double* gain_by_target, const double* best_bs_target, const double* leg,
                                        int num_bs, int num_targets, double threshold, int q_max, int* sensed_out,
                                        double* sensed_snr_out) {
  const int K = num_bs, q = num_targets;
  // The buffer holds at least 2 (q_max + K) candidates: room to refill after keeping q_max.
  constexpr int kCapacity = 4 * kMaxRankedSelection;
  Candidate local[kCapacity];
  std::vector<Candidate> large;
  Candidate* c = local;
  int capacity = kCapacity;
  if (q_max + K > kMaxRankedSelection) {
    large.resize(static_cast<size_t>(4) * (q_max + K));
    c = large.data();
    capacity = static_cast<int>(large.size());
  }
  // Refilled well before the buffer is full, so that the cut rises early in large scenes.
  const int soft_capacity = std::min(capacity, 4 * (q_max + K) + 32);
  constexpr int kTargetBlock = 128;
  int targets[kTargetBlock];
  int n = 0;
  double cut = threshold;  // every link below it is behind q_max links or below the threshold
  for (int i0 = 0; i0 < q; i0 += kTargetBlock) {
    const int i1 = std::min(q, i0 + kTargetBlock);
    // The targets whose best BS reaches the cut, gathered without a branch.
    int nt = 0;
    for (int i = i0; i < i1; ++i) {
      targets[nt] = i;
      nt += best_bs_target[i] * leg[i] >= cut ? 1 : 0;
    }
    for (int t = 0; t < nt; ++t) {
      const int i = targets[t];
      const double li = leg[i];
      if (n + K > soft_capacity) {
        n = drop_behind_q_max(c, n, q_max, cut);
        if (2 * n > soft_capacity) {
          n = keep_best(c, n, q_max);
          cut = c[q_max - 1].v;
        }
      }
      const double* g = gain_by_target + static_cast<size_t>(i) * K;
      for (int k = 0; k < K; ++k) {
        const double value = g[k] * li;
        c[n].v = value;
        c[n].l = k * q + i;
        n += value >= cut ? 1 : 0;
      }
    }
  }
  n = drop_behind_q_max(c, n, q_max, cut);
  if (n <= 64) {
    const int ranked = rank_distinct(c, n, q_max, sensed_out, sensed_snr_out);
    if (ranked >= 0) return ranked;
  }
  n = keep_best(c, n, q_max);
  for (int r = 0; r < n; ++r) {
    sensed_out[r] = c[r].l;
    sensed_snr_out[r] = c[r].v;
  }
  return n;
}

namespace avx512 {
int select_sensed_links_ranked(const double* gain_by_target, const double* best_bs_target, const double* leg,
                               int num_bs, int num_targets, double threshold, int q_max, int* sensed_out,
                               double* sensed_snr_out);
int sense_uav_links(const double* gain_by_target, const double* best_bs_target, const double* target_x,
                    const double* target_y, const double* target_z, const double* uav_xyz, double min_d2, int num_bs,
                    int num_targets, double threshold, int q_max, int* sensed_out, double* sensed_snr_out);
void scale_gains_by_target4(const double* bs_target_gain, const double* rcs_lin, int num_targets,
                            double* gain_by_target, double* best_bs_target);
void split_coordinates(const double* xyz, int n, double* x, double* y, double* z);
}  // namespace avx512

namespace {
const bool kAvx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
}  // namespace

bool sensing_uses_avx512() { return kAvx512; }

namespace {

// Scenes of at most this many links take select_by_insertion (measured crossovers on the
// world's inputs: about 100 links against the AVX-512 code, 200 against the portable one).
constexpr int kInsertionLinksAvx512 = 96, kInsertionLinksPortable = 192;

}  // namespace

int select_sensed_links_ranked(const double* gain_by_target, const double* best_bs_target, const double* leg,
                               int num_bs, int num_targets, double threshold, int q_max, int* sensed_out,
                               double* sensed_snr_out) {
  if (num_bs * num_targets <= (kAvx512 ? kInsertionLinksAvx512 : kInsertionLinksPortable)) {
    // select_sensed_links_factored's pass on the by-target layout: for small scenes its few
    // insertions cost less than gathering and counting.
    const auto by_target = [&](int i, int k) { return gain_by_target[i * num_bs + k]; };
    return select_by_insertion(by_target, best_bs_target, leg, num_bs, num_targets, threshold, q_max, sensed_out,
                               sensed_snr_out);
  }
  if (kAvx512 && num_bs <= 8) {
    const int n = avx512::select_sensed_links_ranked(gain_by_target, best_bs_target, leg, num_bs, num_targets,
                                                     threshold, q_max, sensed_out, sensed_snr_out);
    if (n >= 0) return n;
  }
  return select_sensed_links_ranked_portable(gain_by_target, best_bs_target, leg, num_bs, num_targets, threshold, q_max,
                                             sensed_out, sensed_snr_out);
}

void scale_gains_by_target(const double* bs_target_gain, const double* rcs_lin, int num_bs, int num_targets,
                           double* gain_by_target, double* best_bs_target) {
  const int K = num_bs, q = num_targets;
  if (kAvx512 && K == 4)
    return avx512::scale_gains_by_target4(bs_target_gain, rcs_lin, q, gain_by_target, best_bs_target);
  for (int i = 0; i < q; ++i) {
    double b = 0;
    for (int k = 0; k < K; ++k) {
      const double v = bs_target_gain[k * q + i] * rcs_lin[i];
      gain_by_target[i * K + k] = v;
      b = std::max(b, v);
    }
    best_bs_target[i] = b;
  }
}

int sense_uav_links(const double* gain_by_target, const double* best_bs_target, const double* target_x,
                    const double* target_y, const double* target_z, const double* uav_xyz, double min_d2, int num_bs,
                    int num_targets, double threshold, int q_max, double* leg, int* sensed_out,
                    double* sensed_snr_out) {
  if (kAvx512 && num_bs <= 8 && num_bs * num_targets > kInsertionLinksAvx512) {
    const int n = avx512::sense_uav_links(gain_by_target, best_bs_target, target_x, target_y, target_z, uav_xyz, min_d2,
                                          num_bs, num_targets, threshold, q_max, sensed_out, sensed_snr_out);
    if (n >= 0) return n;
  }
  for (int i = 0; i < num_targets; ++i) {
    const double dx = uav_xyz[0] - target_x[i], dy = uav_xyz[1] - target_y[i], dz = uav_xyz[2] - target_z[i];
    leg[i] = 1.0 / std::max(dx * dx + dy * dy + dz * dz, min_d2);
  }
  return select_sensed_links_ranked(gain_by_target, best_bs_target, leg, num_bs, num_targets, threshold, q_max,
                                    sensed_out, sensed_snr_out);
}

void split_coordinates(const double* xyz, int n, double* x, double* y, double* z) {
  if (kAvx512) return avx512::split_coordinates(xyz, n, x, y, z);
  for (int i = 0; i < n; ++i) {
    x[i] = xyz[3 * i];
    y[i] = xyz[3 * i + 1];
    z[i] = xyz[3 * i + 2];
  }
}

}  // namespace isac::sim
