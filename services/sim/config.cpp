#include "services/sim/config.hpp"

#include <functional>
#include <sstream>

#include "services/sim/config_params.hpp"

namespace isac::sim {

namespace {

constexpr double kHuge = 1e15;

// Reads every table parameter of section `name` (ConfigParams), then, with `more`, the keys
// of the section that are not parameters (lists of objects), and rejects unknown keys.
void read_section(JsonReader& root, const std::string& name, Config& c,
                  const std::function<void(JsonReader&)>& more = {}) {
  auto r = root.object(name);
  for (const auto& p : config_params()) {
    if (p.section() == name) read_config_param(p, r, p.field(), c);
  }
  if (more) more(r);
  r.finish();
}

// The target families of the targets section, shares normalised to sum to 1.
void read_target_models(JsonReader& r, Config& c) {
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
}

// Refuses a targets.area_m that is not a rectangle inside the scenario's area.
void check_target_area(const Config& c) {
  const auto& a = c.targets.area_m;
  if (a.empty()) return;
  const bool inside =
      0 <= a[0] && a[0] < a[2] && a[2] <= c.area.width_m && 0 <= a[1] && a[1] < a[3] && a[3] <= c.area.height_m;
  if (inside) return;
  std::ostringstream out;
  out << "targets.area_m = [" << a[0] << ", " << a[1] << ", " << a[2] << ", " << a[3]
      << "]: expected [x_min, y_min, x_max, y_max] with 0 <= x_min < x_max <= area.width_m (" << c.area.width_m
      << ") and 0 <= y_min < y_max <= area.height_m (" << c.area.height_m << ")";
  throw ConfigError(out.str());
}

}  // namespace

TargetArea target_area(const Config& config) {
  const auto& a = config.targets.area_m;
  if (a.size() == 4) return {a[0], a[1], a[2], a[3]};
  return {0, 0, config.area.width_m, config.area.height_m};
}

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
    case RewardMode::kSensedTargets:
      return "sensed_targets";
  }
  return "?";
}

Config parse_config(const nlohmann::json& document) {
  Config c;
  c.source = document;
  JsonReader root(document, "");
  read_section(root, "area", c);
  read_section(root, "episode", c);
  read_section(root, "uav", c);
  read_section(root, "sensing", c);
  for (auto& r : root.objects("base_stations", 1, 10000)) {
    Vec3 p;
    p.x_m = r.number("x_m", -kHuge, kHuge);
    p.y_m = r.number("y_m", -kHuge, kHuge);
    p.z_m = r.number("z_m", 0, 1e5);
    r.finish();
    c.base_stations.push_back(p);
  }
  read_section(root, "targets", c, [&](JsonReader& r) { read_target_models(r, c); });
  check_target_area(c);
  read_section(root, "comm", c);
  for (const char* optional : {"observation", "reward", "baselines"}) {
    if (root.has(optional)) read_section(root, optional, c);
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
  const nlohmann::json document = read_json_file(path);
  try {
    return parse_config(document);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

}  // namespace isac::sim
