// MAPPO (services/train/mappo.hpp, global_state.hpp): each of its options pinned by a test
// (value normalisation that undoes itself, the Huber loss, a clip that bounds the ratio,
// orthogonal weights, chunks replayed from the rollout's LSTM states, the global state), its
// defaults and validation, and tiny runs that learn and resume exactly; the checkpoint stays a
// policy without the critic.
#include "services/train/mappo.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "agents/policy/checkpoint.hpp"
#include "agents/policy/network.hpp"
#include "agents/policy/policy_impl.hpp"
#include "services/train/global_state.hpp"
#include "services/train/rollout.hpp"
#include "services/train/trainer.hpp"
#include "tests/policy/policy_test_util.hpp"

namespace isac::train {
namespace {

namespace fs = std::filesystem;
using policy::testing::toy_document;

// The toy scenario with a MAPPO train section (MAPPO's defaults for every key not given).
nlohmann::json mappo_document() {
  nlohmann::json d = toy_document();
  d["train"] = {{"algorithm", "mappo"}, {"batch_episodes", 4}, {"episodes_per_epoch", 8}, {"reward_scale", 1.0}};
  return d;
}

std::string train_error(const nlohmann::json& d) {
  try {
    parse_train_config(sim::parse_config(d));
  } catch (const sim::ConfigError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(Mappo, AlgorithmMappoTakesThePapersDefaults) {
  const TrainConfig t = parse_train_config(sim::parse_config(mappo_document()));
  EXPECT_EQ(t.algorithm, Algorithm::kMappo);
  EXPECT_EQ(t.optimizer, Optimizer::kAdam);
  EXPECT_DOUBLE_EQ(t.learning_rate, 5e-4);
  EXPECT_DOUBLE_EQ(t.gae_lambda, 0.95);
  EXPECT_DOUBLE_EQ(t.ppo_clip, 0.2);
  EXPECT_EQ(t.ppo_epochs, 10);
  EXPECT_EQ(t.minibatches, 1);
  EXPECT_TRUE(t.value_norm);
  EXPECT_EQ(t.value_loss, ValueLoss::kHuber);
  EXPECT_DOUBLE_EQ(t.huber_delta, 10);
  EXPECT_DOUBLE_EQ(t.grad_clip_norm, 10);
  EXPECT_TRUE(t.orthogonal_init);
  EXPECT_EQ(t.data_chunk_length, 10);
  EXPECT_EQ(t.critic, CriticInput::kCentralised);
  // A key the section gives wins over MAPPO's default.
  nlohmann::json d = mappo_document();
  d["train"]["ppo_epochs"] = 5;
  d["train"]["value_loss"] = "mse";
  const TrainConfig given = parse_train_config(sim::parse_config(d));
  EXPECT_EQ(given.ppo_epochs, 5);
  EXPECT_EQ(given.value_loss, ValueLoss::kMse);
  // Its JSON reads back to the same config.
  d["train"] = train_config_json(given);
  EXPECT_EQ(train_config_json(parse_train_config(sim::parse_config(d))), train_config_json(given));
}

TEST(Mappo, OptionsAreValidatedAndOnlyMappoReadsItsOwn) {
  nlohmann::json d = toy_document();
  d["train"]["value_norm"] = true;
  EXPECT_EQ(train_error(d),
            "train.value_norm = true: applies to train.algorithm \"mappo\" only (this section's is \"a2c\")");
  d = mappo_document();
  d["train"]["data_chunk_length"] = -1;
  EXPECT_EQ(train_error(d), "train.data_chunk_length = -1: expected an integer in [0, 1e5]");
  d = mappo_document();
  d["train"]["critic"] = "global";
  EXPECT_EQ(train_error(d), "train.critic = \"global\": expected one of \"shared\", \"centralised\"");
  d = mappo_document();
  d["train"]["imitation"] = "lawnmower";
  EXPECT_EQ(train_error(d),
            "train.imitation = \"lawnmower\": expected \"none\" with train.algorithm \"mappo\" (MAPPO learns without "
            "a teacher)");
  d = mappo_document();
  d["train"]["optimizer"] = "sgd";
  EXPECT_EQ(train_error(d), "train.optimizer = \"sgd\": expected one of \"rmsprop\", \"adam\"");
}

TEST(Mappo, ValueNormalisationUndoesItselfAndTracksTheTargets) {
  ValueNormalizer norm(0.99);
  torch::manual_seed(3);
  for (int i = 0; i < 2000; ++i) norm.update(torch::randn({256}) * 2.0 + 5.0);
  EXPECT_NEAR(norm.mean(), 5.0, 0.05);
  EXPECT_NEAR(norm.stddev(), 2.0, 0.05);
  const torch::Tensor x = torch::linspace(-10, 10, 21);
  EXPECT_LT((norm.denormalize(norm.normalize(x)) - x).abs().max().item<double>(), 1e-5);
  EXPECT_NEAR(norm.normalize(torch::tensor({5.0f})).item<double>(), 0.0, 0.03);
  // Debiased from the first batch on: one batch of 7s gives a mean of 7, not 0.01 x 7.
  ValueNormalizer fresh(0.99999);
  fresh.update(torch::full({8}, 7.0));
  EXPECT_NEAR(fresh.mean(), 7.0, 1e-6);
  // Its state reads back.
  ValueNormalizer copy(0.99);
  copy.load_state(norm.state());
  EXPECT_DOUBLE_EQ(copy.mean(), norm.mean());
  EXPECT_DOUBLE_EQ(copy.stddev(), norm.stddev());
}

TEST(Mappo, HuberLossIsQuadraticInsideAndLinearOutside) {
  const torch::Tensor e = torch::tensor({-30.0f, -10.0f, -1.0f, 0.0f, 2.0f, 10.0f, 25.0f});
  const torch::Tensor l = huber_loss(e, 10);
  const std::vector<float> expected{250.0f, 50.0f, 0.5f, 0.0f, 2.0f, 50.0f, 200.0f};
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_FLOAT_EQ(l[i].item<float>(), expected[i]) << i;
}

TEST(Mappo, ClipBoundsTheRatio) {
  // Beyond 1 + eps with a positive advantage (and below 1 - eps with a negative one) the
  // surrogate is flat: no gradient pushes the ratio further.
  const torch::Tensor ratio = torch::tensor({0.5f, 0.9f, 1.1f, 1.5f, 0.5f, 1.5f}).requires_grad_(true);
  const torch::Tensor advantage = torch::tensor({1.0f, 1.0f, 1.0f, 1.0f, -1.0f, -1.0f});
  const torch::Tensor s = clipped_surrogate(ratio, advantage, 0.2);
  s.sum().backward();
  const std::vector<float> value{0.5f, 0.9f, 1.1f, 1.2f, -0.8f, -1.5f}, grad{1, 1, 1, 0, 0, -1};
  for (size_t i = 0; i < value.size(); ++i) {
    EXPECT_FLOAT_EQ(s[i].item<float>(), value[i]) << i;
    EXPECT_FLOAT_EQ(ratio.grad()[i].item<float>(), grad[i]) << i;
  }
}

TEST(Mappo, OrthogonalInitialWeights) {
  at::Generator g = policy::make_init_generator(9);
  for (const auto& [rows, cols] : {std::pair<int64_t, int64_t>{24, 96}, {96, 24}, {30, 30}}) {
    torch::Tensor w = torch::empty({rows, cols});
    policy::fill_orthogonal(w, 2.0, g);
    const torch::Tensor gram = rows <= cols ? w.mm(w.t()) : w.t().mm(w);
    const int64_t n = std::min(rows, cols);
    EXPECT_LT((gram - 4.0 * torch::eye(n)).abs().max().item<double>(), 1e-4) << rows << "x" << cols;
  }
  const sim::Config c = sim::parse_config(mappo_document());
  policy::Network net = policy::make_network(policy::parse_policy_config(c), 4);
  at::Generator g2 = policy::make_init_generator(4);
  net->init_weights_orthogonal(g2);
  for (const auto& item : net->named_parameters()) {
    if (item.key().find("bias") == std::string::npos) continue;
    EXPECT_EQ(item.value().abs().max().item<float>(), 0.0f) << item.key();
  }
  // The policy rows of the heads are 0.01 x orthonormal, the value row has norm 1.
  const torch::Tensor heads = net->named_parameters()["heads.weight"];
  const int64_t value_row = policy::value_column(net->config());
  EXPECT_NEAR(heads[value_row].norm().item<double>(), 1.0, 1e-4);
  EXPECT_NEAR(heads[0].norm().item<double>(), 0.01, 1e-5);
}

TEST(Mappo, GlobalStateListsOwnUavFirstAndTheCoverageGrid) {
  const sim::Config c = sim::parse_config(mappo_document());
  const sim::Model model = sim::make_model(c);
  sim::BatchState state = sim::make_batch_state(model, 2);
  sim::reset_env(model, state, 1, 77);
  const int grid = 3, M = model.num_uavs, q = model.num_targets;
  const size_t size = global_state_size(model, grid);
  ASSERT_EQ(size, static_cast<size_t>(3 * M + 2 * grid * grid + 2));
  for (int i = 0; i < q; ++i) state.covered[static_cast<size_t>(q) + i] = i % 3 == 0;  // a third of env 1 seen
  std::vector<float> rows(size * M);
  write_global_state(model, state, 1, 5, 20, grid, rows.data());
  for (int m = 0; m < M; ++m) {
    const float* row = &rows[size * m];
    EXPECT_FLOAT_EQ(row[0], static_cast<float>(state.uav_xyz[3 * (M + m)] / c.area.width_m)) << m;
    EXPECT_FLOAT_EQ(row[1], static_cast<float>(state.uav_xyz[3 * (M + m) + 1] / c.area.height_m)) << m;
    // The first other UAV: 0 for m > 0, else 1.
    EXPECT_FLOAT_EQ(row[3], static_cast<float>(state.uav_xyz[3 * (M + (m == 0 ? 1 : 0))] / c.area.width_m)) << m;
    double unseen = 0, all = 0;
    for (int k = 0; k < grid * grid; ++k) {
      unseen += row[3 * M + k];
      all += row[3 * M + grid * grid + k];
    }
    const int seen = (q + 2) / 3;
    EXPECT_NEAR(all, grid * grid, 1e-4);
    EXPECT_NEAR(unseen, static_cast<double>(q - seen) * grid * grid / q, 1e-4);
    EXPECT_FLOAT_EQ(row[size - 2], static_cast<float>(seen) / q);
    EXPECT_FLOAT_EQ(row[size - 1], 0.25f);
  }
}

// Plays one MAPPO rollout and replays it in chunks: the replayed policy must be the one that acted.
void expect_replay_reproduces_rollout(int chunk_length) {
  nlohmann::json d = mappo_document();
  d["train"]["data_chunk_length"] = chunk_length;
  const sim::Config c = sim::parse_config(d);
  const sim::Model model = sim::make_model(c);
  const TrainConfig tc = parse_train_config(c);
  at::Generator g = policy::make_init_generator(12);
  policy::Policy policy = policy::make_fresh_policy(c, g);
  policy.impl()->network->init_weights_orthogonal(g);
  Rollout rollout(c, model, tc, policy, 3, 0);
  rollout.play(0, 0, 5);
  const RolloutBuffers& buf = rollout.buffers();
  const ChunkLayout chunks = chunk_layout(tc, c.episode.max_steps);
  torch::Tensor flat;
  policy::Network net = policy.impl()->network;
  torch::NoGradGuard no_grad;
  const policy::NetOutput out = replay_chunks(net, buf, model, chunks, c.episode.max_steps,
                                              torch::arange(chunks.count * static_cast<int64_t>(rollout.rows())), flat);
  ASSERT_EQ(flat.numel(), static_cast<int64_t>(buf.move.size()));
  const torch::Tensor logp = torch::log_softmax(out.logits.narrow(1, 0, sim::kNumMoves), 1);
  double worst = 0;
  for (int64_t i = 0; i < flat.numel(); ++i) {
    const int64_t row = flat[i].item<int64_t>();
    worst = std::max(worst, std::abs(logp[i][buf.move[row]].item<double>() - buf.logp_move[row]));
  }
  EXPECT_LT(worst, 1e-4) << "chunk length " << chunk_length;
}

TEST(Mappo, ChunksReplayFromTheRolloutsLstmStates) {
  expect_replay_reproduces_rollout(0);  // whole episodes from zero states
  expect_replay_reproduces_rollout(5);  // 4 chunks of 5 steps
  expect_replay_reproduces_rollout(6);  // 3 of 6 and a last one of 2
  // Zero states at every chunk start would not reproduce it: the recorded states matter.
  nlohmann::json d = mappo_document();
  d["train"]["data_chunk_length"] = 5;
  const sim::Config c = sim::parse_config(d);
  const sim::Model model = sim::make_model(c);
  const TrainConfig tc = parse_train_config(c);
  at::Generator g = policy::make_init_generator(12);
  policy::Policy policy = policy::make_fresh_policy(c, g);
  Rollout rollout(c, model, tc, policy, 2, 0);
  rollout.play(0, 0, 5);
  EXPECT_GT(*std::max_element(rollout.buffers().chunk_obs_c.begin(), rollout.buffers().chunk_obs_c.end()), 0.0f);
}

TEST(Mappo, LearnsARewardedMoveWithEveryCriticAndMinibatches) {
  for (const std::string critic : {"centralised", "shared"}) {
    nlohmann::json d = mappo_document();
    d["train"]["critic"] = critic;
    d["train"]["credit"] = "agent";
    d["train"]["minibatches"] = 2;
    d["train"]["ppo_epochs"] = 4;
    d["train"]["learning_rate"] = 1e-3;
    Trainer t(sim::parse_config(d), 11);
    double count = 0, total = 0;
    t.set_reward_override([&](int, const sim::BatchState&, const sim::BatchActions& a, std::vector<float>& r) {
      for (size_t i = 0; i < r.size(); ++i) {
        r[i] = a.move[i] == 0 ? 1.0f : 0.0f;
        count += r[i];
        total += 1;
      }
    });
    std::vector<double> share;
    for (int u = 0; u < 25; ++u) {
      count = total = 0;
      t.run_update();
      share.push_back(count / total);
    }
    EXPECT_NEAR(share.front(), 1.0 / 8, 0.08) << critic;
    EXPECT_GT(share.back(), 0.5) << critic;
  }
}

TEST(Mappo, CentralisedCriticLearnsTheValue) {
  nlohmann::json d = mappo_document();
  d["train"]["ppo_epochs"] = 4;
  Trainer t(sim::parse_config(d), 7);
  double first = 0, last = 0;
  const int updates = 60;
  for (int u = 0; u < updates; ++u) {
    const EpochStats s = t.run_update();
    if (u < 3) first += s.value_loss / 3;
    if (u >= updates - 5) last += s.value_loss / 5;
  }
  EXPECT_LT(last, 0.5 * first) << "value loss " << first << " -> " << last;
}

TEST(Mappo, ResumedRunEqualsUninterruptedAndTheCheckpointIsAPolicy) {
  const std::string dir = testing::TempDir() + "/mappo_resume";
  fs::remove_all(dir);
  nlohmann::json d = mappo_document();
  d["train"]["minibatches"] = 3;
  d["train"]["ppo_epochs"] = 3;
  const sim::Config c = sim::parse_config(d);
  Trainer straight(c, 21);
  for (int e = 0; e < 3; ++e) straight.run_epoch();
  Trainer first(c, 21);
  const std::string path = dir + "/checkpoint.pt";
  first.run_epoch();
  first.save_checkpoint(path);
  first.run_epoch();
  first.save_checkpoint(path);
  EXPECT_TRUE(fs::exists(Mappo::state_path(path, 2)));
  EXPECT_FALSE(fs::exists(Mappo::state_path(path, 1))) << "the older critic state is removed";
  const std::unique_ptr<Trainer> resumed = Trainer::resume(path);
  EXPECT_EQ(resumed->epoch(), 2);
  resumed->run_epoch();
  EXPECT_EQ(resumed->flat_parameters(), straight.flat_parameters());
  // The checkpoint is the actor alone: it loads and acts as any policy.
  const policy::CheckpointReader reader(path);
  EXPECT_EQ(reader.meta().at("train").at("algorithm"), "mappo");
  const policy::Policy loaded = policy::Policy::load(path);
  const sim::Model model = sim::make_model(c);
  sim::BatchState state = sim::make_batch_state(model, 1);
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  sim::reset_env(model, state, 0, 3);
  policy::BatchActor actor(loaded, model, 1);
  actor.reset_env(0, 1, 0);
  actor.act(state, actions);
  for (int m = 0; m < model.num_uavs; ++m) EXPECT_LT(actions.move[m], sim::kNumMoves);
  // A missing critic state is an error naming it.
  fs::remove(Mappo::state_path(path, 2));
  try {
    Trainer::resume(path);
    ADD_FAILURE() << "resumed without the critic";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(Mappo::state_path(path, 2)), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(Mappo, TheShippedModelIsTheRecipesRunWithoutATeacherAndCoversMoreThanA2c) {
  // models/mappo.pt: `isac train --config config/mappo.json --seed 1` (run as 150 epochs, then
  // resumed to 300). On 40 episodes never used in training it covers more than the A2C model
  // (0.961 vs 0.902 over 500 in docs/results.md).
  const std::string models = std::string(ISAC_DOCS_DIR) + "/../models";
  nlohmann::json recipe;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/mappo.json") >> recipe;
  const policy::Policy mappo = policy::Policy::load(models + "/mappo.pt");
  EXPECT_EQ(mappo.trained_config()["train"], recipe["train"]);
  EXPECT_EQ(mappo.trained_config()["policy"], recipe["policy"]);
  EXPECT_EQ(parse_train_config(sim::parse_config(recipe)).imitation, Imitation::kNone);
  const policy::Policy a2c = policy::Policy::load(models + "/paper.pt");
  const sim::Model model = sim::make_model(sim::load_config(std::string(ISAC_CONFIG_DIR) + "/paper_tuned.json"));
  const auto coverage = [&](const policy::Policy& p) { return policy::testing::mean_coverage(model, p, 40, 2001); };
  const double a = coverage(mappo), b = coverage(a2c);
  EXPECT_GT(a, b + 0.02) << "mappo " << a << ", a2c " << b;
}

}  // namespace
}  // namespace isac::train
