#include "services/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/throughput.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

Model paper_model() { return make_model(testing::paper_config()); }

// Runs one episode with random actions from `action_seed`, returning the final state.
BatchState run_episode(const Model& model, int envs, uint64_t seed, uint64_t action_seed) {
  BatchState s = make_batch_state(model, envs);
  BatchActions a = make_batch_actions(model, envs);
  reset_all(model, s, seed);
  Rng rng(action_seed);
  for (int t = 0; t < model.config.episode.max_steps; ++t) {
    randomize_actions(model, a, rng);
    step(model, s, a);
  }
  return s;
}

TEST(World, ShapesFollowTheModel) {
  const Model m = paper_model();
  EXPECT_EQ(m.obs_size, 2 + 6 * m.q_max);
  EXPECT_EQ(m.adapted_size, m.message_size + 2);
  const BatchState s = make_batch_state(m, 3);
  EXPECT_EQ(s.obs.size(), 3u * m.num_uavs * m.obs_size);
  EXPECT_EQ(s.adapted.size(), 3u * m.num_uavs * (m.num_uavs - 1) * m.adapted_size);
}

TEST(World, MovesAreTheEightDirectionsAtSpeed) {
  const Model m = paper_model();
  for (int mv = 0; mv < kNumMoves; ++mv) {
    EXPECT_NEAR(std::hypot(m.move_dx_m[mv], m.move_dy_m[mv]), 20.0, 1e-12) << mv;
  }
  EXPECT_EQ(m.move_dx_m[kHoverMove], 0);
  EXPECT_EQ(m.move_dy_m[kHoverMove], 0);
}

TEST(World, MovesAreClippedToTheBorder) {
  const Model m = paper_model();
  BatchState s = make_batch_state(m, 1);
  BatchActions a = make_batch_actions(m, 1);
  reset_env(m, s, 0, 11);
  // UAV 0 in the corner (5, 995) moving (-v/sqrt2, +v/sqrt2); UAV 1 at x = 990 moving +x.
  s.uav_xyz[0] = 5;
  s.uav_xyz[1] = 995;
  s.uav_xyz[3] = 990;
  s.uav_xyz[4] = 500;
  a.move[0] = 6;
  a.move[1] = 0;
  step(m, s, a);
  EXPECT_EQ(s.uav_xyz[0], 0);
  EXPECT_EQ(s.uav_xyz[1], 1000);
  EXPECT_EQ(s.uav_xyz[3], 1000);
  EXPECT_EQ(s.uav_xyz[4], 500);
  EXPECT_EQ(s.uav_xyz[2], 25);  // altitude is fixed
}

TEST(World, SameSeedGivesBitIdenticalEpisodes) {
  const Model m = paper_model();
  const BatchState a = run_episode(m, 2, 5, 9), b = run_episode(m, 2, 5, 9);
  ASSERT_EQ(a.obs.size(), b.obs.size());
  EXPECT_EQ(0, std::memcmp(a.obs.data(), b.obs.data(), a.obs.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(a.adapted.data(), b.adapted.data(), a.adapted.size() * sizeof(float)));
  EXPECT_EQ(a.uav_xyz, b.uav_xyz);
  EXPECT_EQ(a.sinr_db, b.sinr_db);
  for (int e = 0; e < 2; ++e) EXPECT_EQ(a.metrics[e].reward, b.metrics[e].reward);
  const BatchState c = run_episode(m, 2, 6, 9);
  EXPECT_NE(a.target_xyz, c.target_xyz);
}

TEST(World, AnEnvironmentDoesNotDependOnItsBatch) {
  const Model m = paper_model();
  BatchState wide = make_batch_state(m, 4), alone = make_batch_state(m, 1);
  BatchActions aw = make_batch_actions(m, 4), aa = make_batch_actions(m, 1);
  const uint64_t seed = episode_world_seed(77, 3);
  for (int e = 0; e < 4; ++e) reset_env(m, wide, e, episode_world_seed(1, e));
  reset_env(m, wide, 2, seed);
  reset_env(m, alone, 0, seed);
  Rng rng(4);
  const int M = m.num_uavs;
  for (int t = 0; t < 30; ++t) {
    randomize_actions(m, aw, rng);
    for (int u = 0; u < M; ++u) {
      aa.move[u] = aw.move[2 * M + u];
      aa.power[u] = aw.power[2 * M + u];
    }
    std::copy(aw.message.begin() + 2 * M * m.message_size, aw.message.begin() + 3 * M * m.message_size,
              aa.message.begin());
    step(m, wide, aw);
    step(m, alone, aa);
    ASSERT_EQ(wide.metrics[2].reward, alone.metrics[0].reward) << "step " << t;
  }
  EXPECT_EQ(0, std::memcmp(&wide.obs[2 * M * m.obs_size], alone.obs.data(), M * m.obs_size * sizeof(float)));
}

TEST(World, EpisodeEndsAfterMaxSteps) {
  const Model m = paper_model();
  BatchState s = run_episode(m, 1, 1, 1);
  EXPECT_TRUE(s.done[0]);
  EXPECT_EQ(s.step[0], 100);
  const auto before = s.uav_xyz;
  BatchActions a = make_batch_actions(m, 1);
  a.move.assign(a.move.size(), 0);
  step(m, s, a);  // done environments are left alone
  EXPECT_EQ(s.uav_xyz, before);
  EXPECT_EQ(s.step[0], 100);
}

TEST(World, ObservationsListSensedTargetsStrongestFirst) {
  const Model m = paper_model();
  BatchState s = run_episode(m, 1, 3, 3);
  const int M = m.num_uavs, q = m.num_targets;
  int listed_total = 0;
  for (int u = 0; u < M; ++u) {
    const float* o = &s.obs[u * m.obs_size];
    EXPECT_FLOAT_EQ(o[kObsOwnX], static_cast<float>(s.uav_xyz[3 * u] / 1000));
    EXPECT_FLOAT_EQ(o[kObsOwnY], static_cast<float>(s.uav_xyz[3 * u + 1] / 1000));
    float previous = 1e30f;
    bool padding = false;
    for (int e = 0; e < m.q_max; ++e) {
      const float* entry = o + obs_entry_offset(e);
      if (entry[kEntryValid] == 0) {
        padding = true;
        for (int k = 0; k < kObsEntrySize; ++k) EXPECT_EQ(entry[k], 0);
        continue;
      }
      EXPECT_FALSE(padding) << "valid entry after padding";
      EXPECT_EQ(entry[kEntryValid], 1);
      EXPECT_GE(entry[kEntrySnr], 0);  // at or above threshold
      EXPECT_LE(entry[kEntrySnr], previous);
      previous = entry[kEntrySnr];
      for (int k = kEntryTargetX; k <= kEntryBsY; ++k) {
        EXPECT_GE(entry[k], 0);
        EXPECT_LE(entry[k], 1);
      }
      ++listed_total;
    }
    // The first entry is the UAV's best link.
    if (s.sensed_count[u] > 0) {
      const int best = s.sensed_link[u * m.q_max];
      EXPECT_FLOAT_EQ(o[obs_entry_offset(0) + kEntryTargetX], static_cast<float>(s.target_xyz[3 * (best % q)] / 1000));
    }
  }
  EXPECT_GT(listed_total, 0);
}

TEST(World, AdaptedMessagesFollowLinkStatus) {
  const Model m = paper_model();
  BatchState s = make_batch_state(m, 1);
  BatchActions a = make_batch_actions(m, 1);
  reset_env(m, s, 0, 21);
  const int M = m.num_uavs, sz = m.message_size;
  // Before any transmission every adapted message is "lost".
  for (int slot = 0; slot < M * (M - 1); ++slot)
    EXPECT_EQ(s.adapted[slot * m.adapted_size + adapted_status_offset(sz)], -1);
  for (int i = 0; i < M * sz; ++i) a.message[i] = static_cast<float>(1000 + i);
  a.power.assign(M, m.num_powers - 1);
  a.move.assign(M, kHoverMove);
  step(m, s, a);
  int decoded = 0, not_decoded = 0;
  for (int j = 0; j < M; ++j) {
    int slot = 0;
    for (int sender = 0; sender < M; ++sender) {
      if (sender == j) continue;
      const float* msg = &s.adapted[((j * (M - 1)) + slot++) * m.adapted_size];
      const auto st = s.link_status[sender * M + j];
      EXPECT_EQ(msg[adapted_status_offset(sz)], static_cast<float>(static_cast<int>(st)));
      EXPECT_EQ(msg[adapted_sender_offset(sz)], static_cast<float>(sender));
      if (st == LinkStatus::kDecoded) {
        ++decoded;
        for (int c = 0; c < sz; ++c) EXPECT_EQ(msg[c], 1000 + sender * sz + c);
      } else {
        ++not_decoded;
        EXPECT_LT(std::abs(msg[0]), 100);  // noise, not the message
      }
    }
  }
  EXPECT_EQ(decoded + not_decoded, M * (M - 1));
  EXPECT_EQ(s.metrics[0].transmitted, M * (M - 1));
  EXPECT_EQ(s.metrics[0].decoded, decoded);
}

TEST(World, SilentUavsSendNothing) {
  const Model m = paper_model();
  BatchState s = make_batch_state(m, 1);
  BatchActions a = make_batch_actions(m, 1);  // all hover + silent
  reset_env(m, s, 0, 2);
  step(m, s, a);
  EXPECT_EQ(s.metrics[0].transmitted, 0);
  for (int i = 0; i < m.num_uavs * m.num_uavs; ++i) EXPECT_EQ(s.link_status[i], LinkStatus::kLost);
}

TEST(World, OutOfRangeActionsAreRejected) {
  const Model m = paper_model();
  BatchState s = make_batch_state(m, 1);
  BatchActions a = make_batch_actions(m, 1);
  reset_env(m, s, 0, 2);
  a.move[1] = 9;
  EXPECT_THROW(step(m, s, a), std::invalid_argument);
  a.move[1] = 0;
  a.power[2] = m.num_powers;
  try {
    step(m, s, a);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("uav 2"), std::string::npos);
  }
  EXPECT_EQ(s.step[0], 0);  // a rejected step changes nothing
}

TEST(World, CoverageAndRewardAreConsistent) {
  const Model m = paper_model();
  BatchState s = make_batch_state(m, 1);
  BatchActions a = make_batch_actions(m, 1);
  reset_env(m, s, 0, 8);
  Rng rng(8);
  double previous = 0;
  for (int t = 0; t < 100; ++t) {
    randomize_actions(m, a, rng);
    step(m, s, a);
    const StepMetrics& x = s.metrics[0];
    EXPECT_GE(x.episode_coverage, previous);  // coverage never falls within an episode
    EXPECT_GE(x.episode_coverage, x.instant_coverage);
    previous = x.episode_coverage;
    double sum_db = 0;
    int n = 0;
    for (int u = 0; u < m.num_uavs; ++u)
      for (int r = 0; r < s.sensed_count[u]; ++r, ++n) sum_db += s.sensed_snr_db[u * m.q_max + r];
    EXPECT_NEAR(x.reward_db_sum, sum_db, 1e-9);
    EXPECT_NEAR(x.reward, sum_db - n * m.config.sensing.threshold_db, 1e-9);  // db_above_threshold
    EXPECT_EQ(x.sensed_links, n);
  }
}

TEST(World, NewTargetsRewardIsTheCoverageGain) {
  Config c = testing::paper_config();
  c.reward.mode = RewardMode::kNewTargets;
  const Model m = make_model(c);
  BatchState s = make_batch_state(m, 1);
  BatchActions a = make_batch_actions(m, 1);
  reset_env(m, s, 0, 8);
  Rng rng(8);
  double previous = s.metrics[0].episode_coverage, total = 0;
  for (int t = 0; t < 100; ++t) {
    randomize_actions(m, a, rng);
    step(m, s, a);
    const StepMetrics& x = s.metrics[0];
    EXPECT_EQ(x.reward, x.new_targets);
    EXPECT_NEAR(x.new_targets, (x.episode_coverage - previous) * m.num_targets, 1e-9);
    previous = x.episode_coverage;
    total += x.reward;
  }
  EXPECT_GT(total, 0);
}

TEST(World, RewardModes) {
  const double snr[3] = {-5, 0, 10};
  EXPECT_DOUBLE_EQ(reward_of(RewardMode::kDbSum, snr, 3, -10), 5);
  EXPECT_DOUBLE_EQ(reward_of(RewardMode::kDbAboveThreshold, snr, 3, -10), 35);
  EXPECT_NEAR(reward_of(RewardMode::kLinearSnr, snr, 3, -10), std::pow(10, -0.5) + 1 + 10, 1e-12);
  EXPECT_DOUBLE_EQ(reward_of(RewardMode::kSensedCount, snr, 3, -10), 3);
}

TEST(World, RcsIsDrawnFromEachTargetsModel) {
  Config c = testing::paper_config();
  c.targets.count = 3000;
  const Model m = make_model(c);
  BatchState s = make_batch_state(m, 1);
  reset_env(m, s, 0, 5);
  std::vector<double> sum(c.targets.models.size()), sq(sum.size()), n(sum.size());
  BatchActions a = make_batch_actions(m, 1);
  for (int t = 0; t < 20; ++t) {
    for (int i = 0; i < c.targets.count; ++i) {
      const int tm = s.target_model[i];
      sum[tm] += s.target_rcs_dbsm[i];
      sq[tm] += s.target_rcs_dbsm[i] * s.target_rcs_dbsm[i];
      ++n[tm];
    }
    step(m, s, a);
  }
  for (size_t k = 0; k < sum.size(); ++k) {
    const double mean = sum[k] / n[k], std = std::sqrt(sq[k] / n[k] - mean * mean);
    EXPECT_NEAR(mean, c.targets.models[k].rcs_mean_dbsm, 0.15) << c.targets.models[k].name;
    EXPECT_NEAR(std, c.targets.models[k].rcs_std_db, 0.15) << c.targets.models[k].name;
    EXPECT_NEAR(n[k] / (20.0 * c.targets.count), c.targets.models[k].share, 0.03);
  }
}

TEST(World, ProfiledStepEqualsTheStep) {
  // The bench's timed step changes nothing but the profile.
  const Model model = paper_model();
  BatchState plain = make_batch_state(model, 2), timed = make_batch_state(model, 2);
  BatchActions a = make_batch_actions(model, 2);
  reset_all(model, plain, 5);
  reset_all(model, timed, 5);
  Rng rng(6);
  StepProfile profile;
  for (int t = 0; t < 30; ++t) {
    randomize_actions(model, a, rng);
    step(model, plain, a);
    for (int e = 0; e < 2; ++e) step_env_profiled(model, timed, a, e, profile);
  }
  EXPECT_EQ(plain.obs, timed.obs);
  EXPECT_EQ(plain.adapted, timed.adapted);
  EXPECT_EQ(plain.sinr_db, timed.sinr_db);
  for (int e = 0; e < 2; ++e) EXPECT_EQ(plain.metrics[e].reward, timed.metrics[e].reward);
  EXPECT_EQ(profile.env_steps, 60);
  EXPECT_GT(profile.sensing_s + profile.radio_s + profile.messages_s + profile.observations_s, 0.0);
}

TEST(World, StrongestReceivedMessagesKeepTheBestBySinr) {
  Config config = testing::paper_config();
  config.uav.count = 8;
  config.comm.max_received_messages = 3;
  const Model model = make_model(config);
  ASSERT_EQ(model.num_message_slots, 3);
  const int M = model.num_uavs, s = model.message_size, as = model.adapted_size;
  BatchState state = make_batch_state(model, 1);
  EXPECT_EQ(state.adapted.size(), static_cast<size_t>(M) * 3 * as);
  BatchActions a = make_batch_actions(model, 1);
  reset_all(model, state, 21);
  // Before any message: the first three senders, nothing received.
  for (int j = 0; j < M; ++j) {
    int expected_sender = j == 0 ? 1 : 0;
    for (int slot = 0; slot < 3; ++slot, ++expected_sender) {
      if (expected_sender == j) ++expected_sender;
      const float* e = &state.adapted[(j * 3 + slot) * as];
      EXPECT_EQ(e[adapted_sender_offset(s)], expected_sender);
      EXPECT_EQ(e[adapted_status_offset(s)], static_cast<float>(LinkStatus::kLost));
    }
  }
  Rng rng(22);
  int decoded_slots = 0, silent_senders_kept = 0;
  for (int t = 0; t < 40; ++t) {
    randomize_actions(model, a, rng);
    for (int m = 0; m < M; ++m) a.power[m] = (t + m) % 3 == 0 ? kSilentPower : a.power[m];
    step(model, state, a);
    for (int j = 0; j < M; ++j) {
      // The kept senders in rank order, each at least as strong as every sender left out.
      std::vector<int> kept;
      for (int slot = 0; slot < 3; ++slot) {
        const float* e = &state.adapted[(j * 3 + slot) * as];
        const int m = static_cast<int>(e[adapted_sender_offset(s)]);
        ASSERT_NE(m, j);
        const LinkStatus st = state.link_status[m * M + j];
        EXPECT_EQ(e[adapted_status_offset(s)], static_cast<float>(st));
        if (st == LinkStatus::kDecoded) {
          ++decoded_slots;
          for (int c = 0; c < s; ++c) EXPECT_EQ(e[c], a.message[m * s + c]);
        }
        silent_senders_kept += !state.transmits[m];
        if (!kept.empty()) {
          EXPECT_GE(state.sinr_db[kept.back() * M + j], state.sinr_db[m * M + j]);
        }
        kept.push_back(m);
      }
      for (int m = 0; m < M; ++m) {
        if (m == j || std::find(kept.begin(), kept.end(), m) != kept.end()) continue;
        EXPECT_LE(state.sinr_db[m * M + j], state.sinr_db[kept.back() * M + j]) << "sender " << m << " left out";
      }
    }
  }
  EXPECT_GT(decoded_slots, 100);
  // Silent senders (SINR -inf) come last: with 2-3 of 8 silent, 3 slots never need one.
  EXPECT_EQ(silent_senders_kept, 0);
}

TEST(World, MaxReceivedMessagesAtOrAboveTheSwarmKeepsTheFullLayout) {
  // n >= M - 1 is the paper's layout, bit for bit, with the same draws.
  Config config = testing::paper_config();
  const BatchState all = run_episode(make_model(config), 2, 8, 9);
  config.comm.max_received_messages = config.uav.count - 1;
  const BatchState same = run_episode(make_model(config), 2, 8, 9);
  EXPECT_EQ(all.adapted, same.adapted);
  EXPECT_EQ(all.obs, same.obs);
}

}  // namespace
}  // namespace isac::sim
