#include "services/sim/config.hpp"

#include <fstream>
#include <sstream>

namespace isac::sim {

namespace {

constexpr double kHuge = 1e15;

RewardMode parse_reward_mode(const std::string& s) {
  if (s == "db_sum") return RewardMode::kDbSum;
  if (s == "db_above_threshold") return RewardMode::kDbAboveThreshold;
  if (s == "linear_snr") return RewardMode::kLinearSnr;
  if (s == "new_targets") return RewardMode::kNewTargets;
  return RewardMode::kSensedCount;
}

}  // namespace

std::string reward_mode_name(RewardMode mode) {
  switch (mode) {
    case RewardMode::kDbSum:
      return "db_sum";
    case RewardMode::kDbAboveThreshold:
      return "db_above_threshold";
    case RewardMode::kLinearSnr:
      return "linear_snr";
    case RewardMode::kSensedCount:
      return "sensed_count";
    case RewardMode::kNewTargets:
      return "new_targets";
  }
  return "?";
}

Config parse_config(const nlohmann::json& document) {
  Config c;
  c.source = document;
  JsonReader root(document, "");

  {
    auto r = root.object("area");
    c.area.width_m = r.number("width_m", 1, 1e6);
    c.area.height_m = r.number("height_m", 1, 1e6);
    r.finish();
  }
  {
    auto r = root.object("episode");
    c.episode.max_steps = r.integer("max_steps", 1, 1000000);
    c.episode.step_s = r.number("step_s", 1e-3, 3600);
    r.finish();
  }
  {
    auto r = root.object("uav");
    c.uav.count = r.integer("count", 1, kMaxUavCount);
    c.uav.altitude_m = r.number("altitude_m", 0, 10000);
    c.uav.speed_mps = r.number("speed_mps", 0, 1000);
    c.uav.gain_dbi = r.number("gain_dbi", -50, 100);
    c.uav.q_max = r.integer("q_max", 1, 1000);
    c.uav.power_levels_dbm = r.numbers("power_levels_dbm", -100, 60, 1, 64);
    const auto start = r.text_or("start", "random", {"random", "center"});
    c.uav.start = start == "random" ? StartMode::kRandom : StartMode::kCenter;
    r.finish();
  }
  {
    auto r = root.object("sensing");
    c.sensing.carrier_hz = r.number("carrier_hz", 1e6, 1e13);
    c.sensing.bs_tx_power_dbm = r.number("bs_tx_power_dbm", -100, 100);
    c.sensing.bs_gain_dbi = r.number("bs_gain_dbi", -50, 100);
    c.sensing.noise_dbm = r.number("noise_dbm", -250, 50);
    c.sensing.threshold_db = r.number("threshold_db", -200, 200);
    c.sensing.min_distance_m = r.number_or("min_distance_m", 1.0, 1e-6, 1e3);
    r.finish();
  }
  for (auto& r : root.objects("base_stations", 1, 10000)) {
    Vec3 p;
    p.x_m = r.number("x_m", -kHuge, kHuge);
    p.y_m = r.number("y_m", -kHuge, kHuge);
    p.z_m = r.number("z_m", 0, 1e5);
    r.finish();
    c.base_stations.push_back(p);
  }
  {
    auto r = root.object("targets");
    c.targets.count = r.integer("count", 1, 1000000);
    const auto alt = r.numbers("altitude_m", 0, 1e5, 2, 2);
    if (alt[0] > alt[1]) {
      throw ConfigError(r.key_path("altitude_m") + ": expected [min, max] with min <= max");
    }
    c.targets.altitude_min_m = alt[0];
    c.targets.altitude_max_m = alt[1];
    const auto motion = r.text_or("motion", "static", {"static", "random_waypoint"});
    c.targets.motion = motion == "static" ? TargetMotion::kStatic : TargetMotion::kRandomWaypoint;
    c.targets.speed_mps = r.number_or("speed_mps", 5, 0, 1000);
    double share_sum = 0;
    for (auto& m : r.objects("models", 1, 64)) {
      TargetModel t;
      t.name = m.text("name");
      t.share = m.number("share", 0, 1e6);
      t.rcs_mean_dbsm = m.number("rcs_mean_dbsm", -100, 100);
      t.rcs_std_db = m.number("rcs_std_db", 0, 100);
      t.source = m.text_or("source", "");
      m.finish();
      share_sum += t.share;
      c.targets.models.push_back(t);
    }
    if (share_sum <= 0) throw ConfigError(r.key_path("models") + ": shares must sum to more than 0");
    for (auto& t : c.targets.models) t.share /= share_sum;
    r.finish();
  }
  {
    auto r = root.object("comm");
    c.comm.carrier_hz = r.number("carrier_hz", 1e6, 1e13);
    c.comm.bandwidth_hz = r.number("bandwidth_hz", 0, 1e12);
    c.comm.noise_dbm = r.number("noise_dbm", -250, 50);
    c.comm.path_loss_intercept_db = r.number("path_loss_intercept_db", -100, 300);
    c.comm.path_loss_slope_db = r.number("path_loss_slope_db", 0, 200);
    c.comm.shadowing_std_db = r.number("shadowing_std_db", 0, 50);
    c.comm.antenna_gain_dbi = r.number_or("antenna_gain_dbi", 0, -30, 60);
    const auto th = r.numbers("sinr_thresholds_db", -200, 200, 2, 2);
    if (!(th[0] < th[1])) {
      throw ConfigError(r.key_path("sinr_thresholds_db") + ": expected [g1, g2] with g1 < g2");
    }
    c.comm.sinr_lost_db = th[0];
    c.comm.sinr_decoded_db = th[1];
    c.comm.attenuation_db = r.numbers("attenuation_db", 0, 500, 1, 1000);
    c.comm.attenuation_near_db = r.number("attenuation_near_db", 0, 500);
    c.comm.attenuation_far_db = r.number("attenuation_far_db", 0, 500);
    c.comm.near_fraction = r.number("near_fraction", 0, 1);
    c.comm.message_size = r.integer("message_size", 1, 4096);
    r.finish();
  }
  if (root.has("observation")) {
    auto r = root.object("observation");
    c.observation.snr_scale_db = r.number("snr_scale_db", 1e-3, 1e4);
    r.finish();
  }
  if (root.has("reward")) {
    auto r = root.object("reward");
    c.reward.mode = parse_reward_mode(
        r.text("mode", {"db_sum", "db_above_threshold", "linear_snr", "sensed_count", "new_targets"}));
    c.reward.discount = r.number_or("discount", 0.9, 0, 1);
    r.finish();
  }
  if (root.has("baselines")) {
    auto r = root.object("baselines");
    c.baselines.lawnmower_lane_spacing_m = r.number_or("lawnmower_lane_spacing_m", 100, 1, 1e6);
    c.baselines.greedy_visit_radius_m = r.number_or("greedy_visit_radius_m", 30, 0, 1e6);
    r.finish();
  }
  if (root.has("train")) {
    c.train = root.raw("train");
    if (!c.train.is_object()) throw ConfigError("train: expected an object");
  }
  if (root.has("policy")) {
    c.policy = root.raw("policy");
    if (!c.policy.is_object()) throw ConfigError("policy: expected an object");
  }
  root.finish();
  return c;
}

Config load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open config file");
  nlohmann::json document;
  try {
    in >> document;
  } catch (const nlohmann::json::parse_error& e) {
    throw ConfigError(path + ": malformed JSON: " + e.what());
  }
  try {
    return parse_config(document);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

}  // namespace isac::sim
