// Targets with structure (services/sim/targets.hpp): targets.placement = clusters puts targets
// near their cluster centres; targets.motion = corridors keeps every target within its lane's
// width and re-enters it at an entry after the exit; patrol brings every target back to its
// start after one loop period; all of it a function of (config, seed) alone. Each new key's
// bad values are refused naming the key and the allowed range; the shipped config/clusters.json
// and config/corridors.json load.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/world.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

using nlohmann::json;

// The message parse_config throws for `doc`, or "" when it is valid.
std::string error_of(const json& doc) { return testing::config_error_of(doc); }

// The paper's document with targets.`key` = `value` (and targets.motion = `motion` when given).
json paper_with(const std::string& key, const json& value, const std::string& motion = "") {
  json doc = testing::paper_config().source;
  if (!motion.empty()) doc["targets"]["motion"] = motion;
  doc["targets"][key] = value;
  return doc;
}

// Expects the error of `doc` to contain `part`.
void expect_error(const json& doc, const std::string& part) {
  const std::string error = error_of(doc);
  EXPECT_NE(error.find(part), std::string::npos)
      << "error: \"" << error << "\", expected to contain \"" << part << "\"";
}

TEST(TargetStructureConfig, BadValuesNameTheKeyAndTheRange) {
  expect_error(paper_with("placement", "grid"), "targets.placement");
  expect_error(paper_with("placement", "grid"), "clusters");
  expect_error(paper_with("motion", "loop"), "patrol");
  expect_error(paper_with("cluster_count", 0), "targets.cluster_count = 0 is out of range [1, 64]");
  expect_error(paper_with("cluster_count", 65), "targets.cluster_count = 65 is out of range [1, 64]");
  expect_error(paper_with("cluster_spread_m", 0), "targets.cluster_spread_m = 0 is out of range [0.001, 1e+06]");
  expect_error(paper_with("cluster_centers_m", json{100, 200, 300}),
               "targets.cluster_centers_m: expected [x, y] per entry");
  expect_error(paper_with("cluster_centers_m", json{100, 200, 300, 400}),
               "targets.cluster_centers_m: expected targets.cluster_count (3) centres [x, y], got 2");
  expect_error(paper_with("cluster_centers_m", json{100, 200, 300, 400, 500, 1200}),
               "targets.cluster_centers_m: centre 2 is not inside the target area [0, 0, 1000, 1000]");
  expect_error(paper_with("cluster_centers_m", json{100, 200, 300, 400, -5, 600}),
               "targets.cluster_centers_m[4] = -5 is out of range [0, 1e+06]");
  expect_error(paper_with("corridor_width_m", -1, "corridors"),
               "targets.corridor_width_m = -1 is out of range [0, 10000]");
  expect_error(paper_with("corridor_lanes_m", json{0, 0, 100}, "corridors"),
               "targets.corridor_lanes_m: expected 4 to 256");
  expect_error(paper_with("corridor_lanes_m", json{0, 0, 100, 100, 5}, "corridors"),
               "targets.corridor_lanes_m: expected [x_entry, y_entry, x_exit, y_exit] per entry");
  expect_error(paper_with("corridor_lanes_m", json{10, 10, 10, 10}, "corridors"),
               "targets.corridor_lanes_m: lane 0 needs an entry and a different exit inside the target area");
  expect_error(paper_with("corridor_lanes_m", json{10, 10, 1500, 10}, "corridors"),
               "targets.corridor_lanes_m: lane 0 needs an entry and a different exit inside the target area [0, 0, "
               "1000, 1000]");
  expect_error(paper_with("patrol_loops_m", json{100, 100}, "patrol"), "targets.patrol_loops_m: expected 3 to 192");
  expect_error(paper_with("patrol_loops_m", json{500, 500, 0}, "patrol"),
               "targets.patrol_loops_m: loop 0 needs a radius above 0 and the whole circle inside the target area");
  expect_error(paper_with("patrol_loops_m", json{50, 500, 100}, "patrol"),
               "targets.patrol_loops_m: loop 0 needs a radius above 0");
  // Lanes and loops are required by their motions; clusters do not combine with them.
  expect_error(paper_with("motion", "corridors"),
               "targets.corridor_lanes_m: required for targets.motion \"corridors\"");
  expect_error(paper_with("motion", "patrol"), "targets.patrol_loops_m: required for targets.motion \"patrol\"");
  json both = paper_with("corridor_lanes_m", json{0, 0, 100, 100}, "corridors");
  both["targets"]["placement"] = "clusters";
  expect_error(both, "targets.placement: \"clusters\" needs targets.motion \"static\" or \"random_waypoint\"");
  // The good values pass.
  EXPECT_EQ(error_of(paper_with("cluster_centers_m", json{100, 200, 300, 400, 500, 600})), "");
  EXPECT_EQ(error_of(paper_with("patrol_loops_m", json{500, 500, 100}, "patrol")), "");
}

// The cluster centres of `c` as [x, y] pairs.
std::vector<std::vector<double>> centres_of(const std::vector<double>& flat) {
  std::vector<std::vector<double>> out;
  for (size_t i = 0; i + 1 < flat.size(); i += 2) out.push_back({flat[i], flat[i + 1]});
  return out;
}

// Mean horizontal distance (m) of the targets of env 0 to their nearest of `centres`.
double mean_distance_to_nearest(const BatchState& s, int q, const std::vector<std::vector<double>>& centres) {
  double sum = 0;
  for (int i = 0; i < q; ++i) {
    double best = 1e300;
    for (const auto& c : centres)
      best = std::min(best, std::hypot(s.target_xyz[3 * i] - c[0], s.target_xyz[3 * i + 1] - c[1]));
    sum += best;
  }
  return sum / q;
}

// Target positions after reset with world seed `seed`.
std::vector<double> placed(const Model& model, uint64_t seed) {
  BatchState s = make_batch_state(model, 1);
  reset_env(model, s, 0, seed);
  return s.target_xyz;
}

TEST(TargetClusters, TargetsLieNearTheirCentresTheSameForTheSameSeed) {
  Config c = testing::paper_config();
  c.targets.placement = TargetPlacement::kClusters;
  c.targets.cluster_count = 3;
  c.targets.cluster_spread_m = 40;
  c.targets.cluster_centers_m = {200, 200, 800, 300, 500, 800};
  const Model model = make_model(c);
  const Model uniform = make_model(testing::paper_config());
  const auto centres = centres_of(c.targets.cluster_centers_m);
  for (uint64_t seed : {1u, 2u, 3u}) {
    BatchState s = make_batch_state(model, 1), u = make_batch_state(uniform, 1);
    reset_env(model, s, 0, seed);
    reset_env(uniform, u, 0, seed);
    // A 2-D Gaussian's distance to its centre has mean spread * sqrt(pi / 2) = 1.25 spread; the
    // nearest centre is no farther. Uniform targets are far from the three centres.
    EXPECT_LT(mean_distance_to_nearest(s, model.num_targets, centres), 1.6 * c.targets.cluster_spread_m);
    EXPECT_GT(mean_distance_to_nearest(u, uniform.num_targets, centres), 3 * c.targets.cluster_spread_m);
    for (int i = 0; i < model.num_targets; ++i) {
      EXPECT_GE(s.target_xyz[3 * i + 2], c.targets.altitude_min_m);
      EXPECT_LE(s.target_xyz[3 * i + 2], c.targets.altitude_max_m);
    }
    EXPECT_EQ(placed(model, seed), s.target_xyz);
  }
  EXPECT_NE(placed(model, 1), placed(model, 2));
}

TEST(TargetClusters, DrawnCentresChangePerEpisodeAndTargetsStayClustered) {
  Config c = testing::paper_config();
  c.targets.placement = TargetPlacement::kClusters;
  c.targets.cluster_count = 2;
  c.targets.cluster_spread_m = 30;
  const Model model = make_model(c);
  EXPECT_EQ(placed(model, 5), placed(model, 5));
  EXPECT_NE(placed(model, 5), placed(model, 6));
  // Clustered: each target's nearest other target is much closer than uniform targets' (about
  // 0.5 / sqrt(density) = 50 m for 100 targets in 1 km^2).
  const std::vector<double> p = placed(model, 5);
  double sum = 0;
  for (int i = 0; i < model.num_targets; ++i) {
    double best = 1e300;
    for (int j = 0; j < model.num_targets; ++j) {
      if (j != i) best = std::min(best, std::hypot(p[3 * i] - p[3 * j], p[3 * i + 1] - p[3 * j + 1]));
    }
    sum += best;
  }
  EXPECT_LT(sum / model.num_targets, 20.0);
}

// Target positions [step][target * 3 + axis] of one episode (step 0 = after reset), UAVs hovering.
std::vector<std::vector<double>> trajectories(const Model& model, uint64_t seed, int steps) {
  BatchState s = make_batch_state(model, 1);
  const BatchActions a = make_batch_actions(model, 1);
  reset_env(model, s, 0, seed);
  std::vector<std::vector<double>> out{s.target_xyz};
  for (int t = 0; t < steps; ++t) {
    s.done[0] = 0;  // beyond max_steps too
    step(model, s, a);
    out.push_back(s.target_xyz);
  }
  return out;
}

// Distance (m) of (x, y) to the segment from (x0, y0) to (x1, y1).
double distance_to_segment(double x, double y, double x0, double y0, double x1, double y1) {
  const double dx = x1 - x0, dy = y1 - y0;
  const double t = std::clamp(((x - x0) * dx + (y - y0) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
  return std::hypot(x - (x0 + t * dx), y - (y0 + t * dy));
}

TEST(TargetCorridors, TargetsStayWithinTheirLaneAndReEnterAfterTheExit) {
  Config c = testing::paper_config();
  c.targets.motion = TargetMotion::kCorridors;
  c.targets.corridor_lanes_m = {100, 100, 400, 100, 900, 200, 600, 900};  // 300 m and 762 m
  c.targets.corridor_width_m = 30;
  c.targets.speed_min_mps = 10;
  c.targets.speed_max_mps = 20;
  const Model model = make_model(c);
  const int q = model.num_targets, steps = 300;
  const double step_s = c.episode.step_s, half_w = 0.5 * c.targets.corridor_width_m;
  const auto& L = c.targets.corridor_lanes_m;
  const auto path = trajectories(model, 11, steps);
  for (int i = 0; i < q; ++i) {
    int reentries = 0;
    for (int t = 0; t <= steps; ++t) {
      const double x = path[t][3 * i], y = path[t][3 * i + 1];
      double lane_d = 1e300;
      for (size_t l = 0; l < L.size(); l += 4)
        lane_d = std::min(lane_d, distance_to_segment(x, y, L[l], L[l + 1], L[l + 2], L[l + 3]));
      ASSERT_LE(lane_d, half_w + 1e-9) << "target " << i << " step " << t;
      EXPECT_EQ(path[t][3 * i + 2], path[0][3 * i + 2]);
      if (t == 0) continue;
      const double moved = std::hypot(x - path[t - 1][3 * i], y - path[t - 1][3 * i + 1]);
      if (moved <= c.targets.speed_max_mps * step_s + 1e-9) continue;
      // A jump: it left at an exit and re-entered, at most one step's flight past an entry.
      ++reentries;
      double entry_d = 1e300;
      for (size_t l = 0; l < L.size(); l += 4) entry_d = std::min(entry_d, std::hypot(x - L[l], y - L[l + 1]));
      EXPECT_LE(entry_d, half_w + c.targets.speed_max_mps * step_s + 1e-9) << "target " << i << " step " << t;
    }
    // 300 s at 10-20 m/s cover 3000-6000 m: several lanes of at most 762 m.
    EXPECT_GE(reentries, 3) << "target " << i;
  }
  EXPECT_EQ(trajectories(model, 11, 50), trajectories(model, 11, 50));
  EXPECT_NE(trajectories(model, 11, 50), trajectories(model, 12, 50));
}

TEST(TargetPatrol, TargetsReturnToTheirStartAfterOneLoopPeriod) {
  Config c = testing::paper_config();
  c.targets.motion = TargetMotion::kPatrol;
  // Target i on loop i mod 2, both of radius r; one lap in 40 steps at 2 pi r / (40 step_s).
  c.targets.patrol_loops_m = {300, 300, 150, 700, 600, 150};
  const int period = 40;
  const double r = 150, speed = 2 * M_PI * r / (period * c.episode.step_s);
  c.targets.speed_min_mps = c.targets.speed_max_mps = speed;
  const Model model = make_model(c);
  const auto path = trajectories(model, 21, 2 * period);
  for (int i = 0; i < model.num_targets; ++i) {
    const double* loop = &c.targets.patrol_loops_m[3 * (i % 2)];
    for (int t = 0; t <= 2 * period; ++t) {
      EXPECT_NEAR(std::hypot(path[t][3 * i] - loop[0], path[t][3 * i + 1] - loop[1]), r, 1e-9);
    }
    for (int t : {period, 2 * period}) {
      EXPECT_NEAR(path[t][3 * i], path[0][3 * i], 1e-6) << "target " << i;
      EXPECT_NEAR(path[t][3 * i + 1], path[0][3 * i + 1], 1e-6) << "target " << i;
    }
    // Half a period on: the opposite point of the loop.
    EXPECT_NEAR(std::hypot(path[period / 2][3 * i] - path[0][3 * i], path[period / 2][3 * i + 1] - path[0][3 * i + 1]),
                2 * r, 1e-6);
  }
  EXPECT_EQ(trajectories(model, 21, 10), trajectories(model, 21, 10));
  EXPECT_NE(trajectories(model, 21, 10), trajectories(model, 22, 10));
}

TEST(TargetStructure, MotionDrawsNothingFromTheWorldStream) {
  // Corridor and patrol targets move on their own generators: the UAVs' starts and every RCS
  // and shadowing draw are those of the static episode.
  Config still = testing::paper_config();
  Config lanes = still;
  lanes.targets.motion = TargetMotion::kCorridors;
  lanes.targets.corridor_lanes_m = {0, 500, 1000, 500};
  const Model a = make_model(still), b = make_model(lanes);
  BatchState sa = make_batch_state(a, 1), sb = make_batch_state(b, 1);
  reset_env(a, sa, 0, 9);
  reset_env(b, sb, 0, 9);
  EXPECT_EQ(sa.uav_xyz, sb.uav_xyz);
  EXPECT_EQ(sa.target_model, sb.target_model);
  EXPECT_EQ(sa.rng[0].state(), sb.rng[0].state());
}

TEST(TargetStructure, ShippedScenarioConfigsLoad) {
  const Config clusters = load_config(std::string(ISAC_CONFIG_DIR) + "/clusters.json");
  EXPECT_EQ(clusters.targets.placement, TargetPlacement::kClusters);
  EXPECT_EQ(clusters.targets.motion, TargetMotion::kStatic);
  EXPECT_TRUE(clusters.targets.cluster_centers_m.empty());  // drawn per episode
  const Config corridors = load_config(std::string(ISAC_CONFIG_DIR) + "/corridors.json");
  EXPECT_EQ(corridors.targets.motion, TargetMotion::kCorridors);
  EXPECT_EQ(corridors.targets.corridor_lanes_m.size(), 12u);
  // Otherwise the paper's scenario.
  const Config paper = testing::paper_config();
  for (const Config* c : {&clusters, &corridors}) {
    EXPECT_EQ(c->uav.count, paper.uav.count);
    EXPECT_EQ(c->targets.count, paper.targets.count);
    EXPECT_EQ(c->train, paper.train);
  }
}

}  // namespace
}  // namespace isac::sim
