#include "services/sim/targets.hpp"

#include <algorithm>
#include <cmath>

namespace isac::sim {

namespace {

// Most lanes one corridor target may finish within one step (lanes have positive length).
constexpr int kMaxLanesPerStep = 64;

// Puts corridor target `flat` at the point `along` (0 = entry, 1 = exit) of a lane drawn from
// its generator, with a lateral offset and a speed drawn after it; its waypoint is the exit,
// offset alike.
void enter_lane(const Model& model, BatchState& s, size_t flat, double along) {
  const TargetsConfig& tc = model.config.targets;
  Rng& rng = s.target_rng[flat];
  const int lanes = static_cast<int>(tc.corridor_lanes_m.size() / 4);
  const double* lane = &tc.corridor_lanes_m[4 * rng.below(static_cast<uint32_t>(lanes))];
  const double offset_m = rng.uniform(-0.5 * tc.corridor_width_m, 0.5 * tc.corridor_width_m);
  s.target_speed_mps[flat] = rng.uniform(tc.speed_min_mps, tc.speed_max_mps);
  const double dx = lane[2] - lane[0], dy = lane[3] - lane[1];
  const double length_m = std::sqrt(dx * dx + dy * dy);
  // Unit normal of the lane (left of its direction).
  const double nx = -dy / length_m, ny = dx / length_m;
  double* p = &s.target_xyz[flat * 3];
  double* w = &s.target_waypoint_xy[flat * 2];
  p[0] = lane[0] + along * dx + offset_m * nx;
  p[1] = lane[1] + along * dy + offset_m * ny;
  w[0] = lane[2] + offset_m * nx;
  w[1] = lane[3] + offset_m * ny;
}

// Advances corridor target `flat` by `step_s` seconds toward its exit, re-entering at exits.
void advance_corridor(const Model& model, BatchState& s, size_t flat, double step_s) {
  double* p = &s.target_xyz[flat * 3];
  double left_s = step_s;
  for (int lanes = 0; left_s > 0 && lanes < kMaxLanesPerStep; ++lanes) {
    const double speed_mps = s.target_speed_mps[flat];
    double d_m = 0;
    if (!fly_toward(p, &s.target_waypoint_xy[flat * 2], speed_mps * left_s, d_m)) return;
    left_s -= d_m / speed_mps;
    enter_lane(model, s, flat, 0.0);
  }
}

// The loop [x_centre, y_centre, radius] (m) patrol target `target` flies round.
const double* patrol_loop(const Model& model, int target) {
  const auto& loops = model.config.targets.patrol_loops_m;
  const int count = static_cast<int>(loops.size() / 3);
  return &loops[3 * (target % count)];
}

}  // namespace

ClusterCentres episode_cluster_centres(const Model& model, Rng& world_rng) {
  ClusterCentres centres;
  const TargetsConfig& tc = model.config.targets;
  if (tc.placement != TargetPlacement::kClusters) return centres;
  centres.count = tc.cluster_count;
  if (!tc.cluster_centers_m.empty()) {
    std::copy(tc.cluster_centers_m.begin(), tc.cluster_centers_m.end(), centres.xy_m);
    return centres;
  }
  TargetArea a = model.target_area;
  const double margin_m = 2 * tc.cluster_spread_m;
  if (a.x_max_m - a.x_min_m > 2 * margin_m && a.y_max_m - a.y_min_m > 2 * margin_m) {
    a = {a.x_min_m + margin_m, a.y_min_m + margin_m, a.x_max_m - margin_m, a.y_max_m - margin_m};
  }
  for (int k = 0; k < centres.count; ++k) {
    centres.xy_m[2 * k] = world_rng.uniform(a.x_min_m, a.x_max_m);
    centres.xy_m[2 * k + 1] = world_rng.uniform(a.y_min_m, a.y_max_m);
  }
  return centres;
}

void place_in_cluster(const Model& model, const ClusterCentres& centres, Rng& world_rng, double* xy_m) {
  const TargetArea& a = model.target_area;
  const double spread_m = model.config.targets.cluster_spread_m;
  const double* centre = &centres.xy_m[2 * world_rng.below(static_cast<uint32_t>(centres.count))];
  xy_m[0] = std::clamp(world_rng.normal(centre[0], spread_m), a.x_min_m, a.x_max_m);
  xy_m[1] = std::clamp(world_rng.normal(centre[1], spread_m), a.y_min_m, a.y_max_m);
}

void start_structured_motion(const Model& model, BatchState& s, size_t flat, int target) {
  const TargetsConfig& tc = model.config.targets;
  if (tc.motion == TargetMotion::kCorridors) {
    const double along = s.target_rng[flat].uniform();
    enter_lane(model, s, flat, along);
    return;
  }
  Rng& rng = s.target_rng[flat];
  const double* loop = patrol_loop(model, target);
  const double angle = rng.uniform(0, 2 * M_PI);
  s.target_speed_mps[flat] = rng.uniform(tc.speed_min_mps, tc.speed_max_mps);
  double* p = &s.target_xyz[flat * 3];
  p[0] = loop[0] + loop[2] * std::cos(angle);
  p[1] = loop[1] + loop[2] * std::sin(angle);
  // Patrol has no waypoint: it holds the loop's centre.
  s.target_waypoint_xy[flat * 2] = loop[0];
  s.target_waypoint_xy[flat * 2 + 1] = loop[1];
}

void advance_structured_motion(const Model& model, BatchState& s, size_t flat, int target, double step_s) {
  if (model.config.targets.motion == TargetMotion::kCorridors) {
    advance_corridor(model, s, flat, step_s);
    return;
  }
  const double* loop = patrol_loop(model, target);
  double* p = &s.target_xyz[flat * 3];
  const double angle = std::atan2(p[1] - loop[1], p[0] - loop[0]) + s.target_speed_mps[flat] * step_s / loop[2];
  p[0] = loop[0] + loop[2] * std::cos(angle);
  p[1] = loop[1] + loop[2] * std::sin(angle);
}

}  // namespace isac::sim
