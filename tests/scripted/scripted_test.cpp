#include "agents/scripted/scripted.hpp"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "agents/scripted/swarm_runner.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::scripted {
namespace {

sim::Model paper_model() { return sim::make_model(sim::testing::paper_config()); }

TEST(Scripted, MoveTowardPicksTheClosestDirection) {
  const auto m = paper_model();
  EXPECT_EQ(move_toward(m, 10, 0), 0);
  EXPECT_EQ(move_toward(m, -10, 1), 1);
  EXPECT_EQ(move_toward(m, 0, 5), 2);
  EXPECT_EQ(move_toward(m, 0.1, -5), 3);
  EXPECT_EQ(move_toward(m, 3, 3), 4);
  EXPECT_EQ(move_toward(m, -3, -3.2), 7);
}

TEST(Scripted, UnknownNameIsRejected) {
  const auto m = paper_model();
  EXPECT_THROW(make_scripted_policy("smart", m), std::invalid_argument);
  try {
    make_scripted_policy("smart", m);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("\"smart\" (expected random, greedy, lawnmower, lanes or cluster_hunter)"),
              std::string::npos)
        << e.what();
  }
}

TEST(Scripted, RegistryNamesEveryPolicyOnce) {
  const auto m = paper_model();
  const sim::Model corridors = sim::make_model(sim::load_config(std::string(ISAC_CONFIG_DIR) + "/corridors.json"));
  EXPECT_EQ(scripted_policy_names(),
            (std::vector<std::string>{"random", "greedy", "lawnmower", "lanes", "cluster_hunter"}));
  for (const auto& name : scripted_policy_names()) {
    EXPECT_TRUE(is_scripted_policy(name)) << name;
    EXPECT_NE(make_scripted_policy(name, name == "lanes" ? corridors : m), nullptr) << name;
  }
  EXPECT_EQ(scripted_baseline_names(), (std::vector<std::string>{"random", "greedy", "lawnmower"}));
  EXPECT_FALSE(is_scripted_policy("smart"));
  EXPECT_FALSE(is_scripted_policy(""));
  EXPECT_FALSE(is_scripted_policy("Greedy"));
}

TEST(Scripted, RegistryFormatsTheListForMessagesAndUsage) {
  EXPECT_EQ(scripted_policy_list(), "random, greedy, lawnmower, lanes or cluster_hunter");
  EXPECT_EQ(scripted_policy_list("a checkpoint file"),
            "random, greedy, lawnmower, lanes, cluster_hunter or a checkpoint file");
  EXPECT_EQ(scripted_policy_choices(), "random|greedy|lawnmower|lanes|cluster_hunter");
}

TEST(Scripted, RunsAreDeterministic) {
  const auto paper = paper_model();
  const sim::Model corridors = sim::make_model(sim::load_config(std::string(ISAC_CONFIG_DIR) + "/corridors.json"));
  for (const auto& name : scripted_policy_names()) {
    const sim::Model& m = name == "lanes" ? corridors : paper;
    const auto a = run_scripted_episodes(m, name, 3, 17), b = run_scripted_episodes(m, name, 3, 17);
    for (int e = 0; e < 3; ++e) {
      EXPECT_EQ(a[e].discounted_reward, b[e].discounted_reward) << name;
      EXPECT_EQ(a[e].coverage, b[e].coverage) << name;
      EXPECT_EQ(a[e].steps, 100);
    }
  }
}

TEST(Scripted, BatchWidthDoesNotChangeEpisodes) {
  const auto m = paper_model();
  const auto wide = run_scripted_episodes(m, "greedy", 5, 4, 16), narrow = run_scripted_episodes(m, "greedy", 5, 4, 2);
  for (int e = 0; e < 5; ++e) EXPECT_EQ(wide[e].discounted_reward, narrow[e].discounted_reward);
}

TEST(Scripted, LawnmowerCoversMoreThanRandom) {
  // A sweep of the whole area must beat a random walk on coverage (measured: ~99 % vs ~83 %).
  const auto m = paper_model();
  const auto sweep = sim::summarize_episodes("lawnmower", run_scripted_episodes(m, "lawnmower", 8, 1));
  const auto walk = sim::summarize_episodes("random", run_scripted_episodes(m, "random", 8, 1));
  EXPECT_GT(sweep["coverage_mean"].get<double>(), walk["coverage_mean"].get<double>());
}

TEST(Scripted, LawnmowerStaysInItsStrip) {
  sim::Config c = sim::testing::paper_config();
  c.uav.start = sim::StartMode::kCenter;
  const auto m = sim::make_model(c);
  auto s = sim::make_batch_state(m, 1);
  auto a = sim::make_batch_actions(m, 1);
  sim::reset_env(m, s, 0, 3);
  std::vector<std::unique_ptr<ScriptedPolicy>> uavs;
  for (int u = 0; u < m.num_uavs; ++u) {
    uavs.push_back(make_scripted_policy("lawnmower", m));
    uavs.back()->reset(u, 0);
  }
  for (int t = 0; t < 100; ++t) {
    for (int u = 0; u < m.num_uavs; ++u) {
      const auto d = uavs[u]->act(&s.obs[u * m.obs_size]);
      a.move[u] = d.move;
      a.power[u] = d.power;
    }
    sim::step(m, s, a);
  }
  // After 100 steps (2 km), each UAV is inside its own fifth of the area (+ one step).
  for (int u = 0; u < m.num_uavs; ++u) {
    EXPECT_GE(s.uav_xyz[3 * u], 200.0 * u - 20) << u;
    EXPECT_LE(s.uav_xyz[3 * u], 200.0 * (u + 1) + 20) << u;
  }
}

// The observation of a UAV at (x_m, y_m) with nothing sensed.
std::vector<float> observation_at(const sim::Model& m, double x_m, double y_m) {
  std::vector<float> o(m.obs_size, 0.0f);
  o[sim::kObsOwnX] = static_cast<float>(x_m / m.config.area.width_m);
  o[sim::kObsOwnY] = static_cast<float>(y_m / m.config.area.height_m);
  return o;
}

TEST(Scripted, ReplanningLawnmowerGoesOnPastAMissedWaypoint) {
  // UAV 0's sweep: (50, 50) -> (50, 950) -> (150, 950) -> ... A UAV that flew up its first
  // lane and overshot the lane end 30 m to the side is sent back to the missed point by the
  // baseline, and on to the next lane by the teacher.
  const auto m = paper_model();
  auto baseline = make_scripted_policy("lawnmower", m);
  auto teacher = make_lawnmower_teacher(m);
  baseline->reset(0, 0);
  teacher->reset(0, 0);
  for (const double y : {40.0, 50.0, 300.0, 600.0, 900.0}) {  // up the first lane, both alike
    const auto o = observation_at(m, 50, y);
    EXPECT_EQ(baseline->act(o.data()).move, teacher->act(o.data()).move) << y;
  }
  const auto past = observation_at(m, 80, 990);
  const int back = baseline->act(past.data()).move, on = teacher->act(past.data()).move;
  EXPECT_EQ(back, move_toward(m, 50 - 80, 950 - 990));
  EXPECT_EQ(on, move_toward(m, 150 - 80, 950 - 990));
  // Flown from the start it sweeps as well as the baseline.
  const auto ref = run_scripted_episodes(m, "lawnmower", 20, 5);
  const auto replanned = run_scripted_episodes(
      m, [&] { return make_lawnmower_teacher(m); }, 20, 5);
  double a = 0, b = 0;
  for (size_t e = 0; e < ref.size(); ++e) {
    a += ref[e].coverage / ref.size();
    b += replanned[e].coverage / ref.size();
  }
  EXPECT_NEAR(b, a, 0.01);
  EXPECT_GT(b, 0.95);
}

TEST(Scripted, NearestCornerTeacherStartsItsSweepFromTheNearestCornerOfItsStrip) {
  // UAV 1's strip is x in [200, 400]; with one lane per strip (200 m) the lane is x = 300,
  // from y = 100 to y = 900. A UAV starting at (390, 880) is nearest the top end: the teacher
  // heads there, the baseline-corner teacher to the bottom end.
  const auto m = paper_model();
  LawnmowerTeacher sweep;
  sweep.lane_spacing_m = 200;
  auto bottom = make_lawnmower_teacher(m, sweep);
  sweep.from_nearest_corner = true;
  auto nearest = make_lawnmower_teacher(m, sweep);
  bottom->reset(1, 0);
  nearest->reset(1, 0);
  const auto start = observation_at(m, 390, 880);
  EXPECT_EQ(bottom->act(start.data()).move, move_toward(m, 300 - 390, 100 - 880));
  EXPECT_EQ(nearest->act(start.data()).move, move_toward(m, 300 - 390, 900 - 880));
  // At the top end it turns down the lane, and the power is the highest level.
  const auto top = observation_at(m, 300, 895);
  const Decision d = nearest->act(top.data());
  EXPECT_EQ(d.move, move_toward(m, 0, 100 - 895));
  EXPECT_EQ(d.power, m.num_powers - 1);
  // A start nearer the strip's right border picks the right-most lane first at 100 m spacing.
  sweep.lane_spacing_m = 100;
  auto two_lanes = make_lawnmower_teacher(m, sweep);
  two_lanes->reset(1, 0);
  const auto right = observation_at(m, 395, 60);
  EXPECT_EQ(two_lanes->act(right.data()).move, move_toward(m, 350 - 395, 50 - 60));
  // On moving targets, flown from the start, it covers more than the baseline (whose corner is
  // fixed): the reason it is a teacher.
  const sim::Model mm = sim::make_model(sim::load_config(std::string(ISAC_CONFIG_DIR) + "/moving.json"));
  sweep.lane_spacing_m = 200;
  const auto base = run_scripted_episodes(mm, "lawnmower", 40, 5);
  const auto taught = run_scripted_episodes(
      mm, [&] { return make_lawnmower_teacher(mm, sweep); }, 40, 5);
  double a = 0, b = 0;
  for (size_t e = 0; e < base.size(); ++e) {
    a += base[e].coverage / base.size();
    b += taught[e].coverage / base.size();
  }
  EXPECT_GT(b, a);
}

}  // namespace
}  // namespace isac::scripted
