// The trainer in-process: its config, determinism for a seed (threads included), resume equal
// to an uninterrupted run, and tiny runs that learn (value, policy gradient, credit, shaping,
// imitation, behaviour cloning, PPO). The `isac train` / `isac eval` processes are in
// isac_train_process_test.cpp.
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "agents/scripted/swarm_runner.hpp"
#include "services/sim/json_reader.hpp"
#include "services/train/trainer.hpp"
#include "tests/policy/policy_test_util.hpp"

namespace isac::train {
namespace {

namespace fs = std::filesystem;
using policy::testing::toy_document;

TEST(TrainConfig, DefaultsAreThePapers) {
  const TrainConfig t = parse_train_config(sim::parse_config(policy::testing::paper_document()));
  EXPECT_EQ(t.optimizer, Optimizer::kRmsprop);
  EXPECT_DOUBLE_EQ(t.learning_rate, 1e-4);
  EXPECT_DOUBLE_EQ(t.value_coef, 0.014);
  EXPECT_EQ(t.batch_episodes, 5);
  EXPECT_EQ(t.epochs, 100);
  EXPECT_DOUBLE_EQ(t.entropy_coef, 0.0);
}

TEST(TrainConfig, RejectsUnknownKeysAndRaggedEpochs) {
  nlohmann::json d = toy_document();
  d["train"]["learnig_rate"] = 0.1;
  EXPECT_THROW(parse_train_config(sim::parse_config(d)), sim::ConfigError);
  d = toy_document();
  d["train"]["episodes_per_epoch"] = 7;  // not a multiple of 4
  EXPECT_THROW(parse_train_config(sim::parse_config(d)), sim::ConfigError);
  d = toy_document();
  d["train"]["optimizer"] = "sgd";
  EXPECT_THROW(parse_train_config(sim::parse_config(d)), sim::ConfigError);
}

TEST(Trainer, ConcurrentConstructionGivesTheSequentialWeights) {
  // Trainers built while another thread builds trainers too (the two trainers of `isac
  // figures`) start from the weights their seeds give when built one after the other.
  nlohmann::json d = policy::testing::paper_document();
  d["train"]["batch_episodes"] = 1;
  d["train"]["episodes_per_epoch"] = 1;
  d["policy"]["decoder_hidden"] = 1024;  // long enough draws that the constructions overlap
  const sim::Config c = sim::parse_config(d);
  constexpr int kTrainers = 100;
  std::vector<std::vector<float>> sequential(kTrainers);
  for (int i = 0; i < kTrainers; ++i) sequential[i] = Trainer(c, 100 + i).flat_parameters();
  // The other thread builds trainers of the same seeds, from the last one down, until the
  // main thread has built all of them.
  std::atomic<bool> finished{false};
  std::atomic<int> other_built{0}, other_differing{0};
  std::thread other([&] {
    for (int i = kTrainers - 1; !finished.load(); i = i > 0 ? i - 1 : kTrainers - 1) {
      other_differing += Trainer(c, 100 + i).flat_parameters() != sequential[i];
      ++other_built;
    }
  });
  int differing = 0;
  for (int i = 0; i < kTrainers; ++i) differing += Trainer(c, 100 + i).flat_parameters() != sequential[i];
  finished = true;
  other.join();
  EXPECT_EQ(differing, 0) << "of " << kTrainers << " trainers built while the other thread built "
                          << other_built.load();
  EXPECT_EQ(other_differing.load(), 0) << "of " << other_built.load() << " built by the other thread";
}

TEST(Trainer, SameSeedSameRunOtherSeedOther) {
  const sim::Config c = policy::testing::toy_config();
  Trainer a(c, 3), b(c, 3), other(c, 4);
  const EpochStats sa = a.run_update(), sb = b.run_update();
  other.run_update();
  EXPECT_EQ(sa.total_loss, sb.total_loss);
  EXPECT_EQ(sa.coverage, sb.coverage);
  EXPECT_EQ(a.flat_parameters(), b.flat_parameters());
  EXPECT_NE(a.flat_parameters(), other.flat_parameters());
  EXPECT_EQ(a.episodes_done(), 4u);
  EXPECT_EQ(sa.env_steps, 4 * 20);
}

TEST(Trainer, RolloutThreadsAreDeterministic) {
  // Every reward path on (agent credit over new targets, novelty, comm bonus, the comm
  // curriculum switching mid-run), the batch split into 2 or 3 parts (3 of 4 envs: uneven):
  // the same seed and thread count give bit-identical runs. (Another part size may change
  // the last bits: Eigen's kernels depend on the row count.)
  nlohmann::json d = toy_document();
  d["reward"]["mode"] = "new_targets";
  d["train"]["batch_episodes"] = 4;
  d["train"]["episodes_per_epoch"] = 4;
  d["train"]["credit"] = "agent";
  d["train"]["novelty_bonus"] = 0.5;
  d["train"]["comm_bonus"] = 0.1;
  d["train"]["comm_perfect_epochs"] = 1;
  for (int threads : {2, 3}) {
    d["train"]["rollout_threads"] = threads;
    std::vector<std::vector<float>> params;
    std::vector<double> coverage;
    for (int run = 0; run < 2; ++run) {
      Trainer t(sim::parse_config(d), 5);
      double c = 0;
      for (int u = 0; u < 3; ++u) c += t.run_epoch().coverage;
      params.push_back(t.flat_parameters());
      coverage.push_back(c);
    }
    EXPECT_EQ(params[0], params[1]) << threads << " threads";
    EXPECT_EQ(coverage[0], coverage[1]) << threads << " threads";
    EXPECT_GT(coverage[0], 0) << threads << " threads";
  }
  // The reward hook sees the whole batch each step, with any number of rollout threads (the
  // rollout is then one part, so the run equals the one-thread run).
  std::vector<std::vector<float>> hooked;
  for (int threads : {1, 2}) {
    d["train"]["rollout_threads"] = threads;
    Trainer t(sim::parse_config(d), 5);
    t.set_reward_override([](int step, const sim::BatchState& s, const sim::BatchActions& a, std::vector<float>& r) {
      ASSERT_EQ(r.size(), a.move.size());
      for (int e = 0; e < s.num_envs; ++e) ASSERT_EQ(s.step[e], step + 1) << "env " << e;
      for (size_t row = 0; row < r.size(); ++row) r[row] = a.move[row] == 0 ? 1.0f : 0.0f;
    });
    t.run_epoch();
    hooked.push_back(t.flat_parameters());
  }
  EXPECT_EQ(hooked[0], hooked[1]);
  d["train"]["rollout_threads"] = 0;
  EXPECT_THROW(parse_train_config(sim::parse_config(d)), sim::ConfigError);
}

TEST(TrainConfig, CommChoosesWhatTheActingPolicyHears) {
  nlohmann::json d = toy_document();
  EXPECT_EQ(parse_train_config(sim::parse_config(d)).comm, policy::CommMode::kChannel);
  d["train"]["comm"] = "radio";
  try {
    parse_train_config(sim::parse_config(d));
    ADD_FAILURE() << "train.comm = radio accepted";
  } catch (const sim::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("train.comm"), std::string::npos) << e.what();
  }
  // Same seed, other messages heard: other actions, so other parameters after one update;
  // "channel" is the default.
  std::vector<std::vector<float>> params;
  for (const char* comm : {"channel", "perfect", "none"}) {
    d["train"]["comm"] = comm;
    Trainer t(sim::parse_config(d), 3);
    t.run_update();
    params.push_back(t.flat_parameters());
  }
  Trainer plain(policy::testing::toy_config(), 3);
  plain.run_update();
  EXPECT_EQ(plain.flat_parameters(), params[0]);
  EXPECT_NE(params[0], params[1]);
  EXPECT_NE(params[0], params[2]);
  EXPECT_NE(params[1], params[2]);
  // The curriculum: perfect messages during its epochs, then `comm`.
  d["train"]["comm"] = "channel";
  d["train"]["comm_perfect_epochs"] = 1;
  Trainer curriculum(sim::parse_config(d), 3);
  curriculum.run_update();
  EXPECT_EQ(curriculum.flat_parameters(), params[1]);
  d["train"]["comm_perfect_epochs"] = -1;
  EXPECT_THROW(parse_train_config(sim::parse_config(d)), sim::ConfigError);
}

TEST(Trainer, ResumedRunEqualsUninterruptedRun) {
  const sim::Config c = policy::testing::toy_config();
  const std::string dir = ::testing::TempDir() + "/isac_resume_eq";
  fs::remove_all(dir);
  Trainer straight(c, 5);
  for (int e = 0; e < 3; ++e) straight.run_epoch();
  {
    Trainer first(c, 5);
    first.run_epoch();
    first.run_epoch();
    first.save_checkpoint(dir + "/checkpoint.pt");
  }
  auto resumed = Trainer::resume(dir + "/checkpoint.pt");
  EXPECT_EQ(resumed->epoch(), 2);
  EXPECT_EQ(resumed->episodes_done(), 16u);
  const EpochStats s = resumed->run_epoch();
  EXPECT_EQ(s.epoch, 3);
  EXPECT_EQ(resumed->flat_parameters(), straight.flat_parameters());
  fs::remove_all(dir);
}

TEST(Trainer, TinyRunLearnsTheValue) {
  // The critic fits the returns: the value loss falls well below its start.
  nlohmann::json d = toy_document();
  d["train"]["learning_rate"] = 3e-3;
  d["train"]["reward_scale"] = 0.002;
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

// Share of the rollout's moves that were move 0, per update, under a reward of 1 for move 0.
std::vector<double> move0_share_when_rewarded(nlohmann::json d, int updates, const std::string& credit) {
  d["train"]["credit"] = credit;
  d["train"]["reward_scale"] = 1.0;
  Trainer t(sim::parse_config(d), 11);
  double count = 0, total = 0;
  t.set_reward_override([&](int, const sim::BatchState&, const sim::BatchActions& a, std::vector<float>& r) {
    const size_t M = static_cast<size_t>(t.config().uav.count);
    for (size_t row = 0; row < r.size(); row += M) {
      float team = 0;
      for (size_t m = 0; m < M; ++m) team += a.move[row + m] == 0 ? 1.0f : 0.0f;
      for (size_t m = 0; m < M; ++m) r[row + m] = credit == "agent" ? (a.move[row + m] == 0 ? 1.0f : 0.0f) : team;
      count += team;
      total += static_cast<double>(M);
    }
  });
  std::vector<double> share;
  for (int u = 0; u < updates; ++u) {
    count = total = 0;
    t.run_update();
    share.push_back(count / total);
  }
  return share;
}

TEST(Trainer, PolicyGradientLearnsARewardedMove) {
  // The gradient of log pi reaches the move head: rewarding move 0 alone makes it the
  // preferred move within a few dozen updates, with the team reward and with agent credit.
  for (const std::string credit : {"team", "agent"}) {
    nlohmann::json d = toy_document();
    d["train"]["learning_rate"] = 1e-3;
    const std::vector<double> share = move0_share_when_rewarded(d, 40, credit);
    EXPECT_NEAR(share.front(), 1.0 / 8, 0.08) << credit;
    EXPECT_GT(share.back(), 0.5) << credit;
  }
}

TEST(Trainer, PolicyGradientLearnsToRepeatThePreviousMove) {
  // With policy.previous_move the update must see the same previous-move input as the actor:
  // rewarding "same move as last step" is then learned quickly.
  nlohmann::json d = toy_document();
  d["policy"]["previous_move"] = true;
  d["train"]["learning_rate"] = 3e-3;
  d["train"]["credit"] = "agent";
  d["train"]["reward_scale"] = 1.0;
  d["train"]["normalize_advantage"] = true;
  Trainer t(sim::parse_config(d), 11);
  std::vector<int> previous;
  double same = 0, total = 0;
  t.set_reward_override([&](int step, const sim::BatchState&, const sim::BatchActions& a, std::vector<float>& r) {
    if (step == 0) previous.assign(r.size(), -1);
    for (size_t i = 0; i < r.size(); ++i) {
      r[i] = a.move[i] == previous[i] ? 1.0f : 0.0f;
      if (step > 0) {
        same += r[i];
        total += 1;
      }
      previous[i] = a.move[i];
    }
  });
  double first = 0, last = 0;
  for (int u = 0; u < 60; ++u) {
    same = total = 0;
    t.run_update();
    if (u == 0) first = same / total;
    last = same / total;
  }
  EXPECT_NEAR(first, 1.0 / 8, 0.08);
  EXPECT_GT(last, 0.6) << "repeat share " << first << " -> " << last;
}

TEST(Trainer, CommBonusStartsAtItsEpoch) {
  // comm_bonus_start_epoch 1: the first epoch is the run without the bonus, the second not.
  nlohmann::json d = toy_document();
  d["train"]["comm_bonus"] = 0.5;
  d["train"]["comm_bonus_power_only"] = true;
  d["train"]["comm_bonus_start_epoch"] = 1;
  nlohmann::json off = d;
  off["train"]["comm_bonus"] = 0;
  Trainer late(sim::parse_config(d), 9), never(sim::parse_config(off), 9);
  late.run_epoch();
  never.run_epoch();
  EXPECT_EQ(late.flat_parameters(), never.flat_parameters());
  late.run_epoch();
  never.run_epoch();
  EXPECT_NE(late.flat_parameters(), never.flat_parameters());
  d["train"]["comm_bonus_start_epoch"] = -1;
  EXPECT_THROW(parse_train_config(sim::parse_config(d)), sim::ConfigError);
}

TEST(Trainer, ShapingBonusesAddToTheCreditedReward) {
  // Novelty and communication bonuses: with agent credit they are added per UAV, with team
  // credit their sum goes to every UAV; both are zero when off.
  for (const std::string credit : {"agent", "team"}) {
    nlohmann::json d = toy_document();
    d["reward"]["mode"] = "new_targets";
    d["train"]["credit"] = credit;
    d["train"]["novelty_bonus"] = 0.5;
    d["train"]["novelty_cell_m"] = 30;
    d["train"]["comm_bonus"] = 0.25;
    Trainer t(sim::parse_config(d), 5);
    double extra = 0;
    t.set_reward_override([&](int, const sim::BatchState& s, const sim::BatchActions&, std::vector<float>& r) {
      const size_t M = static_cast<size_t>(t.config().uav.count);
      for (size_t e = 0; e < r.size() / M; ++e) {
        double sum = 0;
        for (size_t m = 0; m < M; ++m) sum += r[e * M + m];
        const double bonus = credit == "agent" ? sum - s.metrics[e].reward : r[e * M] - s.metrics[e].reward;
        EXPECT_GE(bonus, -1e-4);
        EXPECT_LE(bonus, M * (0.5 + 0.25) + 1e-4);
        if (credit == "team") {
          for (size_t m = 1; m < M; ++m) EXPECT_EQ(r[e * M + m], r[e * M]);
        }
        extra += bonus;
      }
    });
    t.run_update();
    EXPECT_GT(extra, 0.0) << credit;
  }
}

TEST(Trainer, PowerOnlyCommBonusStaysOutOfTheReward) {
  // comm_bonus_power_only: the bonus trains the power head only, the credited reward is the
  // world's (agent shares summing to the team reward).
  nlohmann::json d = toy_document();
  d["reward"]["mode"] = "new_targets";
  d["train"]["credit"] = "agent";
  d["train"]["comm_bonus"] = 1.0;
  d["train"]["comm_bonus_power_only"] = true;
  Trainer t(sim::parse_config(d), 5);
  t.set_reward_override([&](int, const sim::BatchState& s, const sim::BatchActions&, std::vector<float>& r) {
    const size_t M = static_cast<size_t>(t.config().uav.count);
    for (size_t e = 0; e < r.size() / M; ++e) {
      double sum = 0;
      for (size_t m = 0; m < M; ++m) sum += r[e * M + m];
      EXPECT_NEAR(sum, s.metrics[e].reward, 1e-4);
    }
  });
  const EpochStats st = t.run_update();
  EXPECT_TRUE(std::isfinite(st.total_loss));
  d["train"]["comm_bonus_power_only"] = 1;
  EXPECT_THROW(parse_train_config(sim::parse_config(d)), sim::ConfigError);
}

TEST(Trainer, AgentCreditSplitsTheTeamReward) {
  // The per-UAV shares sum to the team reward, for new_targets and for a per-link mode.
  for (const std::string mode : {"new_targets", "db_above_threshold", "sensed_targets"}) {
    nlohmann::json d = toy_document();
    d["reward"]["mode"] = mode;
    d["train"]["credit"] = "agent";
    Trainer t(sim::parse_config(d), 5);
    int steps = 0;
    t.set_reward_override([&](int, const sim::BatchState& s, const sim::BatchActions&, std::vector<float>& r) {
      const size_t M = static_cast<size_t>(t.config().uav.count);
      for (size_t e = 0; e < r.size() / M; ++e) {
        double sum = 0;
        for (size_t m = 0; m < M; ++m) sum += r[e * M + m];
        EXPECT_NEAR(sum, s.metrics[e].reward, 1e-3 * (1 + std::abs(s.metrics[e].reward))) << mode;
        if (mode == "sensed_targets") {  // the team reward is the step's distinct sensed targets
          EXPECT_DOUBLE_EQ(s.metrics[e].reward, s.metrics[e].instant_coverage * t.config().targets.count);
        }
      }
      ++steps;
    });
    t.run_update();
    EXPECT_EQ(steps, 20);
  }
}

TEST(Trainer, StrongestReceivedMessagesTrainWithFixedSlots) {
  // comm.max_received_messages = 1 of M - 1 = 2: the network sees one message slot per UAV,
  // trains, and every comm mode (the curriculum's perfect and none) reads the slot's sender.
  nlohmann::json d = toy_document();
  d["comm"]["max_received_messages"] = 1;
  d["train"]["comm_perfect_epochs"] = 1;
  Trainer t(sim::parse_config(d), 5);
  const std::vector<float> before = t.flat_parameters();
  for (int u = 0; u < 3; ++u) {
    const EpochStats s = t.run_update();
    EXPECT_TRUE(std::isfinite(s.total_loss)) << "update " << u;
  }
  EXPECT_NE(t.flat_parameters(), before);
  // The same run again gives the same weights: the slot choice is deterministic.
  Trainer again(sim::parse_config(d), 5);
  for (int u = 0; u < 3; ++u) again.run_update();
  EXPECT_EQ(again.flat_parameters(), t.flat_parameters());
}

// Share of the wanted moves in the last of `updates` updates (and in the first, in *first),
// when a UAV earns 1 for the move wanted(uav, step) (agent credit).
double wanted_move_share(nlohmann::json d, int updates, const std::function<int(int uav, int step)>& wanted,
                         double* first) {
  d["train"]["learning_rate"] = 3e-3;
  d["train"]["credit"] = "agent";
  d["train"]["reward_scale"] = 1.0;
  d["train"]["normalize_advantage"] = true;
  Trainer t(sim::parse_config(d), 11);
  const size_t M = static_cast<size_t>(t.config().uav.count);
  double right = 0, total = 0;
  t.set_reward_override([&](int step, const sim::BatchState&, const sim::BatchActions& a, std::vector<float>& r) {
    for (size_t i = 0; i < r.size(); ++i) {
      r[i] = a.move[i] == wanted(static_cast<int>(i % M), step) ? 1.0f : 0.0f;
      right += r[i];
      total += 1;
    }
  });
  double share = 0;
  for (int u = 0; u < updates; ++u) {
    right = total = 0;
    t.run_update();
    if (u == 0) *first = right / total;
    share = right / total;
  }
  return share;
}

TEST(Trainer, StepFractionAndUavIndexInputsReachActingAndTheUpdate) {
  // "UAV m: move m" is learnable only from the UAV-index input, "move 0 in the first half of
  // the episode, move 4 in the second" only from the step fraction; both must be seen alike
  // by the actor and by the update's recomputation.
  nlohmann::json d = toy_document();
  const int T = d["episode"]["max_steps"].get<int>();
  d["policy"]["uav_index"] = true;
  double first = 0;
  double last = wanted_move_share(
      d, 80, [](int uav, int) { return uav; }, &first);
  EXPECT_NEAR(first, 1.0 / 8, 0.08);
  EXPECT_GT(last, 0.5) << "UAV index: share of the wanted move " << first << " -> " << last;
  d["policy"].erase("uav_index");
  d["policy"]["step_fraction"] = true;
  last = wanted_move_share(
      d, 80, [T](int, int step) { return 2 * step < T ? 0 : 4; }, &first);
  EXPECT_NEAR(first, 1.0 / 8, 0.08);
  EXPECT_GT(last, 0.5) << "step fraction: share of the wanted move " << first << " -> " << last;
}

TEST(Trainer, ImitationTeachesTheTeachersMovesOnThePolicysOwnStates) {
  // The lawnmower's moves on the policy's own states: the cross-entropy falls and the sampled
  // moves agree more and more with the teacher's (a flipped sign would drive them apart).
  nlohmann::json d = toy_document();
  d["policy"]["uav_index"] = true;
  d["comm"]["message_size"] = 64;
  d["train"]["learning_rate"] = 3e-3;
  d["train"]["imitation"] = "lawnmower";
  d["train"]["imitation_epochs"] = 1000;
  Trainer t(sim::parse_config(d), 11);
  std::vector<EpochStats> stats;
  for (int u = 0; u < 300; ++u) stats.push_back(t.run_update());
  double agreement = 0, loss = 0;
  for (int u = 280; u < 300; ++u) {
    agreement += stats[u].teacher_agreement / 20;
    loss += stats[u].imitation_loss / 20;
  }
  EXPECT_NEAR(stats.front().teacher_agreement, 1.0 / 8, 0.08);
  EXPECT_NEAR(stats.front().imitation_loss, std::log(8.0), 0.1);
  EXPECT_GT(agreement, 0.2);  // chance: 1/8
  EXPECT_LT(loss, 0.8 * stats.front().imitation_loss);
  // Past imitation_epochs the term is off: the stats say so and the update is the plain one.
  d["train"]["imitation_epochs"] = 0;
  Trainer off(sim::parse_config(d), 11);
  const EpochStats s = off.run_update();
  EXPECT_EQ(s.teacher_agreement, 0);
  EXPECT_EQ(s.imitation_loss, 0);
  d["train"].erase("imitation");
  d["train"].erase("imitation_epochs");
  Trainer plain(sim::parse_config(d), 11);
  plain.run_update();
  EXPECT_EQ(plain.flat_parameters(), off.flat_parameters());
}

TEST(Trainer, BehaviourCloningFliesTheTeacher) {
  // In imitation_teacher_epochs the swarm flies the lawnmower: its coverage is the scripted
  // lawnmower's on the same episodes, and the policy's moves are cloned from it.
  nlohmann::json d = toy_document();
  d["policy"]["uav_index"] = true;
  d["comm"]["message_size"] = 64;
  d["train"]["learning_rate"] = 3e-3;
  d["train"]["imitation"] = "lawnmower";
  d["train"]["imitation_teacher_epochs"] = 1000;
  const sim::Config config = sim::parse_config(d);
  Trainer t(config, 11);
  const int B = t.train_config().batch_episodes;
  const sim::Model model = sim::make_model(config);
  std::vector<EpochStats> stats;
  double teacher_coverage = 0;
  for (int u = 0; u < 100; ++u) {
    stats.push_back(t.run_update());
    EXPECT_EQ(stats.back().teacher_agreement, 1.0);  // the flown moves are the teacher's
  }
  // The same episodes flown by the scripted lawnmower: the same coverage but for the targets'
  // RCS draws, which share the world's stream with the radio (the policy's powers differ).
  const auto lawnmower = scripted::run_scripted_episodes(model, "lawnmower", 100 * B, 11);
  for (const auto& r : lawnmower) teacher_coverage += r.coverage / lawnmower.size();
  double coverage = 0;
  for (const EpochStats& s : stats) coverage += s.coverage / stats.size();
  EXPECT_NEAR(coverage, teacher_coverage, 0.02);
  EXPECT_NEAR(stats.front().imitation_loss, std::log(8.0), 0.1);
  EXPECT_LT(stats.back().imitation_loss, 0.8 * stats.front().imitation_loss);
  // With imitation_noise the flown move is a random one that often: the flown moves agree
  // with the labels 1 - p * 7/8 of the time.
  d["train"]["imitation_noise"] = 0.5;
  Trainer noisy(sim::parse_config(d), 11);
  double agreement = 0;
  for (int u = 0; u < 10; ++u) agreement += noisy.run_update().teacher_agreement / 10;
  EXPECT_NEAR(agreement, 1 - 0.5 * 7 / 8, 0.03);
  // imitation_power: the power head learns the teacher's (highest) level, so the swarm's
  // sampled powers go to it.
  d["train"]["imitation_noise"] = 0;
  d["train"]["imitation_power"] = true;
  Trainer powered(sim::parse_config(d), 11);
  double first_eff = 0, last_eff = 0;
  for (int u = 0; u < 100; ++u) {
    const double eff = powered.run_update().efficiency;
    if (u < 5) first_eff += eff / 5;
    if (u >= 95) last_eff += eff / 5;
  }
  EXPECT_GT(last_eff, first_eff + 0.05) << first_eff << " -> " << last_eff;
}

TEST(Trainer, PpoWithOnePassIsA2cAndClippedPassesLearn) {
  nlohmann::json d = toy_document();
  d["train"]["learning_rate"] = 1e-3;
  Trainer a2c(sim::parse_config(d), 5);
  d["train"]["algorithm"] = "ppo";
  d["train"]["ppo_epochs"] = 1;
  Trainer one_pass(sim::parse_config(d), 5);
  for (int u = 0; u < 3; ++u) {
    a2c.run_update();
    one_pass.run_update();
  }
  const std::vector<float> x = a2c.flat_parameters(), y = one_pass.flat_parameters();
  ASSERT_EQ(x.size(), y.size());
  float max_diff = 0;
  for (size_t i = 0; i < x.size(); ++i) max_diff = std::max(max_diff, std::abs(x[i] - y[i]));
  EXPECT_LT(max_diff, 1e-6);
  // Four clipped passes per batch: another update, which still learns a rewarded move.
  d["train"]["ppo_epochs"] = 4;
  Trainer four(sim::parse_config(d), 5);
  four.run_update();
  EXPECT_NE(four.flat_parameters(), one_pass.flat_parameters());
  const std::vector<double> share = move0_share_when_rewarded(d, 30, "agent");
  EXPECT_NEAR(share.front(), 1.0 / 8, 0.08);
  EXPECT_GT(share.back(), 0.5);
}

TEST(TrainConfig, AlgorithmAndImitationOptionsAreValidated) {
  const auto rejected = [](const char* key, nlohmann::json value) {
    nlohmann::json d = toy_document();
    d["train"][key] = value;
    try {
      parse_train_config(sim::parse_config(d));
    } catch (const sim::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(rejected("algorithm", "sac"), "train.algorithm = \"sac\": expected one of \"a2c\", \"ppo\", \"mappo\"");
  EXPECT_EQ(rejected("ppo_epochs", 0), "train.ppo_epochs = 0: expected an integer in [1, 100]");
  EXPECT_EQ(rejected("ppo_clip", 2), "train.ppo_clip = 2: expected a number in [0.01, 1]");
  EXPECT_EQ(rejected("imitation", "random"),
            "train.imitation = \"random\": expected one of \"none\", \"lawnmower\", \"greedy\", "
            "\"replanning_lawnmower\", \"nearest_corner_lawnmower\"");
  EXPECT_EQ(rejected("imitation_coef", -1), "train.imitation_coef = -1: expected a number in [0, 1e6]");
  EXPECT_EQ(rejected("imitation_lane_spacing_m", -5),
            "train.imitation_lane_spacing_m = -5: expected a number in [0, 1e6]");
}

}  // namespace
}  // namespace isac::train
