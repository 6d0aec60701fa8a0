// The Torch-free interface of the policy: config and head rule, comm modes, sampling, the
// actors' determinism and agreement, and whole episodes.
#include "agents/policy/policy.hpp"

#include <numeric>

#include <gtest/gtest.h>

#include "services/sim/json_reader.hpp"
#include "tests/policy/policy_test_util.hpp"

namespace isac::policy {
namespace {

TEST(PolicyConfig, DefaultHeadsAreTheLargestDivisorUpToMPlusOne) {
  EXPECT_EQ(default_num_heads(24, 5), 6);  // the paper: M + 1 = 6 heads
  EXPECT_EQ(default_num_heads(24, 4), 4);  // 5 does not divide 24
  EXPECT_EQ(default_num_heads(24, 6), 6);
  EXPECT_EQ(default_num_heads(24, 2), 3);
  EXPECT_EQ(default_num_heads(7, 5), 1);
  EXPECT_EQ(default_num_heads(24, 100), 24);
}

TEST(PolicyConfig, ValidatesTheSection) {
  nlohmann::json d = testing::paper_document();
  EXPECT_EQ(parse_policy_config(sim::parse_config(d)).num_heads, 6);
  d["policy"] = {{"heads", 4}, {"decoder_hidden", 32}};
  const PolicyConfig p = parse_policy_config(sim::parse_config(d));
  EXPECT_EQ(p.num_heads, 4);
  EXPECT_EQ(p.decoder_hidden, 32);
  EXPECT_EQ(p.obs_size, 62);
  d["policy"] = {{"heads", 5}};
  EXPECT_THROW(parse_policy_config(sim::parse_config(d)), sim::ConfigError);
  d["policy"] = {{"hedas", 4}};
  EXPECT_THROW(parse_policy_config(sim::parse_config(d)), sim::ConfigError);
}

TEST(CommMode, NoneZeroesAndPerfectDecodes) {
  const int slots = 2, s = 2;
  // Receiver 1's slots as the world writes them: senders 0 and 2, each naming its sender.
  std::vector<float> adapted(slots * sim::adapted_size_of(s), 7.0f);
  adapted[sim::adapted_sender_offset(s)] = 0;
  adapted[sim::adapted_size_of(s) + sim::adapted_sender_offset(s)] = 2;
  const std::vector<float> prev = {1, 2, 3, 4, 5, 6};  // uav 0: 1 2, uav 1: 3 4, uav 2: 5 6
  apply_comm_mode(CommMode::kNone, slots, s, prev.data(), adapted.data());
  EXPECT_EQ(adapted, (std::vector<float>{0, 0, -1, 0, 0, 0, -1, 2}));
  apply_comm_mode(CommMode::kPerfect, slots, s, prev.data(), adapted.data());
  EXPECT_EQ(adapted, (std::vector<float>{1, 2, 1, 0, 5, 6, 1, 2}));
  // Slots in rank order (max_received_messages): the sender field, not the slot, decides.
  std::vector<float> ranked{9, 9, 0, 2, 9, 9, 0, 0};
  apply_comm_mode(CommMode::kPerfect, slots, s, prev.data(), ranked.data());
  EXPECT_EQ(ranked, (std::vector<float>{5, 6, 1, 2, 1, 2, 1, 0}));
  std::vector<float> untouched(adapted);
  apply_comm_mode(CommMode::kPerfect, slots, s, nullptr, adapted.data());
  EXPECT_EQ(adapted, untouched);
  EXPECT_EQ(parse_comm_mode("none"), CommMode::kNone);
  EXPECT_THROW(parse_comm_mode("radio"), std::invalid_argument);
  EXPECT_EQ(parse_power_mode("max"), PowerMode::kMax);
}

TEST(Sampling, SoftmaxAndCategorical) {
  const float logits[3] = {0.0f, std::log(2.0f), std::log(7.0f)};
  double p[3];
  softmax(logits, 3, p);
  EXPECT_NEAR(p[0], 0.1, 1e-6);
  EXPECT_NEAR(p[2], 0.7, 1e-6);
  sim::Rng rng(1);
  int counts[3] = {0, 0, 0};
  for (int i = 0; i < 20000; ++i) ++counts[sample_categorical(p, 3, rng)];
  EXPECT_NEAR(counts[2] / 20000.0, 0.7, 0.02);
  EXPECT_NEAR(counts[0] / 20000.0, 0.1, 0.01);
}

// Plays one episode in `envs` environments with a BatchActor, returning all actions.
std::vector<int> play(const sim::Model& model, const Policy& policy, int envs, uint64_t seed,
                      CommMode comm = CommMode::kChannel, PowerMode power = PowerMode::kLearned) {
  sim::BatchState state = sim::make_batch_state(model, envs);
  sim::BatchActions actions = sim::make_batch_actions(model, envs);
  BatchActor actor(policy, model, envs, comm, power);
  for (int e = 0; e < envs; ++e) {
    sim::reset_env(model, state, e, sim::episode_world_seed(seed, e));
    actor.reset_env(e, seed, e);
  }
  std::vector<int> out;
  while (!state.done[0]) {
    actor.act(state, actions);
    for (size_t r = 0; r < actions.move.size(); ++r) {
      const double pm =
          std::accumulate(actor.last_move_probs().begin() + 8 * r, actor.last_move_probs().begin() + 8 * (r + 1), 0.0);
      EXPECT_NEAR(pm, 1.0, 1e-9);
      out.push_back(actions.move[r]);
      out.push_back(actions.power[r]);
    }
    sim::step(model, state, actions);
  }
  return out;
}

TEST(BatchActor, SameSeedSameActionsOtherSeedOthers) {
  const sim::Model model = sim::make_model(testing::toy_config());
  const Policy policy(model.config, 11);
  const auto a = play(model, policy, 3, 5), b = play(model, policy, 3, 5), c = play(model, policy, 3, 6);
  EXPECT_EQ(a.size(), 20u * 3 * 3 * 2);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(BatchActor, MaxPowerAlwaysPicksTheHighestLevel) {
  const sim::Model model = sim::make_model(testing::toy_config());
  const Policy policy(model.config, 11);
  const auto a = play(model, policy, 2, 5, CommMode::kNone, PowerMode::kMax);
  for (size_t i = 1; i < a.size(); i += 2) ASSERT_EQ(a[i], model.num_powers - 1);
}

class UavActorTest : public ::testing::TestWithParam<bool> {};

TEST_P(UavActorTest, ReproducesTheBatchedSwarm) {
  // What an agent process does: one UavActor per UAV, fed that UAV's inputs (with and
  // without the previous-move input, which each actor keeps itself).
  nlohmann::json doc = testing::toy_document();
  doc["policy"]["previous_move"] = GetParam();
  const sim::Model model = sim::make_model(sim::parse_config(doc));
  const Policy policy(model.config, 12);
  EXPECT_EQ(policy.config().input_size(), model.obs_size + (GetParam() ? 8 : 0));
  const int M = model.num_uavs, seed = 9, episode = 4;
  sim::BatchState state = sim::make_batch_state(model, 1);
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  BatchActor swarm(policy, model, 1);
  std::vector<std::unique_ptr<UavActor>> uavs;
  for (int m = 0; m < M; ++m) {
    uavs.push_back(std::make_unique<UavActor>(policy, M));
    uavs.back()->reset(seed, episode, m);
  }
  sim::reset_env(model, state, 0, sim::episode_world_seed(seed, episode));
  swarm.reset_env(0, seed, episode);
  const size_t per_rx = static_cast<size_t>(M - 1) * model.adapted_size;
  int same = 0, total = 0;
  while (!state.done[0]) {
    std::vector<UavDecision> d;
    for (int m = 0; m < M; ++m) {
      d.push_back(uavs[m]->act(&state.obs[m * model.obs_size], &state.adapted[m * per_rx]));
    }
    swarm.act(state, actions);
    for (int m = 0; m < M; ++m) {
      for (int i = 0; i < sim::kNumMoves; ++i) {
        EXPECT_NEAR(d[m].move_probs[i], swarm.last_move_probs()[sim::kNumMoves * m + i], 1e-5);
      }
      same += d[m].move == actions.move[m] && d[m].power == actions.power[m];
      ++total;
    }
    sim::step(model, state, actions);
  }
  EXPECT_EQ(same, total);
}

INSTANTIATE_TEST_SUITE_P(PreviousMove, UavActorTest, ::testing::Bool());

TEST(PolicyConfig, PreviousMoveInput) {
  nlohmann::json doc = testing::toy_document();
  EXPECT_FALSE(parse_policy_config(sim::parse_config(doc)).previous_move);
  doc["policy"]["previous_move"] = 1;
  EXPECT_THROW(parse_policy_config(sim::parse_config(doc)), sim::ConfigError);
  doc["policy"]["previous_move"] = true;
  const PolicyConfig c = parse_policy_config(sim::parse_config(doc));
  ASSERT_TRUE(c.previous_move);
  std::vector<float> obs(c.obs_size, 0.5f), row(c.input_size(), -1.0f);
  write_input_row(c, obs.data(), 3, row.data());
  for (int i = 0; i < c.obs_size; ++i) EXPECT_EQ(row[i], 0.5f);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(row[c.obs_size + i], i == 3 ? 1.0f : 0.0f);
  write_input_row(c, obs.data(), -1, row.data());
  for (int i = 0; i < 8; ++i) EXPECT_EQ(row[c.obs_size + i], 0.0f);
  EXPECT_EQ(policy_config_json(c).at("previous_move"), true);
}

TEST(RunPolicyEpisodes, IsDeterministicAndIndependentOfTheBatchWidth) {
  const sim::Model model = sim::make_model(testing::toy_config());
  const Policy policy(model.config, 13);
  const auto a = run_policy_episodes(model, policy, CommMode::kChannel, PowerMode::kLearned, 5, 3, 16);
  const auto b = run_policy_episodes(model, policy, CommMode::kChannel, PowerMode::kLearned, 5, 3, 2);
  ASSERT_EQ(a.size(), 5u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].steps, 20);
    EXPECT_GE(a[i].coverage, 0.0);
    EXPECT_LE(a[i].coverage, 1.0);
    // Same episode seeds; only the batching differs (float rounding may, rarely, flip a draw).
    EXPECT_NEAR(a[i].coverage, b[i].coverage, 1e-12) << i;
  }
  EXPECT_EQ(sim::summarize_episodes("marl", a)["episodes"].get<int>(), 5);
}

TEST(Policy, RejectsAScenarioOfOtherSizes) {
  const sim::Model toy = sim::make_model(testing::toy_config());
  const Policy policy(sim::parse_config(testing::paper_document()), 1);
  EXPECT_THROW(policy.check_compatible(toy), std::invalid_argument);
  EXPECT_GT(policy.num_parameters(), 1000);
}

}  // namespace
}  // namespace isac::policy
