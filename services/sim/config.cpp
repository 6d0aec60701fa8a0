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

// The target area as "[x_min, y_min, x_max, y_max]" for messages.
std::string area_text(const TargetArea& a) {
  std::ostringstream out;
  out << "[" << a.x_min_m << ", " << a.y_min_m << ", " << a.x_max_m << ", " << a.y_max_m << "]";
  return out.str();
}

// True when (x, y) lies in the target area.
bool in_area(const TargetArea& a, double x_m, double y_m) {
  return a.x_min_m <= x_m && x_m <= a.x_max_m && a.y_min_m <= y_m && y_m <= a.y_max_m;
}

// Refuses a list `key` whose length is not a multiple of `group` entries (named `form`).
void check_groups(const std::string& key, const std::vector<double>& list, size_t group, const std::string& form) {
  if (list.size() % group == 0) return;
  throw ConfigError(key + ": expected " + form + " per entry (a multiple of " + std::to_string(group) +
                    " numbers), got " + std::to_string(list.size()));
}

// Refuses clusters, lanes and loops that do not fit the target area or the motion chosen:
// fixed centres (one per cluster) and lane ends inside the target area, lanes of positive
// length, loops of positive radius inside it, lanes for corridors, loops for patrol.
void check_target_structure(const Config& c) {
  const TargetsConfig& t = c.targets;
  const TargetArea a = target_area(c);
  const std::string where = " inside the target area " + area_text(a);
  if (t.placement == TargetPlacement::kClusters &&
      (t.motion == TargetMotion::kCorridors || t.motion == TargetMotion::kPatrol)) {
    throw ConfigError(
        "targets.placement: \"clusters\" needs targets.motion \"static\" or \"random_waypoint\" (corridors and "
        "patrol place targets on their lanes and loops)");
  }
  const auto& centres = t.cluster_centers_m;
  if (!centres.empty()) {
    check_groups("targets.cluster_centers_m", centres, 2, "[x, y]");
    if (centres.size() != 2 * static_cast<size_t>(t.cluster_count)) {
      throw ConfigError("targets.cluster_centers_m: expected targets.cluster_count (" +
                        std::to_string(t.cluster_count) + ") centres [x, y], got " +
                        std::to_string(centres.size() / 2));
    }
    for (size_t i = 0; i < centres.size(); i += 2) {
      if (!in_area(a, centres[i], centres[i + 1])) {
        throw ConfigError("targets.cluster_centers_m: centre " + std::to_string(i / 2) + " is not" + where);
      }
    }
  }
  const auto& lanes = t.corridor_lanes_m;
  check_groups("targets.corridor_lanes_m", lanes, 4, "[x_entry, y_entry, x_exit, y_exit]");
  for (size_t i = 0; i < lanes.size(); i += 4) {
    const bool ends_inside = in_area(a, lanes[i], lanes[i + 1]) && in_area(a, lanes[i + 2], lanes[i + 3]);
    const bool has_length = lanes[i] != lanes[i + 2] || lanes[i + 1] != lanes[i + 3];
    if (!ends_inside || !has_length) {
      throw ConfigError("targets.corridor_lanes_m: lane " + std::to_string(i / 4) +
                        " needs an entry and a different exit" + where);
    }
  }
  const auto& loops = t.patrol_loops_m;
  check_groups("targets.patrol_loops_m", loops, 3, "[x_centre, y_centre, radius]");
  for (size_t i = 0; i < loops.size(); i += 3) {
    const double x = loops[i], y = loops[i + 1], r = loops[i + 2];
    if (!(r > 0) || !in_area(a, x - r, y - r) || !in_area(a, x + r, y + r)) {
      throw ConfigError("targets.patrol_loops_m: loop " + std::to_string(i / 3) +
                        " needs a radius above 0 and the whole circle" + where);
    }
  }
  if (t.motion == TargetMotion::kCorridors && lanes.empty()) {
    throw ConfigError("targets.corridor_lanes_m: required for targets.motion \"corridors\" (1 to " +
                      std::to_string(kMaxCorridorLanes) + " lanes)");
  }
  if (t.motion == TargetMotion::kPatrol && loops.empty()) {
    throw ConfigError("targets.patrol_loops_m: required for targets.motion \"patrol\" (1 to " +
                      std::to_string(kMaxPatrolLoops) + " loops)");
  }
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
  check_target_structure(c);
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
