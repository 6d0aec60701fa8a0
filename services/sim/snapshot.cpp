#include "services/sim/snapshot.hpp"

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "services/sim/config_params.hpp"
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

// The config parameters a snapshot evaluates, by dotted config key; `params` may set each.
const std::vector<std::string>& snapshot_param_keys() {
  static const std::vector<std::string> keys{
      "sensing.carrier_hz",
      "sensing.bs_tx_power_dbm",
      "sensing.bs_gain_dbi",
      "sensing.noise_dbm",
      "sensing.threshold_db",
      "uav.gain_dbi",
      "uav.q_max",
      "comm.carrier_hz",
      "comm.bandwidth_hz",
      "comm.noise_dbm",
      "comm.path_loss_intercept_db",
      "comm.path_loss_slope_db",
      "comm.antenna_gain_dbi",
      "comm.sinr_thresholds_db",
      "comm.attenuation_db",
      "comm.attenuation_near_db",
      "comm.attenuation_far_db",
      "comm.near_fraction",
  };
  return keys;
}

// The snapshot's earlier names for parameters, still accepted: alias -> dotted config key.
const std::map<std::string, std::string>& snapshot_param_aliases() {
  static const std::map<std::string, std::string> aliases{
      {"carrier_hz", "sensing.carrier_hz"},
      {"bs_tx_power_dbm", "sensing.bs_tx_power_dbm"},
      {"bs_gain_dbi", "sensing.bs_gain_dbi"},
      {"uav_gain_dbi", "uav.gain_dbi"},
      {"noise_dbm", "sensing.noise_dbm"},
      {"sensing_threshold_db", "sensing.threshold_db"},
      {"q_max", "uav.q_max"},
      {"comm_carrier_hz", "comm.carrier_hz"},
      {"comm_bandwidth_hz", "comm.bandwidth_hz"},
      {"comm_noise_dbm", "comm.noise_dbm"},
      {"comm_antenna_gain_dbi", "comm.antenna_gain_dbi"},
      {"sinr_thresholds_db", "comm.sinr_thresholds_db"},
  };
  return aliases;
}

// "expected one of ..." for an unknown or unused params key.
std::string allowed_params_text() {
  std::string keys, aliases;
  for (const auto& k : snapshot_param_keys()) keys += (keys.empty() ? "" : ", ") + k;
  for (const auto& [alias, key] : snapshot_param_aliases()) aliases += (aliases.empty() ? "" : ", ") + alias;
  return "expected one of " + keys + " (or the aliases " + aliases + "; see docs/cli.md)";
}

// The config parameter that params key `written` (a dotted config key or an alias) sets.
const ConfigParam& snapshot_param(const std::string& written) {
  const auto alias = snapshot_param_aliases().find(written);
  const std::string key = alias == snapshot_param_aliases().end() ? written : alias->second;
  const ConfigParam* param = find_config_param(key);
  const auto& used = snapshot_param_keys();
  if (param == nullptr) throw ConfigError("params." + written + ": unknown key; " + allowed_params_text());
  if (std::find(used.begin(), used.end(), key) == used.end()) {
    throw ConfigError("params." + written + ": a config parameter the snapshot does not use; " + allowed_params_text());
  }
  return *param;
}

void require_apart(const Vec3& a, const Vec3& b, const std::string& what) {
  if (distance_m(a, b) <= 0) throw ConfigError(what + " coincide (zero distance)");
}

}  // namespace

nlohmann::json evaluate_snapshot(const nlohmann::json& input, const Config& defaults) {
  JsonReader root(input, "");
  Config model = defaults;
  if (root.has("params")) {
    auto params = root.object("params");
    std::map<std::string, std::string> given;  // dotted key -> key as written
    for (const auto& [written, value] : root.raw("params").items()) {
      const ConfigParam& param = snapshot_param(written);
      const auto [it, fresh] = given.emplace(param.key, written);
      if (!fresh) {
        throw ConfigError("params." + it->second + " and params." + written + " set the same parameter " + param.key);
      }
      read_config_param(param, params, written, model);
    }
    params.finish();
  }
  const SensingConfig& sensing = model.sensing;
  const CommConfig& comm = model.comm;
  const double uav_gain_dbi = model.uav.gain_dbi;
  const int q_max = model.uav.q_max;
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
  std::vector<double> xyz, power, shadow(static_cast<size_t>(M) * M, 0.0), rx(radio_scratch_doubles(M)),
      sinr(shadow.size());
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
