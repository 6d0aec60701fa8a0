#include "services/sim/radio.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "services/sim/fast_math.hpp"

namespace isac::sim {

const char* link_status_name(LinkStatus status) {
  switch (status) {
    case LinkStatus::kDecoded:
      return "decoded";
    case LinkStatus::kDetected:
      return "detected";
    case LinkStatus::kLost:
      return "lost";
  }
  return "?";
}

double channel_carrier_hz(const CommConfig& comm, int channel, int num_channels) {
  return comm.carrier_hz + channel * comm.bandwidth_hz / num_channels;
}

double attenuation_db(const CommConfig& comm, int channel_a, int channel_b, int num_channels) {
  const int spectral_distance = std::abs(channel_a - channel_b);
  if (spectral_distance < static_cast<int>(comm.attenuation_db.size())) {
    return comm.attenuation_db[spectral_distance];
  }
  const double fa = channel_carrier_hz(comm, channel_a, num_channels);
  const double fb = channel_carrier_hz(comm, channel_b, num_channels);
  return std::abs(fa - fb) / fa <= comm.near_fraction ? comm.attenuation_near_db : comm.attenuation_far_db;
}

double path_loss_db(const CommConfig& comm, double distance_m, double shadowing_db) {
  return comm.path_loss_intercept_db + comm.path_loss_slope_db * std::log10(distance_m) + shadowing_db;
}

LinkStatus link_status(const CommConfig& comm, double sinr_db) {
  if (sinr_db >= comm.sinr_decoded_db) return LinkStatus::kDecoded;
  if (sinr_db > comm.sinr_lost_db) return LinkStatus::kDetected;
  return LinkStatus::kLost;
}

RadioModel make_radio_model(const CommConfig& comm, int num_uavs, double min_distance_m) {
  RadioModel r;
  r.num_uavs = num_uavs;
  r.comm = comm;
  r.min_distance_m = min_distance_m;
  r.noise_mw = std::pow(10.0, comm.noise_dbm / 10.0);
  r.near_gain = std::pow(10.0, -comm.attenuation_near_db / 10.0);
  r.far_gain = std::pow(10.0, -comm.attenuation_far_db / 10.0);
  r.attenuation_gain.resize(static_cast<size_t>(num_uavs) * num_uavs);
  for (int a = 0; a < num_uavs; ++a) {
    for (int b = 0; b < num_uavs; ++b) {
      r.attenuation_gain[a * num_uavs + b] = std::pow(10.0, -attenuation_db(comm, a, b, num_uavs) / 10.0);
    }
  }
  const int table_size = static_cast<int>(comm.attenuation_db.size());
  const auto is_near = [&](int a, int b) {
    const double fa = channel_carrier_hz(comm, a, num_uavs), fb = channel_carrier_hz(comm, b, num_uavs);
    return std::abs(fa - fb) / fa <= comm.near_fraction;
  };
  for (int m = 0; m < num_uavs; ++m) {
    const int begin = std::max(0, m - table_size + 1), end = std::min(num_uavs, m + table_size);
    int near_begin = begin, near_end = end;
    while (near_begin > 0 && is_near(m, near_begin - 1)) --near_begin;
    while (near_end < num_uavs && is_near(m, near_end)) ++near_end;
    r.table_begin.push_back(begin);
    r.table_end.push_back(end);
    r.near_begin.push_back(near_begin);
    r.near_end.push_back(near_end);
  }
  return r;
}

size_t radio_scratch_doubles(int num_uavs) {
  const size_t M = static_cast<size_t>(num_uavs);
  return M * M + kRadioReceiverBlock * (M + 2 * (M + 1));
}

namespace {

// The interference plus noise on every sender's message at receivers j0 .. j0 + lanes - 1, in
// place of their received powers mw[l * M + j] (0 for silent senders and l = j): for each
// receiver the same sums in the same order as the pair-class rule of evaluate_radio, eight
// receivers side by side. slab, prefix and suffix are scratch of kRadioReceiverBlock * M,
// kRadioReceiverBlock * (M + 1) and kRadioReceiverBlock * (M + 1) doubles. radio_avx512.cpp does the
// same operations on registers.
void interference_block_portable(const RadioModel& radio, const uint8_t* transmits, int j0, int lanes, double* mw,
                                 double* slab, double* prefix, double* suffix) {
  constexpr int B = kRadioReceiverBlock;
  const int M = radio.num_uavs;
  for (int l = 0; l < M; ++l) {
    for (int k = 0; k < B; ++k) slab[l * B + k] = k < lanes ? mw[static_cast<size_t>(l) * M + j0 + k] : 0.0;
  }
  // prefix[i] = sum of the powers from senders l < i, suffix[i] = from l >= i, in l order.
  for (int k = 0; k < B; ++k) prefix[k] = 0;
  for (int l = 0; l < M; ++l) {
    for (int k = 0; k < B; ++k) prefix[(l + 1) * B + k] = prefix[l * B + k] + slab[l * B + k];
  }
  for (int k = 0; k < B; ++k) suffix[M * B + k] = 0;
  for (int l = M - 1; l >= 0; --l) {
    for (int k = 0; k < B; ++k) suffix[l * B + k] = suffix[(l + 1) * B + k] + slab[l * B + k];
  }
  for (int m = 0; m < M; ++m) {
    double* out = &mw[static_cast<size_t>(m) * M + j0];
    if (!transmits[m]) {
      for (int k = 0; k < lanes; ++k) out[k] = 1.5;
      continue;
    }
    // The receiver's own power is 0 (it does not hear itself); the wanted signal m is skipped.
    const double* att = &radio.attenuation_gain[static_cast<size_t>(m) * M];
    const int tb = radio.table_begin[m], te = radio.table_end[m], nb = radio.near_begin[m], ne = radio.near_end[m];
    double acc[B] = {};
    for (int l = tb; l < m; ++l) {
      for (int k = 0; k < B; ++k) acc[k] += slab[l * B + k] * att[l];
    }
    for (int l = m + 1; l < te; ++l) {
      for (int k = 0; k < B; ++k) acc[k] += slab[l * B + k] * att[l];
    }
    for (int k = 0; k < B; ++k) {
      acc[k] +=
          radio.near_gain * ((prefix[tb * B + k] - prefix[nb * B + k]) + (suffix[te * B + k] - suffix[ne * B + k]));
      acc[k] += radio.far_gain * (prefix[nb * B + k] + suffix[ne * B + k]);
    }
    for (int k = 0; k < lanes; ++k) out[k] = j0 + k == m ? 1.5 : acc[k] + radio.noise_mw;
  }
}

// The received powers in dBm at j from l into sinr_db[l * M + j] (l != j), and times ln 10 / 10
// into rx (-1 on the diagonal, a placeholder on the exp's fast path); rx holds the distances'
// log10s on entry. The distance and its path loss are the same both ways (the same bits).
void received_dbm_portable(const RadioModel& radio, const double* tx_power_dbm, const double* shadowing_db, double* rx,
                           double* sinr_db) {
  const int M = radio.num_uavs;
  const CommConfig& comm = radio.comm;
  const double gains_dbi = 2 * comm.antenna_gain_dbi;
  for (int l = 0; l < M; ++l) {
    const double tx_dbm = tx_power_dbm[l];
    for (int j = 0; j < M; ++j) {
      const double mean_loss_db = comm.path_loss_intercept_db + comm.path_loss_slope_db * rx[l * M + j];
      const double rx_from_l_dbm = tx_dbm + gains_dbi - (mean_loss_db + shadowing_db[l * M + j]);
      if (j != l) sinr_db[l * M + j] = rx_from_l_dbm;
      rx[l * M + j] = j == l ? -1.0 : rx_from_l_dbm * kLn10Over10;
    }
  }
}

// SINR in dB (the received dBm in sinr_db minus 10 times the interference's log10 in rx) and
// status of every link m -> j, m != j; -inf and lost for silent senders.
void sinr_and_status_portable(const RadioModel& radio, const uint8_t* transmits, const double* rx, double* sinr_db,
                              LinkStatus* status) {
  const int M = radio.num_uavs;
  const CommConfig& comm = radio.comm;
  for (int m = 0; m < M; ++m) {
    if (!transmits[m]) {
      for (int j = 0; j < M; ++j) {
        if (j == m) continue;
        sinr_db[m * M + j] = -std::numeric_limits<double>::infinity();
        status[m * M + j] = LinkStatus::kLost;
      }
      continue;
    }
    for (int j = 0; j < M; ++j) {
      if (j == m) continue;
      const double sinr = sinr_db[m * M + j] - 10.0 * rx[m * M + j];
      sinr_db[m * M + j] = sinr;
      // link_status(comm, sinr) without a branch: decoded 1, else detected 0 or lost -1.
      const int decoded = sinr >= comm.sinr_decoded_db ? 1 : 0;
      const int detected_or_lost = sinr > comm.sinr_lost_db ? 0 : -1;
      status[m * M + j] = static_cast<LinkStatus>(decoded | ((decoded - 1) & detected_or_lost));
    }
  }
}

}  // namespace

namespace avx512 {
// radio_avx512.cpp: the portable functions' operations on registers.
void interference_block(const RadioModel& radio, const uint8_t* transmits, int j0, int lanes, double* mw, double* slab,
                        double* prefix, double* suffix);
void received_dbm(const RadioModel& radio, const double* tx_power_dbm, const double* shadowing_db, double* rx,
                  double* sinr_db);
void sinr_and_status(const RadioModel& radio, const uint8_t* transmits, const double* rx, double* sinr_db,
                     LinkStatus* status);
}  // namespace avx512

namespace {
const bool kAvx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
}  // namespace

bool radio_uses_avx512() { return kAvx512; }

void evaluate_radio(const RadioModel& radio, const double* uav_xyz, const double* tx_power_dbm,
                    const uint8_t* transmits, const double* shadowing_db, double* rx_mw_scratch, double* sinr_db,
                    LinkStatus* status) {
  evaluate_radio(radio, uav_xyz, tx_power_dbm, transmits, shadowing_db, rx_mw_scratch, sinr_db, status, kAvx512);
}

void evaluate_radio(const RadioModel& radio, const double* uav_xyz, const double* tx_power_dbm,
                    const uint8_t* transmits, const double* shadowing_db, double* rx_mw_scratch, double* sinr_db,
                    LinkStatus* status, bool use_avx512) {
  const int M = radio.num_uavs;
  const int MM = M * M;
  const double min_d = radio.min_distance_m;
  // rx[l * M + j] (sender l, receiver j: the layout of sinr_db) holds, in turn, the log10 of the
  // distance of j and l, the received power at j from l in dB / 10 * ln 10, that power in mW
  // (0 for silent senders and l = j), and the interference plus noise on l's message at j. The
  // transcendental functions run as batches (fast_math.hpp: the std:: functions' bits); the
  // diagonal's placeholders are on their fast paths.
  double* rx = rx_mw_scratch;
  double* slab = rx + MM;
  double* prefix = slab + kRadioReceiverBlock * M;
  double* suffix = prefix + kRadioReceiverBlock * (M + 1);
  // The distances of the pairs j < l, row by row, packed at the front of sinr_db (free until
  // the received powers go there; its diagonal is kept in slab meanwhile), their log10s in one
  // batch, then both ways into rx.
  for (int j = 0; j < M; ++j) slab[j] = sinr_db[j * M + j];
  double* pair_log10 = sinr_db;
  int pairs = 0;
  for (int j = 0; j < M; ++j) {
    for (int l = j + 1; l < M; ++l) {
      const double dx = uav_xyz[3 * l] - uav_xyz[3 * j];
      const double dy = uav_xyz[3 * l + 1] - uav_xyz[3 * j + 1];
      const double dz = uav_xyz[3 * l + 2] - uav_xyz[3 * j + 2];
      pair_log10[pairs++] = std::max(std::sqrt(dx * dx + dy * dy + dz * dz), min_d);
    }
  }
  log10_batch(pair_log10, pair_log10, pairs);
  pairs = 0;
  for (int j = 0; j < M; ++j) {
    rx[j * M + j] = 0.0;
    for (int l = j + 1; l < M; ++l) {
      rx[j * M + l] = pair_log10[pairs];
      rx[l * M + j] = pair_log10[pairs++];
    }
  }
  for (int j = 0; j < M; ++j) sinr_db[j * M + j] = slab[j];
  // Received power in dBm at j from l, kept in sinr_db's slot [l*M+j] for the moment, and
  // times ln 10 / 10 in rx for the exps.
  if (use_avx512) {
    avx512::received_dbm(radio, tx_power_dbm, shadowing_db, rx, sinr_db);
  } else {
    received_dbm_portable(radio, tx_power_dbm, shadowing_db, rx, sinr_db);
  }
  exp_batch(rx, rx, MM);
  for (int l = 0; l < M; ++l) {
    if (!transmits[l]) {
      std::fill(&rx[l * M], &rx[l * M] + M, 0.0);
    } else {
      rx[l * M + l] = 0.0;
    }
  }
  // Each block of receivers' interference plus noise per sender, in place.
  for (int j0 = 0; j0 < M; j0 += kRadioReceiverBlock) {
    const int lanes = std::min(kRadioReceiverBlock, M - j0);
    if (use_avx512) {
      avx512::interference_block(radio, transmits, j0, lanes, rx, slab, prefix, suffix);
    } else {
      interference_block_portable(radio, transmits, j0, lanes, rx, slab, prefix, suffix);
    }
  }
  log10_batch(rx, rx, MM);
  if (use_avx512) {
    avx512::sinr_and_status(radio, transmits, rx, sinr_db, status);
  } else {
    sinr_and_status_portable(radio, transmits, rx, sinr_db, status);
  }
}

}  // namespace isac::sim
