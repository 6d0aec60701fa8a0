#include "services/sim/radio.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>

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
  r.attenuation_gain.resize(static_cast<size_t>(num_uavs) * num_uavs);
  for (int a = 0; a < num_uavs; ++a) {
    for (int b = 0; b < num_uavs; ++b) {
      r.attenuation_gain[a * num_uavs + b] = std::pow(10.0, -attenuation_db(comm, a, b, num_uavs) / 10.0);
    }
  }
  return r;
}

void evaluate_radio(const RadioModel& radio, const double* uav_xyz, const double* tx_power_dbm,
                    const uint8_t* transmits, const double* shadowing_db, double* rx_mw_scratch, double* sinr_db,
                    LinkStatus* status) {
  const int M = radio.num_uavs;
  const double min_d = radio.min_distance_m;
  constexpr double kLn10Over10 = 0.23025850929940458;
  // Received power in dBm at j from l, kept in sinr_db's slot [l*M+j] for the moment, and
  // in mW (0 for silent transmitters) at rx_mw[j*M+l].
  for (int l = 0; l < M; ++l) {
    for (int j = 0; j < M; ++j) {
      if (j == l) {
        rx_mw_scratch[j * M + l] = 0;
        continue;
      }
      const double dx = uav_xyz[3 * l] - uav_xyz[3 * j];
      const double dy = uav_xyz[3 * l + 1] - uav_xyz[3 * j + 1];
      const double dz = uav_xyz[3 * l + 2] - uav_xyz[3 * j + 2];
      const double d = std::max(std::sqrt(dx * dx + dy * dy + dz * dz), min_d);
      const double rx_dbm =
          tx_power_dbm[l] + 2 * radio.comm.antenna_gain_dbi - path_loss_db(radio.comm, d, shadowing_db[l * M + j]);
      sinr_db[l * M + j] = rx_dbm;
      rx_mw_scratch[j * M + l] = transmits[l] ? std::exp(rx_dbm * kLn10Over10) : 0.0;
    }
  }
  for (int m = 0; m < M; ++m) {
    const double* att = &radio.attenuation_gain[m * M];
    for (int j = 0; j < M; ++j) {
      if (j == m) continue;
      if (!transmits[m]) {
        sinr_db[m * M + j] = -std::numeric_limits<double>::infinity();
        status[m * M + j] = LinkStatus::kLost;
        continue;
      }
      const double* rx = &rx_mw_scratch[j * M];
      double interference_mw = 0;
      // rx[j] is 0 (the receiver does not hear itself); the wanted signal m is skipped.
      for (int l = 0; l < m; ++l) interference_mw += rx[l] * att[l];
      for (int l = m + 1; l < M; ++l) interference_mw += rx[l] * att[l];
      const double sinr = sinr_db[m * M + j] - 10.0 * std::log10(interference_mw + radio.noise_mw);
      sinr_db[m * M + j] = sinr;
      status[m * M + j] = link_status(radio.comm, sinr);
    }
  }
}

}  // namespace isac::sim
