// Tests of the scripted swarms for structured targets (agents/scripted/structured.hpp): the
// "lanes" swarm's stretches and flight on config/corridors.json and its refusal elsewhere, and
// the "cluster_hunter" swarm's stay over a sensed cluster on config/clusters.json.
#include "agents/scripted/structured.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "agents/scripted/swarm_runner.hpp"
#include "services/sim/config.hpp"

namespace isac::scripted {
namespace {

sim::Model scenario(const std::string& name) {
  return sim::make_model(sim::load_config(std::string(ISAC_CONFIG_DIR) + "/" + name + ".json"));
}

// Distance (m) from (x, y) to the segment `s`.
double distance_to(const LaneSegment& s, double x, double y) {
  const double lx = s.x1_m - s.x0_m, ly = s.y1_m - s.y0_m;
  const double t = std::clamp(((x - s.x0_m) * lx + (y - s.y0_m) * ly) / (lx * lx + ly * ly), 0.0, 1.0);
  return std::hypot(s.x0_m + t * lx - x, s.y0_m + t * ly - y);
}

// Flies one episode of `make` on `m` (seed `seed`) and calls `check(t, state)` after every step.
template <typename Make, typename Check>
void fly(const sim::Model& m, uint64_t seed, Make make, Check check) {
  auto s = sim::make_batch_state(m, 1);
  auto a = sim::make_batch_actions(m, 1);
  sim::reset_env(m, s, 0, seed);
  std::vector<std::unique_ptr<ScriptedPolicy>> uavs;
  for (int u = 0; u < m.num_uavs; ++u) {
    uavs.push_back(make());
    uavs.back()->reset(u, 0);
  }
  for (int t = 0; t < m.config.episode.max_steps; ++t) {
    for (int u = 0; u < m.num_uavs; ++u) {
      const auto d = uavs[u]->act(&s.obs[u * m.obs_size]);
      EXPECT_EQ(d.power, m.num_powers - 1);
      a.move[u] = d.move;
      a.power[u] = d.power;
    }
    sim::step(m, s, a);
    check(t, s);
  }
}

// The mean instantaneous coverage of 40 episodes of `policy` on `m`, seed 11.
double mean_instant_coverage(const sim::Model& m, const std::string& policy) {
  double mean = 0;
  const auto episodes = run_scripted_episodes(m, policy, 40, 11);
  for (const auto& e : episodes) mean += e.instant_coverage_mean / episodes.size();
  return mean;
}

TEST(LanesSwarm, SplitsEachLaneAmongItsUavsRoundRobin) {
  // Three lanes, five UAVs: lane 0 has UAVs 0 and 3 (halves), lane 1 has 1 and 4, lane 2 has 2.
  const auto m = scenario("corridors");
  const LaneSegment a = lane_segment(m, 0), b = lane_segment(m, 3), c = lane_segment(m, 2), d = lane_segment(m, 4);
  EXPECT_DOUBLE_EQ(a.x0_m, 0);
  EXPECT_DOUBLE_EQ(a.y0_m, 150);
  EXPECT_DOUBLE_EQ(a.x1_m, 500);
  EXPECT_DOUBLE_EQ(a.y1_m, 250);
  EXPECT_DOUBLE_EQ(b.x0_m, 500);
  EXPECT_DOUBLE_EQ(b.x1_m, 1000);
  EXPECT_DOUBLE_EQ(b.y1_m, 350);
  EXPECT_DOUBLE_EQ(c.x0_m, 1000);
  EXPECT_DOUBLE_EQ(c.y0_m, 750);
  EXPECT_DOUBLE_EQ(c.x1_m, 0);
  EXPECT_DOUBLE_EQ(c.y1_m, 850);
  EXPECT_DOUBLE_EQ(d.x0_m, 500);
  EXPECT_DOUBLE_EQ(d.y0_m, 500);
  EXPECT_DOUBLE_EQ(d.x1_m, 900);
  EXPECT_DOUBLE_EQ(d.y1_m, 0);
}

TEST(LanesSwarm, EachUavReachesItsStretchAndStaysOnIt) {
  // From random starts, a UAV reaches its stretch within the time to cross the area diagonal
  // (1414 m at 20 m/s: 71 steps) and then stays within one move of it, patrolling or holding.
  const auto m = scenario("corridors");
  for (const double patrol : {0.0, 1.0}) {
    LanesOptions options;
    options.patrol_fraction = patrol;
    for (uint64_t seed : {3u, 4u}) {
      fly(
          m, seed, [&] { return make_lanes_policy(m, options); },
          [&](int t, const sim::BatchState& s) {
            if (t < 72) return;
            for (int u = 0; u < m.num_uavs; ++u)
              EXPECT_LE(distance_to(lane_segment(m, u), s.uav_xyz[3 * u], s.uav_xyz[3 * u + 1]), 21.0)
                  << "uav " << u << " step " << t << " patrol " << patrol;
          });
    }
  }
}

TEST(LanesSwarm, HoldsAQuarterAlongItsStretchByDefault) {
  // UAV 2's stretch is lane 2 whole, (1000, 750) -> (0, 850): the default holds at (750, 775).
  const auto m = scenario("corridors");
  fly(
      m, 5, [&] { return make_lanes_policy(m); },
      [&](int t, const sim::BatchState& s) {
        if (t >= 80) {
          EXPECT_LE(std::hypot(s.uav_xyz[6] - 750, s.uav_xyz[7] - 775), 21.0) << t;
        }
      });
}

TEST(LanesSwarm, PatrollingUavTravelsItsWholeSpan) {
  // Patrolling the whole stretch, UAV 2 (the whole of lane 2, 1005 m) flies from end to end:
  // from the centre start it is on the lane by step ~15, at one end by ~40 and at the other by
  // ~90, so its x spans more than 900 m.
  sim::Config c = sim::load_config(std::string(ISAC_CONFIG_DIR) + "/corridors.json");
  c.uav.start = sim::StartMode::kCenter;
  const auto m = sim::make_model(c);
  LanesOptions options;
  options.patrol_fraction = 1.0;
  double lo = 1e9, hi = -1e9;
  fly(
      m, 6, [&] { return make_lanes_policy(m, options); },
      [&](int, const sim::BatchState& s) {
        lo = std::min(lo, s.uav_xyz[6]);
        hi = std::max(hi, s.uav_xyz[6]);
      });
  EXPECT_GT(hi - lo, 900);
}

TEST(LanesSwarm, RefusesAScenarioWithoutCorridors) {
  const auto m = scenario("paper");
  EXPECT_THROW(lane_segment(m, 0), std::invalid_argument);
  try {
    make_scripted_policy("lanes", m);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("\"lanes\" needs corridor lanes: targets.motion \"corridors\" with "
                                         "targets.corridor_lanes_m"),
              std::string::npos)
        << e.what();
  }
}

TEST(LanesSwarm, WatchesMoreCorridorTrafficThanTheLawnmower) {
  // Instantaneous coverage on config/corridors.json (measured over 500 episodes: 0.30 vs 0.25);
  // 40 episodes are enough to tell them apart.
  const auto m = scenario("corridors");
  EXPECT_GT(mean_instant_coverage(m, "lanes"), mean_instant_coverage(m, "lawnmower") + 0.02);
}

// Steps that UAV 0 of `policy` spends within 80 m of (100, 300) on a scenario with a 20 m
// cluster there (about 75 targets) and one at (100, 800) (about 25): a target picks one of
// four centres uniformly, three of them the same. Both lie in UAV 0's strip, x in [0, 200].
int steps_at_the_big_cluster(const std::string& policy) {
  sim::Config c = sim::load_config(std::string(ISAC_CONFIG_DIR) + "/clusters.json");
  c.uav.start = sim::StartMode::kCenter;
  c.targets.cluster_spread_m = 20;
  c.targets.cluster_count = 4;
  c.targets.cluster_centers_m = {100, 300, 100, 300, 100, 300, 100, 800};
  const auto m = sim::make_model(c);
  int steps = 0;
  fly(
      m, 7, [&] { return make_scripted_policy(policy, m); },
      [&](int, const sim::BatchState& s) { steps += std::hypot(s.uav_xyz[0] - 100, s.uav_xyz[1] - 300) <= 80; });
  return steps;
}

TEST(ClusterHunter, StaysOverAClusterItSensed) {
  // The lawnmower passes the cluster on its two lanes; the hunter stays to fly over its targets.
  const int hunter = steps_at_the_big_cluster("cluster_hunter"), sweep = steps_at_the_big_cluster("lawnmower");
  EXPECT_GT(hunter, 2 * sweep) << hunter << " vs " << sweep;
  EXPECT_GT(hunter, 40);
}

TEST(ClusterHunter, WatchesMoreClusteredTargetsThanTheLawnmower) {
  // Instantaneous coverage on config/clusters.json (500 episodes: 0.23 vs 0.19); 40 episodes
  // are enough to tell them apart.
  const auto m = scenario("clusters");
  EXPECT_GT(mean_instant_coverage(m, "cluster_hunter"), mean_instant_coverage(m, "lawnmower") + 0.02);
}

TEST(ClusterHunter, RefusesANonPositiveLaneSpacing) {
  const auto m = scenario("clusters");
  ClusterHunterOptions bad;
  bad.lane_spacing_m = 0;
  EXPECT_THROW(make_cluster_hunter_policy(m, bad), std::invalid_argument);
}

}  // namespace
}  // namespace isac::scripted
