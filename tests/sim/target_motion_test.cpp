// Moving targets (targets.motion = random_waypoint): trajectories are a function of the
// episode's seed alone, stay in targets.area_m, fly at speeds in targets.speed_mps and pause
// within targets.pause_s; sensing follows them exactly; and static episodes are bit-identical
// to the code path before targets could move (golden hashes recorded from that code).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/sensing.hpp"
#include "services/sim/throughput.hpp"
#include "services/sim/world.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

// FNV-1a over raw bytes: a fingerprint of an episode's numbers.
class Fingerprint {
 public:
  // Adds `bytes` bytes at `data`.
  void add(const void* data, size_t bytes) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i) {
      hash_ ^= b[i];
      hash_ *= 1099511628211ull;
    }
  }
  // Adds every element of a vector.
  template <typename T>
  void add(const std::vector<T>& v) {
    add(v.data(), v.size() * sizeof(T));
  }
  // The fingerprint so far.
  uint64_t value() const { return hash_; }

 private:
  uint64_t hash_ = 1469598103934665603ull;
};

// Fingerprint of one episode of `model` (world seed episode_world_seed(seed, 0)) under random
// moves and powers from Rng(seed + 100): targets and observations after reset, then each
// step's metrics, observations, adapted messages and RCS draws; `reward_sum` gets the sum
// of the step rewards.
uint64_t episode_fingerprint(const Model& model, uint64_t seed, double& reward_sum) {
  BatchState s = make_batch_state(model, 1);
  BatchActions a = make_batch_actions(model, 1);
  reset_env(model, s, 0, episode_world_seed(seed, 0));
  Rng actions(seed + 100);
  Fingerprint f;
  f.add(s.target_xyz);
  f.add(s.obs);
  reward_sum = 0;
  for (int t = 0; t < model.config.episode.max_steps; ++t) {
    for (int u = 0; u < model.num_uavs; ++u) {
      a.move[u] = static_cast<int>(actions.below(8));
      a.power[u] = static_cast<int>(actions.below(model.num_powers));
    }
    step(model, s, a);
    const StepMetrics& x = s.metrics[0];
    for (double v : {x.reward, x.reward_db_sum, x.instant_coverage, x.episode_coverage}) f.add(&v, sizeof v);
    f.add(&x.decoded, sizeof x.decoded);
    f.add(&x.sensed_links, sizeof x.sensed_links);
    f.add(s.obs);
    f.add(s.adapted);
    f.add(s.target_rcs_dbsm);
    reward_sum += x.reward;
  }
  return f.value();
}

// The paper's scenario with random-waypoint targets.
Config moving_config(std::vector<double> speed_mps = {5, 15}, std::vector<double> pause_s = {0, 10}) {
  Config c = testing::paper_config();
  c.targets.motion = TargetMotion::kRandomWaypoint;
  c.targets.speed_min_mps = speed_mps[0];
  c.targets.speed_max_mps = speed_mps[1];
  c.targets.pause_min_s = pause_s[0];
  c.targets.pause_max_s = pause_s[1];
  return c;
}

// Target positions [step][target][x, y, z] of one episode (step 0 = after reset).
std::vector<std::vector<double>> trajectories(const Model& model, uint64_t world_seed, uint64_t action_seed,
                                              int steps) {
  BatchState s = make_batch_state(model, 1);
  BatchActions a = make_batch_actions(model, 1);
  reset_env(model, s, 0, world_seed);
  Rng rng(action_seed);
  std::vector<std::vector<double>> out{s.target_xyz};
  for (int t = 0; t < steps; ++t) {
    randomize_actions(model, a, rng);
    step(model, s, a);
    out.push_back(s.target_xyz);
  }
  return out;
}

TEST(TargetMotion, StaticEpisodesAreBitIdenticalToTheCodeBeforeMotion) {
  // Recorded with the world model of commit 15bffa1 (before per-target motion generators and
  // the targets.speed_mps range): every observation, message, metric and RCS draw of a
  // 100-step episode of each shipped static config.
  struct Golden {
    const char* config;
    uint64_t seed, fingerprint;
    double reward_sum;
  };
  const Golden goldens[] = {
      {"paper.json", 2001, 0xce9cb8e8ddfd828dull, 0x1.c99c4a62ae5b3p+15},
      {"paper.json", 7, 0x97f2916ff85511b8ull, 0x1.a5bff460b6224p+15},
      {"paper_tuned.json", 2001, 0x275bcaf6fd88e5e1ull, 0x1.bp+5},
      {"paper_tuned.json", 7, 0x3402cc19e3736fa3ull, 0x1.c8p+5},
  };
  for (const auto& g : goldens) {
    const Model model = make_model(load_config(std::string(ISAC_CONFIG_DIR) + "/" + g.config));
    ASSERT_EQ(model.config.targets.motion, TargetMotion::kStatic);
    double reward_sum = 0;
    EXPECT_EQ(episode_fingerprint(model, g.seed, reward_sum), g.fingerprint) << g.config << " seed " << g.seed;
    EXPECT_EQ(reward_sum, g.reward_sum) << g.config << " seed " << g.seed;
  }
}

TEST(TargetMotion, StaticTargetsNeverMoveAndHoldNoMotionState) {
  const Model model = make_model(testing::paper_config());
  const auto path = trajectories(model, 3, 4, 50);
  for (const auto& positions : path) EXPECT_EQ(positions, path[0]);
  const BatchState s = make_batch_state(model, 2);
  EXPECT_TRUE(s.target_rng.empty());
  EXPECT_TRUE(s.target_speed_mps.empty());
}

TEST(TargetMotion, TrajectoriesDependOnTheSeedAlone) {
  const Model model = make_model(moving_config());
  const auto a = trajectories(model, 11, 1, 100);
  // The same seed gives the same trajectories, whatever the UAVs do.
  EXPECT_EQ(trajectories(model, 11, 1, 100), a);
  EXPECT_EQ(trajectories(model, 11, 2, 100), a);
  // Another seed gives other trajectories.
  const auto b = trajectories(model, 12, 1, 100);
  EXPECT_NE(b[0], a[0]);
  EXPECT_NE(b.back(), a.back());
  // The targets did move.
  EXPECT_NE(a.back(), a[0]);
  // Each target has its own generator: a target's path does not depend on how many targets
  // the scenario has after it.
  Config fewer = moving_config();
  fewer.targets.count = 40;
  const auto c = trajectories(make_model(fewer), 11, 1, 100);
  for (size_t t = 0; t < a.size(); ++t) {
    ASSERT_EQ(c[t].size(), 40u * 3);
    EXPECT_EQ(std::vector<double>(a[t].begin(), a[t].begin() + 40 * 3), c[t]) << "step " << t;
  }
}

TEST(TargetMotion, MotionDrawsNothingFromTheWorldStream) {
  // Static and moving episodes of one seed draw the same RCS and shadowing values.
  const Model still = make_model(testing::paper_config()), moving = make_model(moving_config());
  BatchState s = make_batch_state(still, 1), m = make_batch_state(moving, 1);
  BatchActions a = make_batch_actions(still, 1);
  reset_env(still, s, 0, 21);
  reset_env(moving, m, 0, 21);
  EXPECT_EQ(s.target_xyz, m.target_xyz);
  Rng rng(22);
  for (int t = 0; t < 30; ++t) {
    randomize_actions(still, a, rng);
    step(still, s, a);
    step(moving, m, a);
    EXPECT_EQ(s.target_rcs_dbsm, m.target_rcs_dbsm) << "step " << t;
    EXPECT_EQ(s.shadowing_db, m.shadowing_db) << "step " << t;
  }
  EXPECT_NE(s.target_xyz, m.target_xyz);
}

TEST(TargetMotion, TargetsStayInTheirAreaAtSpeedsAndPausesInRange) {
  // A tenth of a second per step, so that a whole step without motion is part of a pause.
  Config c = moving_config({5, 15}, {2, 6});
  c.targets.area_m = {100, 200, 400, 700};
  c.targets.count = 30;
  c.episode.step_s = 0.1;
  c.episode.max_steps = 6000;
  const Model model = make_model(c);
  BatchState s = make_batch_state(model, 1);
  BatchActions a = make_batch_actions(model, 1);
  reset_env(model, s, 0, 31);
  const int q = c.targets.count;
  const double dt = c.episode.step_s, eps = 1e-9;
  std::vector<int> still_steps(q, 0);
  int pauses = 0, full_speed_steps = 0;
  double slowest = 1e9, fastest = 0;
  for (int t = 0; t < c.episode.max_steps; ++t) {
    const auto before = s.target_xyz, waypoints = s.target_waypoint_xy, speeds = s.target_speed_mps;
    step(model, s, a);
    for (int i = 0; i < q; ++i) {
      const double* p = &s.target_xyz[3 * i];
      EXPECT_GE(p[0], 100 - eps);
      EXPECT_LE(p[0], 400 + eps);
      EXPECT_GE(p[1], 200 - eps);
      EXPECT_LE(p[1], 700 + eps);
      EXPECT_EQ(p[2], before[3 * i + 2]);  // the altitude stays
      EXPECT_GE(s.target_speed_mps[i], 5);
      EXPECT_LE(s.target_speed_mps[i], 15);
      const double moved_m = std::hypot(p[0] - before[3 * i], p[1] - before[3 * i + 1]);
      EXPECT_LE(moved_m, 15 * dt + eps);
      // A step that neither reached the waypoint nor started another leg moves the leg's speed.
      const bool same_leg = waypoints[2 * i] == s.target_waypoint_xy[2 * i] &&
                            waypoints[2 * i + 1] == s.target_waypoint_xy[2 * i + 1] &&
                            !(p[0] == waypoints[2 * i] && p[1] == waypoints[2 * i + 1]);
      if (same_leg && moved_m > 0) {
        EXPECT_NEAR(moved_m, speeds[i] * dt, 1e-9);
        slowest = std::min(slowest, speeds[i]);
        fastest = std::max(fastest, speeds[i]);
        ++full_speed_steps;
      }
      // A pause of P seconds that began inside a step holds the target still for L whole steps
      // with L dt <= P < (L + 2) dt.
      if (moved_m == 0) {
        ++still_steps[i];
      } else if (still_steps[i] > 0) {
        EXPECT_LE(still_steps[i] * dt, 6 + eps) << "target " << i;
        EXPECT_GE((still_steps[i] + 2) * dt, 2 - eps) << "target " << i;
        ++pauses;
        still_steps[i] = 0;
      }
    }
  }
  // The range was used, not one value of it, and pauses happened.
  EXPECT_GT(full_speed_steps, 1000);
  EXPECT_LT(slowest, 6);
  EXPECT_GT(fastest, 14);
  EXPECT_GT(pauses, 20);
}

TEST(TargetMotion, WithoutPausesTargetsKeepMovingThroughWaypoints) {
  Config c = moving_config({10, 10}, {0, 0});
  c.episode.max_steps = 300;
  const Model model = make_model(c);
  const auto path = trajectories(model, 41, 1, 300);
  int legs_done = 0;
  for (size_t t = 1; t < path.size(); ++t) {
    for (int i = 0; i < c.targets.count; ++i) {
      const double moved_m =
          std::hypot(path[t][3 * i] - path[t - 1][3 * i], path[t][3 * i + 1] - path[t - 1][3 * i + 1]);
      // 10 m of path per step; a turn at a waypoint shortens the straight-line displacement.
      EXPECT_LE(moved_m, 10 + 1e-9);
      EXPECT_GT(moved_m, 0) << "target " << i << " step " << t;
      legs_done += moved_m < 10 - 1e-6;
    }
  }
  EXPECT_GT(legs_done, 0);
}

TEST(TargetMotion, SensingOfMovingTargetsEqualsAFromScratchRecomputation) {
  const Model model = make_model(moving_config());
  const Config& c = model.config;
  const int M = model.num_uavs, K = model.num_bs, q = model.num_targets, qm = model.q_max;
  BatchState s = make_batch_state(model, 1);
  BatchActions a = make_batch_actions(model, 1);
  reset_env(model, s, 0, 51);
  Rng rng(52);
  std::vector<double> snr_db(static_cast<size_t>(K) * q);
  std::vector<int> links(qm);
  const double budget_db = sensing_budget_db(c.sensing, c.uav.gain_dbi);
  const auto floored = [&](double d) { return std::max(d, c.sensing.min_distance_m); };
  long compared = 0;
  for (int t = 0; t < c.episode.max_steps; ++t) {
    randomize_actions(model, a, rng);
    step(model, s, a);
    std::vector<uint8_t> sensed_now(q, 0);
    for (int m = 0; m < M; ++m) {
      const Vec3 uav{s.uav_xyz[3 * m], s.uav_xyz[3 * m + 1], s.uav_xyz[3 * m + 2]};
      for (int k = 0; k < K; ++k) {
        for (int i = 0; i < q; ++i) {
          const Vec3 target{s.target_xyz[3 * i], s.target_xyz[3 * i + 1], s.target_xyz[3 * i + 2]};
          snr_db[k * q + i] =
              sensing_snr_db(budget_db, s.target_rcs_dbsm[i], floored(distance_m(c.base_stations[k], target)),
                             floored(distance_m(target, uav)));
        }
      }
      const int n = select_sensed_links(snr_db.data(), K * q, c.sensing.threshold_db, qm, links.data());
      ASSERT_EQ(s.sensed_count[m], n) << "step " << t << " uav " << m;
      for (int r = 0; r < n; ++r) {
        ASSERT_EQ(s.sensed_link[m * qm + r], links[r]) << "step " << t << " uav " << m << " rank " << r;
        EXPECT_NEAR(s.sensed_snr_db[m * qm + r], snr_db[links[r]], 1e-9);
        sensed_now[links[r] % q] = 1;
        ++compared;
      }
    }
    int now = 0;
    for (int i = 0; i < q; ++i) now += sensed_now[i];
    EXPECT_DOUBLE_EQ(s.metrics[0].instant_coverage, static_cast<double>(now) / q) << "step " << t;
  }
  EXPECT_GT(compared, 1000);
}

TEST(TargetMotion, SensedLinksEqualTheBruteForceRuleBitForBit) {
  // After every step of static and moving scenes, M = 5 and 20, q = 100 and 1000: each UAV's
  // links and SNRs equal the rule applied to every link of the step (the world's own linear
  // values: BS gain x RCS, times 1 / d^2 to the UAV), sorted by (SNR descending, index
  // ascending) with the threshold applied, bit for bit.
  long compared = 0;
  for (const bool moving : {false, true}) {
    for (const int M : {5, 20}) {
      for (const int q : {100, 1000}) {
        Config c = moving ? moving_config() : testing::paper_config();
        c.uav.count = M;
        c.targets.count = q;
        const Model model = make_model(c);
        const int K = model.num_bs, qm = model.q_max;
        BatchState s = make_batch_state(model, 2);
        BatchActions a = make_batch_actions(model, 2);
        reset_all(model, s, 61 + M + q);
        Rng rng(62);
        const double min_d2 = c.sensing.min_distance_m * c.sensing.min_distance_m;
        std::vector<double> snr(static_cast<size_t>(K) * q);
        for (int t = 0; t < 60; ++t) {
          randomize_actions(model, a, rng);
          step(model, s, a);
          for (int env = 0; env < 2; ++env) {
            for (int m = 0; m < M; ++m) {
              const double* u = &s.uav_xyz[(static_cast<size_t>(env) * M + m) * 3];
              for (int i = 0; i < q; ++i) {
                const double* p = &s.target_xyz[(static_cast<size_t>(env) * q + i) * 3];
                const double dx = u[0] - p[0], dy = u[1] - p[1], dz = u[2] - p[2];
                const double inv_d2 = 1.0 / std::max(dx * dx + dy * dy + dz * dz, min_d2);
                const double rcs_lin =
                    std::exp(s.target_rcs_dbsm[static_cast<size_t>(env) * q + i] * 0.23025850929940458);
                for (int k = 0; k < K; ++k) {
                  snr[k * q + i] = s.bs_target_gain[static_cast<size_t>(env) * K * q + k * q + i] * rcs_lin * inv_d2;
                }
              }
              std::vector<int> want;
              for (int l = 0; l < K * q; ++l) {
                if (snr[l] >= model.threshold_lin) want.push_back(l);
              }
              std::sort(want.begin(), want.end(),
                        [&](int x, int y) { return snr[x] > snr[y] || (snr[x] == snr[y] && x < y); });
              if (static_cast<int>(want.size()) > qm) want.resize(qm);
              const size_t um = static_cast<size_t>(env) * M + m;
              ASSERT_EQ(s.sensed_count[um], static_cast<int>(want.size()))
                  << "moving " << moving << " M " << M << " q " << q << " step " << t << " uav " << m;
              for (size_t r = 0; r < want.size(); ++r) {
                ASSERT_EQ(s.sensed_link[um * qm + r], want[r]) << "step " << t << " uav " << m << " rank " << r;
                ASSERT_EQ(s.sensed_snr_db[um * qm + r], 10.0 * std::log10(snr[want[r]]));
                ++compared;
              }
            }
          }
        }
      }
    }
  }
  EXPECT_GT(compared, 50000);
}

}  // namespace
}  // namespace isac::sim
