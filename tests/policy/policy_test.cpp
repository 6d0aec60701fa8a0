// The Torch-free interface of the policy: config and head rule, comm modes, sampling, the
// actors' determinism and agreement, and whole episodes.
#include "agents/policy/policy.hpp"

#include <algorithm>
#include <cmath>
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

TEST(BatchActor, ArgmaxTakesTheMostProbableActionsAndKeepsTheDrawsInStep) {
  const double probs[4] = {0.1, 0.4, 0.4, 0.1};
  sim::Rng a(3), b(3);
  EXPECT_EQ(choose_action(probs, 4, a, ActionMode::kArgmax), 1);  // the lowest of a tie
  sample_categorical(probs, 4, b);
  EXPECT_EQ(a.uniform(), b.uniform());  // the draw was made
  EXPECT_EQ(parse_action_mode("argmax"), ActionMode::kArgmax);
  EXPECT_EQ(action_mode_name(ActionMode::kSampled), "sampled");
  EXPECT_THROW(parse_action_mode("greedy"), std::invalid_argument);
  const sim::Model model = sim::make_model(testing::toy_config());
  const Policy policy(model.config, 11);
  sim::BatchState state = sim::make_batch_state(model, 2);
  sim::BatchActions actions = sim::make_batch_actions(model, 2);
  BatchActor actor(policy, model, 2);
  actor.set_action_mode(ActionMode::kArgmax);
  sim::reset_env(model, state, 0, 1);
  sim::reset_env(model, state, 1, 2);
  actor.reset_env(0, 5, 0);
  actor.reset_env(1, 5, 1);
  for (int t = 0; t < 5; ++t) {
    actor.act(state, actions);
    for (int r = 0; r < 2 * model.num_uavs; ++r) {
      const double* pm = &actor.last_move_probs()[static_cast<size_t>(r) * sim::kNumMoves];
      ASSERT_EQ(actions.move[r], std::max_element(pm, pm + sim::kNumMoves) - pm);
      const double* pp = &actor.last_power_probs()[static_cast<size_t>(r) * model.num_powers];
      ASSERT_EQ(actions.power[r], std::max_element(pp, pp + model.num_powers) - pp);
    }
    sim::step(model, state, actions);
  }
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
  // without the previous-move, step-fraction and UAV-index inputs, which each actor keeps itself).
  nlohmann::json doc = testing::toy_document();
  doc["policy"]["previous_move"] = GetParam();
  doc["policy"]["step_fraction"] = GetParam();
  doc["policy"]["uav_index"] = GetParam();
  const sim::Model model = sim::make_model(sim::parse_config(doc));
  const Policy policy(model.config, 12);
  EXPECT_EQ(policy.config().input_size(), model.obs_size + (GetParam() ? 8 + 1 + model.num_uavs : 0));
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

INSTANTIATE_TEST_SUITE_P(ExtraInputs, UavActorTest, ::testing::Bool());

// Largest |a - b| over two probability vectors.
double max_abs_diff(const std::vector<double>& a, const double* b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

class UavGroupActorTest : public ::testing::TestWithParam<int> {};

TEST_P(UavGroupActorTest, OneForwardDecidesAsTheBatchedSwarmAndAsUavActors) {
  // What an agent serving all UAVs does: one group over the swarm, its rows made in another
  // order than the ids (the order observations arrive), acting for the ids in ascending order.
  // Parameter: comm.max_received_messages (0 = all M - 1 slots).
  nlohmann::json doc = testing::toy_document();
  doc["uav"]["count"] = 6;
  doc["policy"]["previous_move"] = true;
  if (GetParam() > 0) doc["comm"]["max_received_messages"] = GetParam();
  const sim::Model model = sim::make_model(sim::parse_config(doc));
  const Policy policy(model.config, 21);
  const int M = model.num_uavs, seed = 5, episode = 2;
  sim::BatchState state = sim::make_batch_state(model, 1);
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  BatchActor swarm(policy, model, 1);
  UavGroupActor group(policy, M, PowerMode::kLearned, model.num_message_slots);
  std::vector<std::unique_ptr<UavActor>> single;
  for (int m : {3, 0, 5, 1, 4, 2}) group.reset(seed, episode, m);
  EXPECT_EQ(group.uavs(), (std::vector<int>{3, 0, 5, 1, 4, 2}));
  for (int m = 0; m < M; ++m) {
    single.push_back(std::make_unique<UavActor>(policy, M, PowerMode::kLearned, model.num_message_slots));
    single.back()->reset(seed, episode, m);
  }
  sim::reset_env(model, state, 0, sim::episode_world_seed(seed, episode));
  swarm.reset_env(0, seed, episode);
  std::vector<int> ids(M);
  std::iota(ids.begin(), ids.end(), 0);
  const size_t per_rx = static_cast<size_t>(model.num_message_slots) * model.adapted_size;
  std::vector<UavDecision> d;
  double to_swarm = 0, to_single = 0;
  int same = 0, total = 0;
  while (!state.done[0]) {
    group.act(ids, state.obs.data(), state.adapted.data(), d);
    swarm.act(state, actions);
    ASSERT_EQ(d.size(), static_cast<size_t>(M));
    for (int m = 0; m < M; ++m) {
      const UavDecision one = single[m]->act(&state.obs[m * model.obs_size], &state.adapted[m * per_rx]);
      to_swarm = std::max(to_swarm, max_abs_diff(d[m].move_probs, &swarm.last_move_probs()[sim::kNumMoves * m]));
      to_single = std::max(to_single, max_abs_diff(d[m].move_probs, one.move_probs.data()));
      same += d[m].move == actions.move[m] && d[m].power == actions.power[m] && d[m].move == one.move &&
              d[m].power == one.power;
      for (int i = 0; i < model.message_size; ++i) {
        EXPECT_NEAR(d[m].message[i], actions.message[m * model.message_size + i], 1e-5);
      }
      ++total;
    }
    sim::step(model, state, actions);
  }
  EXPECT_EQ(same, total);
  EXPECT_EQ(total, M * 20);
  // Not bit for bit: a row's last float bits depend on where the matrix kernels place it
  // (measured: move probabilities within 3e-11 of the swarm's, the same draws).
  EXPECT_LT(to_swarm, 1e-9);
  EXPECT_LT(to_single, 1e-5);
}

INSTANTIATE_TEST_SUITE_P(MessageSlots, UavGroupActorTest, ::testing::Values(0, 2));

TEST(UavGroupActor, AUavLeftOutOfAStepKeepsItsState) {
  // Group {0, 1, 2} acting for {0, 2} then {1} then all must decide as groups {0, 2} and {1}
  // that only ever see their own UAVs.
  const sim::Model model = sim::make_model(testing::toy_config());
  const Policy policy(model.config, 23);
  const int seed = 3, episode = 1;
  UavGroupActor all(policy, 3), pair(policy, 3), one(policy, 3);
  for (int m : {0, 1, 2}) all.reset(seed, episode, m);
  for (int m : {0, 2}) pair.reset(seed, episode, m);
  one.reset(seed, episode, 1);
  sim::BatchState state = sim::make_batch_state(model, 1);
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  sim::reset_env(model, state, 0, sim::episode_world_seed(seed, episode));
  const size_t per_rx = static_cast<size_t>(model.num_message_slots) * model.adapted_size;
  auto inputs = [&](const std::vector<int>& uavs, std::vector<float>& obs, std::vector<float>& adapted) {
    obs.clear();
    adapted.clear();
    for (int m : uavs) {
      obs.insert(obs.end(), &state.obs[m * model.obs_size], &state.obs[(m + 1) * model.obs_size]);
      adapted.insert(adapted.end(), &state.adapted[m * per_rx], &state.adapted[(m + 1) * per_rx]);
    }
  };
  std::vector<float> obs, adapted;
  std::vector<UavDecision> a, b;
  const std::vector<std::vector<int>> steps = {{0, 2}, {1}, {0, 1, 2}, {2, 0}, {0, 1, 2}};
  for (const auto& uavs : steps) {
    inputs(uavs, obs, adapted);
    all.act(uavs, obs.data(), adapted.data(), a);
    const bool of_pair = uavs.size() != 1;
    std::vector<int> others;
    for (int m : uavs) {
      if (m != 1) others.push_back(m);
    }
    std::vector<UavDecision> from_pair, from_one;
    if (!others.empty()) {
      inputs(others, obs, adapted);
      pair.act(others, obs.data(), adapted.data(), from_pair);
    }
    if (!of_pair || uavs.size() == 3) {
      inputs({1}, obs, adapted);
      one.act(std::vector<int>{1}, obs.data(), adapted.data(), from_one);
    }
    size_t k = 0;
    for (size_t i = 0; i < uavs.size(); ++i) {
      const UavDecision& want = uavs[i] == 1 ? from_one[0] : from_pair[k++];
      EXPECT_EQ(a[i].move, want.move) << "UAV " << uavs[i];
      EXPECT_EQ(a[i].power, want.power) << "UAV " << uavs[i];
      EXPECT_LT(max_abs_diff(a[i].move_probs, want.move_probs.data()), 1e-5) << "UAV " << uavs[i];
      actions.move[uavs[i]] = a[i].move;
      actions.power[uavs[i]] = a[i].power;
    }
    sim::step(model, state, actions);
  }
  EXPECT_THROW(all.act(std::vector<int>{7}, obs.data(), adapted.data(), a), std::logic_error);
}

TEST(PolicyConfig, PreviousMoveInput) {
  nlohmann::json doc = testing::toy_document();
  EXPECT_FALSE(parse_policy_config(sim::parse_config(doc)).previous_move);
  doc["policy"]["previous_move"] = 1;
  EXPECT_THROW(parse_policy_config(sim::parse_config(doc)), sim::ConfigError);
  doc["policy"]["previous_move"] = true;
  const PolicyConfig c = parse_policy_config(sim::parse_config(doc));
  ASSERT_TRUE(c.previous_move);
  std::vector<float> obs(c.obs_size, 0.5f), row(c.input_size(), -1.0f);
  write_input_row(c, obs.data(), InputContext{3, 0, 0}, row.data());
  for (int i = 0; i < c.obs_size; ++i) EXPECT_EQ(row[i], 0.5f);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(row[c.obs_size + i], i == 3 ? 1.0f : 0.0f);
  write_input_row(c, obs.data(), InputContext{}, row.data());
  for (int i = 0; i < 8; ++i) EXPECT_EQ(row[c.obs_size + i], 0.0f);
  EXPECT_EQ(policy_config_json(c).at("previous_move"), true);
}

TEST(PolicyConfig, StepFractionAndUavIndexInputs) {
  nlohmann::json doc = testing::toy_document();
  const PolicyConfig plain = parse_policy_config(sim::parse_config(doc));
  EXPECT_EQ(plain.step_fraction_steps, 0);
  EXPECT_FALSE(plain.uav_index);
  EXPECT_FALSE(policy_config_json(plain).contains("step_fraction_steps"));  // old checkpoints' meta
  for (const char* key : {"step_fraction", "uav_index"}) {
    nlohmann::json bad = doc;
    bad["policy"][key] = "yes";
    try {
      parse_policy_config(sim::parse_config(bad));
      ADD_FAILURE() << key << " accepted a string";
    } catch (const sim::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("policy.") + key + ": expected true or false"),
                std::string::npos)
          << e.what();
    }
  }
  doc["policy"]["step_fraction"] = true;
  doc["policy"]["uav_index"] = true;
  const sim::Config config = sim::parse_config(doc);
  const PolicyConfig c = parse_policy_config(config);
  const int M = config.uav.count, T = config.episode.max_steps;
  ASSERT_EQ(c.step_fraction_steps, T);
  ASSERT_EQ(c.input_size(), c.obs_size + 1 + M);
  std::vector<float> obs(c.obs_size, 0.5f), row(c.input_size(), -1.0f);
  write_input_row(c, obs.data(), InputContext{-1, T / 2, M - 1}, row.data());
  for (int i = 0; i < c.obs_size; ++i) EXPECT_EQ(row[i], 0.5f);
  EXPECT_FLOAT_EQ(row[c.obs_size], static_cast<float>(T / 2) / T);
  for (int m = 0; m < M; ++m) EXPECT_EQ(row[c.obs_size + 1 + m], m == M - 1 ? 1.0f : 0.0f);
  write_input_row(c, obs.data(), InputContext{-1, 10 * T, 0}, row.data());
  EXPECT_EQ(row[c.obs_size], 1.0f);  // clamped past the end
  EXPECT_EQ(policy_config_json(c).at("step_fraction_steps"), T);
  EXPECT_EQ(policy_config_json(c).at("uav_index"), true);
  // A policy with the UAV index drives its own swarm size only.
  const Policy policy(config, 3);
  nlohmann::json other = doc;
  other["uav"]["count"] = M + 1;
  EXPECT_THROW(policy.check_compatible(sim::make_model(sim::parse_config(other))), std::invalid_argument);
  EXPECT_NO_THROW(policy.check_compatible(sim::make_model(config)));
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
