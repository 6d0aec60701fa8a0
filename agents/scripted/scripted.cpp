#include "agents/scripted/scripted.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "agents/scripted/structured.hpp"

namespace isac::scripted {

namespace {

using sim::Model;

class RandomPolicy : public ScriptedPolicy {
 public:
  explicit RandomPolicy(const Model& model) : num_powers_(model.num_powers) {}
  void reset(int, uint64_t seed) override { rng_.reseed(seed); }
  Decision act(const float*) override {
    Decision d;
    d.move = static_cast<int>(rng_.below(sim::kNumMoves));
    d.power = static_cast<int>(rng_.below(num_powers_));
    return d;
  }

 private:
  int num_powers_;
  sim::Rng rng_;
};

class GreedyPolicy : public ScriptedPolicy {
 public:
  explicit GreedyPolicy(const Model& model) : model_(model) {}
  void reset(int, uint64_t seed) override {
    rng_.reseed(seed);
    visited_.clear();
    heading_ = static_cast<int>(rng_.below(sim::kNumMoves));
  }
  Decision act(const float* o) override {
    const double w = model_.config.area.width_m, h = model_.config.area.height_m;
    const double x = o[sim::kObsOwnX] * w, y = o[sim::kObsOwnY] * h;
    Decision d;
    d.power = model_.num_powers - 1;
    if (const auto target =
            strongest_unvisited_target(model_, o, x, y, model_.config.baselines.greedy_visit_radius_m, visited_)) {
      d.move = move_toward(model_, (*target)[0] - x, (*target)[1] - y);
      return d;
    }
    // Explore: keep the heading until the next move would leave the area.
    const double step = model_.config.uav.speed_mps * model_.config.episode.step_s;
    for (int tries = 0; tries < 32; ++tries) {
      const double nx = x + model_.move_dx_m[heading_], ny = y + model_.move_dy_m[heading_];
      if (nx >= 0 && nx <= w && ny >= 0 && ny <= h && step > 0) break;
      heading_ = static_cast<int>(rng_.below(sim::kNumMoves));
    }
    d.move = heading_;
    return d;
  }

 private:
  const Model& model_;
  sim::Rng rng_;
  std::vector<std::array<double, 2>> visited_;
  int heading_ = 0;
};

class LawnmowerPolicy : public ScriptedPolicy {
 public:
  // No `teacher`: the baseline. Otherwise the sweep of a teacher for imitation (see
  // make_lawnmower_teacher in the header).
  explicit LawnmowerPolicy(const Model& model, const std::optional<LawnmowerTeacher>& teacher = std::nullopt)
      : model_(model),
        replanning_(teacher.has_value()),
        from_nearest_corner_(teacher && teacher->from_nearest_corner),
        spacing_m_(teacher && teacher->lane_spacing_m > 0 ? teacher->lane_spacing_m
                                                          : model.config.baselines.lawnmower_lane_spacing_m) {}
  void reset(int uav_id, uint64_t) override {
    uav_id_ = uav_id;
    waypoints_ = sweep_waypoints(model_, strip_lo_m(), strip_hi_m(), spacing_m_, false, false);
    next_ = 0;
    direction_ = 1;
    started_ = false;
  }
  Decision act(const float* o) override {
    const double x = o[sim::kObsOwnX] * model_.config.area.width_m, y = o[sim::kObsOwnY] * model_.config.area.height_m;
    const double step = model_.config.uav.speed_mps * model_.config.episode.step_s;
    if (!started_) {
      start_ = {x, y};
      if (from_nearest_corner_) {
        // The planned sweep's first lane runs from its bottom end up to its top end.
        const double y_lo = waypoints_[0][1], y_hi = waypoints_[1][1];
        waypoints_ = sweep_waypoints(model_, strip_lo_m(), strip_hi_m(), spacing_m_,
                                     std::abs(x - strip_hi_m()) < std::abs(x - strip_lo_m()),
                                     std::abs(y - y_hi) < std::abs(y - y_lo));
      }
    }
    started_ = true;
    Decision d;
    d.power = model_.num_powers - 1;
    for (size_t guard = 0; guard < waypoints_.size() * 2; ++guard) {
      const auto& wp = waypoints_[next_];
      if (std::hypot(wp[0] - x, wp[1] - y) > step / 2 && !(replanning_ && passed(wp, x, y))) break;
      // Reached: go on along the sweep, turning back at either end.
      const int n = static_cast<int>(waypoints_.size());
      if (next_ + direction_ < 0 || next_ + direction_ >= n) direction_ = -direction_;
      next_ = std::clamp(next_ + direction_, 0, n - 1);
    }
    const auto& wp = waypoints_[next_];
    d.move = move_toward(model_, wp[0] - x, wp[1] - y);
    return d;
  }

 private:
  // The x range of the UAV's own vertical strip (m).
  double strip_lo_m() const { return model_.config.area.width_m * uav_id_ / model_.num_uavs; }
  double strip_hi_m() const { return model_.config.area.width_m * (uav_id_ + 1) / model_.num_uavs; }
  // Whether (x, y) lies beyond waypoint `wp` along the leg that leads to it (from the previous
  // waypoint of the sweep, or from the start for the first).
  bool passed(const std::array<double, 2>& wp, double x, double y) const {
    const int previous = next_ - direction_;
    const std::array<double, 2> from =
        previous >= 0 && previous < static_cast<int>(waypoints_.size()) ? waypoints_[previous] : start_;
    const double lx = wp[0] - from[0], ly = wp[1] - from[1];
    return lx * lx + ly * ly > 0 && lx * (x - wp[0]) + ly * (y - wp[1]) >= 0;
  }
  const Model& model_;
  // Teacher behaviour: replanning past waypoints, the sweep from the nearest corner.
  bool replanning_, from_nearest_corner_;
  // Lane spacing of the sweep (m).
  double spacing_m_;
  int uav_id_ = 0;
  std::vector<std::array<double, 2>> waypoints_;
  int next_ = 0, direction_ = 1;
  // Where the episode started (the first leg's origin).
  std::array<double, 2> start_{0, 0};
  bool started_ = false;
};

// One registered scripted policy: its name, its factory, and whether it is a baseline (flies
// any scenario; the reference levels of the figures and comparison tables).
struct RegistryEntry {
  const char* name;
  std::unique_ptr<ScriptedPolicy> (*make)(const Model& model);
  bool baseline;
};

// Every scripted policy, in listing order: the single place a name is spelled.
const std::vector<RegistryEntry>& registry() {
  static const std::vector<RegistryEntry> entries{
      {"random", [](const Model& m) -> std::unique_ptr<ScriptedPolicy> { return std::make_unique<RandomPolicy>(m); },
       true},
      {"greedy", [](const Model& m) -> std::unique_ptr<ScriptedPolicy> { return std::make_unique<GreedyPolicy>(m); },
       true},
      {"lawnmower",
       [](const Model& m) -> std::unique_ptr<ScriptedPolicy> { return std::make_unique<LawnmowerPolicy>(m); }, true},
      {"lanes", [](const Model& m) { return make_lanes_policy(m); }, false},
      {"cluster_hunter", [](const Model& m) { return make_cluster_hunter_policy(m); }, false},
  };
  return entries;
}

}  // namespace

const std::vector<std::string>& scripted_policy_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& entry : registry()) out.push_back(entry.name);
    return out;
  }();
  return names;
}

const std::vector<std::string>& scripted_baseline_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& entry : registry())
      if (entry.baseline) out.push_back(entry.name);
    return out;
  }();
  return names;
}

bool is_scripted_policy(const std::string& name) {
  const auto& names = scripted_policy_names();
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::string scripted_policy_list(const std::string& alternative) {
  std::vector<std::string> items = scripted_policy_names();
  if (!alternative.empty()) items.push_back(alternative);
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += i + 1 == items.size() ? " or " : ", ";
    out += items[i];
  }
  return out;
}

std::string scripted_policy_choices() {
  std::string out;
  for (const auto& name : scripted_policy_names()) out += (out.empty() ? "" : "|") + name;
  return out;
}

std::vector<std::array<double, 2>> sweep_waypoints(const Model& model, double x_lo_m, double x_hi_m,
                                                   double lane_spacing_m, bool from_right, bool from_top) {
  const double h = model.config.area.height_m;
  const int lanes = std::max(1, static_cast<int>(std::ceil((x_hi_m - x_lo_m) / lane_spacing_m)));
  const double lane_w = (x_hi_m - x_lo_m) / lanes;
  const double y_lo = std::min(lane_spacing_m / 2, h / 2), y_hi = h - y_lo;
  std::vector<std::array<double, 2>> waypoints;
  for (int l = 0; l < lanes; ++l) {
    const double x = x_lo_m + lane_w * ((from_right ? lanes - 1 - l : l) + 0.5);
    const bool up = (l % 2 == 0) != from_top;
    waypoints.push_back({x, up ? y_lo : y_hi});
    waypoints.push_back({x, up ? y_hi : y_lo});
  }
  return waypoints;
}

std::unique_ptr<ScriptedPolicy> make_lawnmower_teacher(const Model& model, const LawnmowerTeacher& teacher) {
  return std::make_unique<LawnmowerPolicy>(model, teacher);
}

std::unique_ptr<ScriptedPolicy> make_scripted_policy(const std::string& name, const Model& model) {
  for (const auto& entry : registry()) {
    if (entry.name == name) return entry.make(model);
  }
  throw std::invalid_argument("unknown scripted policy \"" + name + "\" (expected " + scripted_policy_list() + ")");
}

int move_toward(const Model& model, double dx, double dy) {
  int best = 0;
  double best_score = -1e300;
  for (int mv = 0; mv < sim::kNumMoves; ++mv) {
    const double score = model.move_dx_m[mv] * dx + model.move_dy_m[mv] * dy;
    if (score > best_score) {
      best_score = score;
      best = mv;
    }
  }
  return best;
}

}  // namespace isac::scripted
