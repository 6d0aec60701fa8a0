// Radio: the inter-UAV channel. Path loss with log-normal shadowing, inter-channel
// interference attenuation by spectral distance, SINR in the linear domain, and the
// decoded / detected / lost decision. UAV m transmits on channel m, carrier
// f_m = f_comm + m B / M.
#pragma once

#include <cstdint>
#include <vector>

#include "services/sim/config.hpp"

namespace isac::sim {

// Outcome of one transmission; the values are the status field of an adapted message.
enum class LinkStatus : int8_t { kLost = -1, kDetected = 0, kDecoded = 1 };

// "decoded", "detected" or "lost".
const char* link_status_name(LinkStatus status);

// Carrier of channel `channel` among `num_channels`, in Hz.
double channel_carrier_hz(const CommConfig& comm, int channel, int num_channels);

// Attenuation T(C_a, C_b) in dB: the table by |a - b|, then the 5 % rule.
double attenuation_db(const CommConfig& comm, int channel_a, int channel_b, int num_channels);

// Path loss in dB at `distance_m` (3-D, floored by the caller) plus a shadowing draw in dB.
double path_loss_db(const CommConfig& comm, double distance_m, double shadowing_db);

// Status for an SINR: decoded iff sinr >= g2, lost iff sinr <= g1, detected between.
LinkStatus link_status(const CommConfig& comm, double sinr_db);

// Precomputed per-swarm-size tables of the channel.
struct RadioModel {
  // Number of UAVs (and channels).
  int num_uavs = 0;
  // 10^(-T(C_a, C_b)/10), row a = channel of the message, column b = interferer.
  std::vector<double> attenuation_gain;
  // Channel-distance classes of message channel m: interferers l in [table_begin[m],
  // table_end[m]) are within the table's reach (|m - l| < table size) and weighed one by one;
  // [near_begin[m], table_begin[m]) and [table_end[m], near_end[m]) take the 5 % rule's near
  // gain, the rest (below near_begin[m], from near_end[m] on) the far gain. Both near runs are
  // contiguous because |f_m - f_l| / f_m grows with |m - l| in floating point too.
  std::vector<int> table_begin, table_end, near_begin, near_end;
  // 10^(-attenuation_near_db/10) and 10^(-attenuation_far_db/10).
  double near_gain = 0, far_gain = 0;
  // Noise power in mW.
  double noise_mw = 0;
  // Distances below this are floored (m).
  double min_distance_m = 1;
  // The channel parameters.
  CommConfig comm;
};

// Builds the tables for `num_uavs` UAVs.
RadioModel make_radio_model(const CommConfig& comm, int num_uavs, double min_distance_m);

// Receivers whose interference evaluate_radio sums side by side (one AVX-512 register of
// doubles); radio_scratch_doubles's block.
inline constexpr int kRadioReceiverBlock = 8;

// Doubles of scratch evaluate_radio needs for `num_uavs` UAVs: M * M received powers, and a
// block of eight receivers' copy of their powers, prefix and suffix sums (8 (3 M + 2)).
size_t radio_scratch_doubles(int num_uavs);

// Evaluates every ordered pair (tx m -> rx j), m != j. Inputs: positions (x, y, z per UAV),
// transmit power in dBm and whether each UAV transmits, shadowing in dB per ordered pair at
// [m * M + j]. Outputs at [m * M + j]: SINR in dB (-inf when m is silent) and status (lost
// when m is silent); diagonal entries are left untouched. `rx_mw_scratch` holds
// radio_scratch_doubles(M) doubles.
// Interference at j for m's message: sum over l not in {m, j} of P_r^{j,l} T(C_m, C_l), in mW,
// summed by channel-distance class (RadioModel): O(M^2 + M^2 * table size) per call, not
// O(M^3); equal to the pair-by-pair sum up to rounding. Eight receivers are summed side by
// side, with AVX-512 where the CPU has it; both codes give the same bits.
void evaluate_radio(const RadioModel& radio, const double* uav_xyz, const double* tx_power_dbm,
                    const uint8_t* transmits, const double* shadowing_db, double* rx_mw_scratch, double* sinr_db,
                    LinkStatus* status);

// evaluate_radio with its AVX-512 code (use_avx512, only where radio_uses_avx512()) or without.
void evaluate_radio(const RadioModel& radio, const double* uav_xyz, const double* tx_power_dbm,
                    const uint8_t* transmits, const double* shadowing_db, double* rx_mw_scratch, double* sinr_db,
                    LinkStatus* status, bool use_avx512);

// Whether evaluate_radio runs its AVX-512 code here.
bool radio_uses_avx512();

}  // namespace isac::sim
