#include "services/sim/snapshot.hpp"

#include <vector>

#include "services/sim/radio.hpp"
#include "services/sim/sensing.hpp"

namespace isac::sim {

namespace {

struct Point {
  Vec3 p;
  double value = 0;  // rcs_dbsm for targets, tx_power_dbm for UAVs
};

std::vector<Point> read_points(JsonReader& root, const std::string& key, const char* value_key) {
  std::vector<Point> out;
  for (auto& r : root.objects(key, 1, 100000)) {
    Point pt;
    pt.p.x_m = r.number("x", -1e9, 1e9);
    pt.p.y_m = r.number("y", -1e9, 1e9);
    pt.p.z_m = r.number("z", -1e9, 1e9);
    if (value_key) pt.value = r.number(value_key, -300, 300);
    r.finish();
    out.push_back(pt);
  }
  return out;
}

void require_apart(const Vec3& a, const Vec3& b, const std::string& what) {
  if (distance_m(a, b) <= 0) throw ConfigError(what + " coincide (zero distance)");
}

}  // namespace

nlohmann::json evaluate_snapshot(const nlohmann::json& input, const Config& defaults) {
  JsonReader root(input, "");
  SensingConfig sensing = defaults.sensing;
  CommConfig comm = defaults.comm;
  double uav_gain_dbi = defaults.uav.gain_dbi;
  int q_max = defaults.uav.q_max;
  if (root.has("params")) {
    auto p = root.object("params");
    sensing.carrier_hz = p.number_or("carrier_hz", sensing.carrier_hz, 1e6, 1e13);
    sensing.bs_tx_power_dbm = p.number_or("bs_tx_power_dbm", sensing.bs_tx_power_dbm, -100, 100);
    sensing.bs_gain_dbi = p.number_or("bs_gain_dbi", sensing.bs_gain_dbi, -50, 100);
    uav_gain_dbi = p.number_or("uav_gain_dbi", uav_gain_dbi, -50, 100);
    sensing.noise_dbm = p.number_or("noise_dbm", sensing.noise_dbm, -250, 50);
    sensing.threshold_db = p.number_or("sensing_threshold_db", sensing.threshold_db, -200, 200);
    q_max = p.integer_or("q_max", q_max, 1, 1000000);
    comm.carrier_hz = p.number_or("comm_carrier_hz", comm.carrier_hz, 1e6, 1e13);
    comm.bandwidth_hz = p.number_or("comm_bandwidth_hz", comm.bandwidth_hz, 0, 1e12);
    comm.noise_dbm = p.number_or("comm_noise_dbm", comm.noise_dbm, -250, 50);
    if (p.has("sinr_thresholds_db")) {
      const auto th = p.numbers("sinr_thresholds_db", -200, 200, 2, 2);
      if (!(th[0] < th[1])) throw ConfigError("params.sinr_thresholds_db: expected [g1, g2] with g1 < g2");
      comm.sinr_lost_db = th[0];
      comm.sinr_decoded_db = th[1];
    }
    p.finish();
  }
  const auto bss = read_points(root, "base_stations", nullptr);
  const auto targets = read_points(root, "targets", "rcs_dbsm");
  const auto uavs = read_points(root, "uavs", "tx_power_dbm");
  root.finish();

  const int K = static_cast<int>(bss.size()), q = static_cast<int>(targets.size()), M = static_cast<int>(uavs.size());
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < q; ++i)
      require_apart(bss[k].p, targets[i].p,
                    "base_stations[" + std::to_string(k) + "] and targets[" + std::to_string(i) + "]");
  for (int m = 0; m < M; ++m) {
    for (int i = 0; i < q; ++i)
      require_apart(uavs[m].p, targets[i].p, "uavs[" + std::to_string(m) + "] and targets[" + std::to_string(i) + "]");
    for (int j = m + 1; j < M; ++j)
      require_apart(uavs[m].p, uavs[j].p, "uavs[" + std::to_string(m) + "] and uavs[" + std::to_string(j) + "]");
  }

  const double budget = sensing_budget_db(sensing, uav_gain_dbi);
  nlohmann::json sensing_out = nlohmann::json::array();
  std::vector<double> snr(static_cast<size_t>(K) * q);
  std::vector<int> sensed(q_max);
  std::vector<uint8_t> target_sensed(q, 0);
  double reward = 0;
  for (int m = 0; m < M; ++m) {
    for (int k = 0; k < K; ++k)
      for (int i = 0; i < q; ++i)
        snr[k * q + i] = sensing_snr_db(budget, targets[i].value, distance_m(bss[k].p, targets[i].p),
                                        distance_m(targets[i].p, uavs[m].p));
    const int n = select_sensed_links(snr.data(), K * q, sensing.threshold_db, q_max, sensed.data());
    std::vector<uint8_t> is_sensed(snr.size(), 0);
    for (int r = 0; r < n; ++r) {
      is_sensed[sensed[r]] = 1;
      target_sensed[sensed[r] % q] = 1;
      reward += snr[sensed[r]];
    }
    for (int k = 0; k < K; ++k)
      for (int i = 0; i < q; ++i)
        sensing_out.push_back({{"uav", m},
                               {"bs", k},
                               {"target", i},
                               {"snr_db", snr[k * q + i]},
                               {"sensed", static_cast<bool>(is_sensed[k * q + i])}});
  }
  int covered = 0;
  for (auto t : target_sensed) covered += t;

  const RadioModel radio = make_radio_model(comm, M, 0.0);
  std::vector<double> xyz, power, shadow(static_cast<size_t>(M) * M, 0.0), rx(shadow.size()), sinr(shadow.size());
  std::vector<uint8_t> transmits(M, 1);
  std::vector<LinkStatus> status(shadow.size(), LinkStatus::kLost);
  for (const auto& u : uavs) {
    xyz.insert(xyz.end(), {u.p.x_m, u.p.y_m, u.p.z_m});
    power.push_back(u.value);
  }
  evaluate_radio(radio, xyz.data(), power.data(), transmits.data(), shadow.data(), rx.data(), sinr.data(),
                 status.data());
  nlohmann::json links = nlohmann::json::array();
  for (int m = 0; m < M; ++m)
    for (int j = 0; j < M; ++j)
      if (j != m)
        links.push_back(
            {{"tx", m}, {"rx", j}, {"sinr_db", sinr[m * M + j]}, {"status", link_status_name(status[m * M + j])}});
  return {
      {"sensing", sensing_out}, {"reward", reward}, {"coverage", static_cast<double>(covered) / q}, {"links", links}};
}

}  // namespace isac::sim
