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
  return M * M + 2 * (M + 1) + M;
}

void evaluate_radio(const RadioModel& radio, const double* uav_xyz, const double* tx_power_dbm,
                    const uint8_t* transmits, const double* shadowing_db, double* rx_mw_scratch, double* sinr_db,
                    LinkStatus* status) {
  const int M = radio.num_uavs;
  const int MM = M * M;
  const double min_d = radio.min_distance_m;
  const CommConfig& comm = radio.comm;
  constexpr double kLn10Over10 = 0.23025850929940458;
  // rx[j * M + l] holds, in turn, the distance of j and l, its log10, the received power at j
  // from l in dB / 10 * ln 10, and that power in mW (0 for silent transmitters and j itself).
  // The transcendental functions run as batches over the whole square (fast_math.hpp: the
  // std:: functions' bits); the diagonal's placeholders are on their fast paths.
  double* rx = rx_mw_scratch;
  double* prefix = rx + MM;
  double* suffix = prefix + M + 1;
  double* row = suffix + M + 1;
  for (int j = 0; j < M; ++j) {
    rx[j * M + j] = 1.5;
    for (int l = j + 1; l < M; ++l) {
      const double dx = uav_xyz[3 * l] - uav_xyz[3 * j];
      const double dy = uav_xyz[3 * l + 1] - uav_xyz[3 * j + 1];
      const double dz = uav_xyz[3 * l + 2] - uav_xyz[3 * j + 2];
      const double d = std::max(std::sqrt(dx * dx + dy * dy + dz * dz), min_d);
      rx[j * M + l] = d;
      rx[l * M + j] = d;
    }
  }
  log10_batch(rx, rx, MM);
  // Received power in dBm at j from l, kept in sinr_db's slot [l*M+j] for the moment. The
  // distance and its path loss are the same both ways (the same bits).
  for (int j = 0; j < M; ++j) {
    for (int l = 0; l < M; ++l) {
      if (l == j) {
        rx[j * M + j] = -1.0;
        continue;
      }
      const double mean_loss_db = comm.path_loss_intercept_db + comm.path_loss_slope_db * rx[j * M + l];
      const double rx_from_l_dbm =
          tx_power_dbm[l] + 2 * comm.antenna_gain_dbi - (mean_loss_db + shadowing_db[l * M + j]);
      sinr_db[l * M + j] = rx_from_l_dbm;
      rx[j * M + l] = rx_from_l_dbm * kLn10Over10;
    }
  }
  exp_batch(rx, rx, MM);
  for (int j = 0; j < M; ++j) {
    for (int l = 0; l < M; ++l) rx[j * M + l] = transmits[l] && l != j ? rx[j * M + l] : 0.0;
  }
  // Each receiver's interference plus noise per sender, into its row of rx once the row's sums
  // are done; then all their log10s in one batch.
  for (int j = 0; j < M; ++j) {
    const double* rx_j = &rx[j * M];
    // prefix[i] = sum of rx_j[l] for l < i, suffix[i] = sum for l >= i.
    prefix[0] = 0;
    for (int l = 0; l < M; ++l) prefix[l + 1] = prefix[l] + rx_j[l];
    suffix[M] = 0;
    for (int l = M - 1; l >= 0; --l) suffix[l] = suffix[l + 1] + rx_j[l];
    for (int m = 0; m < M; ++m) {
      if (m == j || !transmits[m]) {
        row[m] = 1.5;
        continue;
      }
      // rx_j[j] is 0 (the receiver does not hear itself); the wanted signal m is skipped.
      const double* att = &radio.attenuation_gain[static_cast<size_t>(m) * M];
      const int table_begin = radio.table_begin[m], table_end = radio.table_end[m];
      const int near_begin = radio.near_begin[m], near_end = radio.near_end[m];
      double interference_mw = 0;
      for (int l = table_begin; l < m; ++l) interference_mw += rx_j[l] * att[l];
      for (int l = m + 1; l < table_end; ++l) interference_mw += rx_j[l] * att[l];
      interference_mw +=
          radio.near_gain * ((prefix[table_begin] - prefix[near_begin]) + (suffix[table_end] - suffix[near_end]));
      interference_mw += radio.far_gain * (prefix[near_begin] + suffix[near_end]);
      row[m] = interference_mw + radio.noise_mw;
    }
    std::copy(row, row + M, &rx[j * M]);
  }
  log10_batch(rx, rx, MM);
  for (int j = 0; j < M; ++j) {
    for (int m = 0; m < M; ++m) {
      if (m == j) continue;
      if (!transmits[m]) {
        sinr_db[m * M + j] = -std::numeric_limits<double>::infinity();
        status[m * M + j] = LinkStatus::kLost;
        continue;
      }
      const double sinr = sinr_db[m * M + j] - 10.0 * rx[j * M + m];
      sinr_db[m * M + j] = sinr;
      // link_status(comm, sinr) without a branch: decoded 1, else detected 0 or lost -1.
      const int decoded = sinr >= comm.sinr_decoded_db ? 1 : 0;
      const int detected_or_lost = sinr > comm.sinr_lost_db ? 0 : -1;
      status[m * M + j] = static_cast<LinkStatus>(decoded | ((decoded - 1) & detected_or_lost));
    }
  }
}

}  // namespace isac::sim
