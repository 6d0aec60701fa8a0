#include "services/sim/sensing.hpp"

#include <algorithm>
#include <cmath>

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

int select_sensed_links_factored(const double* bs_target, const double* best_bs_target, const double* leg, int num_bs,
                                 int num_targets, double threshold, int q_max, int* sensed_out,
                                 double* sensed_snr_out) {
  // Kept links sorted by (SNR descending, index ascending). Links arrive target-major here,
  // so the index is compared explicitly on ties.
  int n = 0;
  double cutoff = threshold;  // while n < q_max: the threshold; then the worst kept SNR
  for (int i = 0; i < num_targets; ++i) {
    const double li = leg[i];
    if (best_bs_target[i] * li < cutoff) continue;
    for (int k = 0; k < num_bs; ++k) {
      const int l = k * num_targets + i;
      const double v = bs_target[l] * li;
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

}  // namespace isac::sim
