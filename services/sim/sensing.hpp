// Sensing: the bistatic radar link budget of a (base station k, target i, UAV m) triple and
// the per-UAV resolution limit (which links a UAV can resolve in one step).
// gamma = P_tx + G_tx + G_r - P_n + 10 log10(c^2 / ((4 pi)^3 f_c^2)) + sigma_i - 20 log10(d_ki d_im).
#pragma once

#include <cstddef>
#include <cstdint>

#include "services/sim/config.hpp"

namespace isac::sim {

// Speed of light in m/s.
inline constexpr double kSpeedOfLightMps = 299792458.0;

// 10 log10(c^2 / ((4 pi)^3 f_c^2)) in dB; -72.383 dB at 28 GHz.
double sensing_constant_db(double carrier_hz);

// Every distance-independent term of the budget except the RCS:
// P_tx + G_tx + G_r - P_n + constant, in dB.
double sensing_budget_db(const SensingConfig& sensing, double uav_gain_dbi);

// Bistatic sensing SNR in dB for one triple (distances in metres, already floored).
double sensing_snr_db(double budget_db, double rcs_dbsm, double bs_target_distance_m, double target_uav_distance_m);

// Euclidean 3-D distance in metres.
double distance_m(const Vec3& a, const Vec3& b);

// Applies the resolution limit at one UAV. `snr` holds the SNR of its `num_links` links in
// any domain monotone in dB (dB or linear), link index = bs * num_targets + target, so that
// ascending index is the tie-break order (lower BS, then lower target). A link is sensed iff
// snr >= threshold (same domain) and its 1-based rank by descending snr is <= q_max.
// Writes the sensed link indices in rank order to `sensed_out` (capacity q_max) and returns
// how many there are. One pass, no allocation.
int select_sensed_links(const double* snr, int num_links, double threshold, int q_max, int* sensed_out);

// The same rule for links whose SNR factors as bs_target[k * q + i] * leg[i] (linear domain),
// evaluated lazily: a target whose best BS factor `best_bs_target[i]` cannot make the cut is
// skipped with all its K links. Writes the sensed link indices in rank order to `sensed_out` and their SNRs to
// `sensed_snr_out` (capacity q_max each); returns how many. Gives exactly the links that
// select_sensed_links gives on the full array of products.
int select_sensed_links_factored(const double* bs_target, const double* best_bs_target, const double* leg, int num_bs,
                                 int num_targets, double threshold, int q_max, int* sensed_out, double* sensed_snr_out);

// The same links as select_sensed_links_factored (the same indices and SNRs in the same
// order) from the gains laid out by target, gain_by_target[i * num_bs + k] = bs_target[k * q + i],
// found without data-dependent branches in the common case: the targets whose best BS reaches
// the threshold are gathered, then their links that reach it, and those are ranked by counting
// (equal values, which need the index, and many candidates take an exact insertion instead).
// With AVX-512 (checked at run time) a vectorised gather and count runs first and hands over to
// the portable code when it cannot decide; the portable code alone is
// select_sensed_links_ranked_portable. Both only multiply and compare, so the values are the
// same bits either way.
inline constexpr int kMaxRankedSelection = 96;
int select_sensed_links_ranked(const double* gain_by_target, const double* best_bs_target, const double* leg,
                               int num_bs, int num_targets, double threshold, int q_max, int* sensed_out,
                               double* sensed_snr_out);
int select_sensed_links_ranked_portable(const double* gain_by_target, const double* best_bs_target, const double* leg,
                                        int num_bs, int num_targets, double threshold, int q_max, int* sensed_out,
                                        double* sensed_snr_out);
// The world's per-step inputs of the selection: gain_by_target[i * K + k] =
// bs_target_gain[k * q + i] * rcs_lin[i] and best_bs_target[i] = the largest of target i's
// (from 0; the gains are positive). With AVX-512 and K = 4, eight targets at a time (the
// same products, so the same bits).
void scale_gains_by_target(const double* bs_target_gain, const double* rcs_lin, int num_bs, int num_targets,
                           double* gain_by_target, double* best_bs_target);

// x[i], y[i], z[i] = xyz[3i], xyz[3i + 1], xyz[3i + 2] for i < n (points by axis, for
// sense_uav_links); with AVX-512 eight points at a time.
void split_coordinates(const double* xyz, int n, double* x, double* y, double* z);

// Where one environment's sensing scratch (BatchState::scratch_snr) keeps each part, in doubles
// from its start, for num_bs = K base stations and num_targets = q targets.
struct SensingScratchLayout {
  // [K q] gain x RCS by target (scale_gains_by_target's gain_by_target, i * K + k).
  size_t gain_by_target = 0;
  // [q] each target's best BS factor (best_bs_target).
  size_t best_bs_target = 0;
  // [q] the linear RCS until the UAV loop, then 1 / d^2 (sense_uav_links's leg).
  size_t inv_d2 = 0;
  // [q] each the targets' x, y and z (split_coordinates).
  size_t target_x = 0, target_y = 0, target_z = 0;
  // Doubles in all: K q + 5 q.
  size_t doubles = 0;
};

// The layout of the sensing scratch of one environment.
constexpr SensingScratchLayout sensing_scratch_layout(int num_bs, int num_targets) {
  const size_t K = static_cast<size_t>(num_bs), q = static_cast<size_t>(num_targets);
  SensingScratchLayout layout;
  layout.gain_by_target = 0;
  layout.best_bs_target = layout.gain_by_target + K * q;
  layout.inv_d2 = layout.best_bs_target + q;
  layout.target_x = layout.inv_d2 + q;
  layout.target_y = layout.target_x + q;
  layout.target_z = layout.target_y + q;
  layout.doubles = layout.target_z + q;
  return layout;
}

// Doubles of sensing scratch per environment: K q + 5 q (sensing_scratch_layout).
constexpr size_t sensing_scratch_doubles(int num_bs, int num_targets) {
  return sensing_scratch_layout(num_bs, num_targets).doubles;
}

// One UAV's sensed links: select_sensed_links_ranked on leg[i] = 1 / max(|u - t_i|^2, min_d2),
// with dx = u_x - x_i etc. and |.|^2 = (dx dx + dy dy) + dz dz; target coordinates by axis.
// The AVX-512 code divides only for the targets that a division-free test with a margin far
// above rounding (best * (1 + 2^-40) >= cut * d^2) cannot rule out, then tests exactly, so the
// links and SNRs are the same bits. `leg` is q doubles of scratch for the portable path.
int sense_uav_links(const double* gain_by_target, const double* best_bs_target, const double* target_x,
                    const double* target_y, const double* target_z, const double* uav_xyz, double min_d2, int num_bs,
                    int num_targets, double threshold, int q_max, double* leg, int* sensed_out, double* sensed_snr_out);

// Splits link indices l = bs * q + target (the selection's order) into their base station and
// target without a division: floor(l / q) = (l * ceil(2^40 / q)) >> 40 exactly while l and q
// are below 2^20 (the error l * (ceil - 2^40 / q) / 2^40 < 2^-20 stays under 1 / q); larger
// scenes divide.
class LinkSplitter {
 public:
  LinkSplitter(int num_bs, int num_targets)
      : q_(num_targets),
        magic_(((uint64_t{1} << 40) + static_cast<uint64_t>(num_targets) - 1) / static_cast<uint64_t>(num_targets)),
        exact_(static_cast<int64_t>(num_bs) * num_targets < (int64_t{1} << 20)) {}
  // The base station of link l.
  int bs(int l) const { return exact_ ? static_cast<int>((static_cast<uint64_t>(l) * magic_) >> 40) : l / q_; }
  // The target of link l.
  int target(int l) const { return l - bs(l) * q_; }

 private:
  int q_;
  uint64_t magic_;
  bool exact_;
};

// Whether select_sensed_links_ranked runs its AVX-512 code on this CPU.
bool sensing_uses_avx512();

}  // namespace isac::sim
