#include "agents/scripted/structured.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace isac::scripted {

namespace {

using sim::Model;

// Distance one move covers (m).
double step_length_m(const Model& model) { return model.config.uav.speed_mps * model.config.episode.step_s; }

// The move that brings (x, y) to `p`; once there, move_toward(0, 0) steps one move off it and
// the next step comes back: how a UAV without a hover move holds a spot.
int move_to_or_hold(const Model& model, double x, double y, const std::array<double, 2>& p) {
  return move_toward(model, p[0] - x, p[1] - y);
}

class LanesPolicy : public ScriptedPolicy {
 public:
  LanesPolicy(const Model& model, const LanesOptions& options) : model_(model), options_(options) {
    lane_segment(model, 0);  // fails here, at construction, on a scenario without corridors
  }
  void reset(int uav_id, uint64_t) override {
    const LaneSegment seg = lane_segment(model_, uav_id);
    const double f = std::clamp(options_.patrol_fraction, 0.0, 1.0);
    const double c = std::clamp(options_.span_centre, f / 2, 1 - f / 2);
    const double lo = c - f / 2, hi = c + f / 2;
    ends_[0] = {seg.x0_m + lo * (seg.x1_m - seg.x0_m), seg.y0_m + lo * (seg.y1_m - seg.y0_m)};
    ends_[1] = {seg.x0_m + hi * (seg.x1_m - seg.x0_m), seg.y0_m + hi * (seg.y1_m - seg.y0_m)};
    on_span_ = false;
    toward_ = 1;
  }
  Decision act(const float* o) override {
    const double x = o[sim::kObsOwnX] * model_.config.area.width_m, y = o[sim::kObsOwnY] * model_.config.area.height_m;
    const double step = step_length_m(model_);
    Decision d;
    d.power = model_.num_powers - 1;
    if (!on_span_) {
      // Transit: to the nearest point of the span; from there on along it, toward its far end.
      const auto p = nearest_on_span(x, y);
      if (std::hypot(p[0] - x, p[1] - y) > step / 2) {
        d.move = move_toward(model_, p[0] - x, p[1] - y);
        return d;
      }
      on_span_ = true;
      toward_ = std::hypot(ends_[1][0] - x, ends_[1][1] - y) >= std::hypot(ends_[0][0] - x, ends_[0][1] - y) ? 1 : 0;
    }
    if (std::hypot(ends_[toward_][0] - x, ends_[toward_][1] - y) <= step / 2) toward_ = 1 - toward_;
    // Aim two moves ahead along the span, not at its end, so that the 8 move directions do not
    // carry the UAV off a slanted lane.
    const double len = std::hypot(ends_[1][0] - ends_[0][0], ends_[1][1] - ends_[0][1]);
    const double ahead = len > 0 ? 2 * step / len : 1;
    const double t = std::clamp(span_param(x, y) + (toward_ == 1 ? ahead : -ahead), 0.0, 1.0);
    d.move = move_to_or_hold(model_, x, y, point_on_span(t));
    return d;
  }

 private:
  // Where along the span (0 at ends_[0], 1 at ends_[1]) the point nearest (x, y) lies.
  double span_param(double x, double y) const {
    const double lx = ends_[1][0] - ends_[0][0], ly = ends_[1][1] - ends_[0][1], len2 = lx * lx + ly * ly;
    return len2 > 0 ? std::clamp(((x - ends_[0][0]) * lx + (y - ends_[0][1]) * ly) / len2, 0.0, 1.0) : 0.0;
  }
  // The span's point at parameter t.
  std::array<double, 2> point_on_span(double t) const {
    return {ends_[0][0] + t * (ends_[1][0] - ends_[0][0]), ends_[0][1] + t * (ends_[1][1] - ends_[0][1])};
  }
  // The point of the patrolled span nearest (x, y).
  std::array<double, 2> nearest_on_span(double x, double y) const { return point_on_span(span_param(x, y)); }
  const Model& model_;
  LanesOptions options_;
  // The span's two ends (m), the one flown toward, and whether the UAV has reached the span.
  std::array<std::array<double, 2>, 2> ends_{};
  int toward_ = 1;
  bool on_span_ = false;
};

class ClusterHunterPolicy : public ScriptedPolicy {
 public:
  ClusterHunterPolicy(const Model& model, const ClusterHunterOptions& options) : model_(model), options_(options) {
    if (!(options.lane_spacing_m > 0)) throw std::invalid_argument("cluster_hunter: lane_spacing_m must be positive");
  }
  void reset(int uav_id, uint64_t) override {
    const double w = model_.config.area.width_m;
    strip_lo_m_ = w * uav_id / model_.num_uavs;
    strip_hi_m_ = w * (uav_id + 1) / model_.num_uavs;
    waypoints_ = sweep_waypoints(model_, strip_lo_m_, strip_hi_m_, options_.lane_spacing_m, false, false);
    next_ = 0;
    direction_ = 1;
    visited_.clear();
  }
  Decision act(const float* o) override {
    const double x = o[sim::kObsOwnX] * model_.config.area.width_m, y = o[sim::kObsOwnY] * model_.config.area.height_m;
    Decision d;
    d.power = model_.num_powers - 1;
    // Hunt: the strongest sensed target in the widened strip not yet flown over.
    const auto target =
        strongest_unvisited_target(model_, o, x, y, options_.visit_radius_m, visited_, [&](double tx, double) {
          return tx >= strip_lo_m_ - options_.strip_margin_m && tx <= strip_hi_m_ + options_.strip_margin_m;
        });
    if (target) {
      d.move = move_toward(model_, (*target)[0] - x, (*target)[1] - y);
      return d;
    }
    // Search: the sweep of the strip, back and forth.
    const int n = static_cast<int>(waypoints_.size());
    for (int guard = 0; guard < 2 * n; ++guard) {
      const auto& wp = waypoints_[next_];
      if (std::hypot(wp[0] - x, wp[1] - y) > step_length_m(model_) / 2) break;
      if (next_ + direction_ < 0 || next_ + direction_ >= n) direction_ = -direction_;
      next_ = std::clamp(next_ + direction_, 0, n - 1);
    }
    d.move = move_toward(model_, waypoints_[next_][0] - x, waypoints_[next_][1] - y);
    return d;
  }

 private:
  const Model& model_;
  ClusterHunterOptions options_;
  // The UAV's own vertical strip (m), its sweep, the waypoint flown to and the sweep direction.
  double strip_lo_m_ = 0, strip_hi_m_ = 0;
  std::vector<std::array<double, 2>> waypoints_;
  int next_ = 0, direction_ = 1;
  // Targets flown over this episode, [x, y] (m).
  std::vector<std::array<double, 2>> visited_;
};

}  // namespace

std::optional<std::array<double, 2>> strongest_unvisited_target(const Model& model, const float* o, double x_m,
                                                                double y_m, double visit_radius_m,
                                                                std::vector<std::array<double, 2>>& visited,
                                                                const std::function<bool(double, double)>& wanted) {
  const double w = model.config.area.width_m, h = model.config.area.height_m;
  for (int e = 0; e < model.q_max; ++e) {
    const float* entry = o + sim::obs_entry_offset(e);
    if (entry[sim::kEntryValid] == 0.0f) break;
    const double tx = entry[sim::kEntryTargetX] * w, ty = entry[sim::kEntryTargetY] * h;
    if (wanted && !wanted(tx, ty)) continue;
    const bool known = std::any_of(visited.begin(), visited.end(),
                                   [&](const auto& v) { return std::hypot(v[0] - tx, v[1] - ty) <= 1.0; });
    if (known) continue;
    if (std::hypot(tx - x_m, ty - y_m) <= visit_radius_m) {
      visited.push_back({tx, ty});
      continue;
    }
    return std::array<double, 2>{tx, ty};
  }
  return std::nullopt;
}

LaneSegment lane_segment(const Model& model, int uav_id) {
  const auto& lanes = model.config.targets.corridor_lanes_m;
  const int num_lanes = static_cast<int>(lanes.size() / 4);
  if (model.config.targets.motion != sim::TargetMotion::kCorridors || num_lanes == 0)
    throw std::invalid_argument(
        "scripted policy \"lanes\" needs corridor lanes: targets.motion \"corridors\" with targets.corridor_lanes_m");
  const int lane = uav_id % num_lanes, part = uav_id / num_lanes;
  const int parts = (model.num_uavs - 1 - lane) / num_lanes + 1;  // UAVs u < M with u mod L = lane
  const double* l = &lanes[4 * lane];
  const double a = static_cast<double>(part) / parts, b = static_cast<double>(part + 1) / parts;
  return {l[0] + a * (l[2] - l[0]), l[1] + a * (l[3] - l[1]), l[0] + b * (l[2] - l[0]), l[1] + b * (l[3] - l[1])};
}

std::unique_ptr<ScriptedPolicy> make_lanes_policy(const Model& model, const LanesOptions& options) {
  return std::make_unique<LanesPolicy>(model, options);
}

std::unique_ptr<ScriptedPolicy> make_cluster_hunter_policy(const Model& model, const ClusterHunterOptions& options) {
  return std::make_unique<ClusterHunterPolicy>(model, options);
}

}  // namespace isac::scripted
