// The episode runner (services/sim/runner.hpp) with a controller of the test's own, no swarm
// library: episodes come back in episode order whatever the batch width, each slot of a wave
// is reset with its episode (idle slots of the last wave replaying the wave's first), the
// controller is made once for the wave width, and the callback sees every episode once, in order.
#include "services/sim/runner.hpp"

#include <memory>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

// (env slot, run seed, episode) of one reset_env call.
using ResetCall = std::tuple<int, uint64_t, uint64_t>;

// Moves every UAV of a slot by a pattern of its episode and the step, recording its resets.
class PatternController : public BatchController {
 public:
  PatternController(const Model& model, int num_envs, std::vector<ResetCall>* resets)
      : model_(model), episode_(num_envs, 0), step_(num_envs, 0), resets_(resets) {}
  void reset_env(int env, uint64_t seed, uint64_t episode) override {
    resets_->emplace_back(env, seed, episode);
    episode_[env] = episode;
    step_[env] = 0;
  }
  void act(const BatchState& state, BatchActions& actions) override {
    (void)state;
    const int M = model_.num_uavs;
    for (size_t env = 0; env < episode_.size(); ++env) {
      for (int m = 0; m < M; ++m) {
        actions.move[env * M + m] = static_cast<int>((episode_[env] + step_[env] + m) % (kNumMoves + 1));
      }
      ++step_[env];
    }
  }

 private:
  const Model& model_;
  std::vector<uint64_t> episode_;
  std::vector<int> step_;
  std::vector<ResetCall>* resets_;
};

// One run's results, the widths the factory was asked for, the resets and the callbacks.
struct Played {
  std::vector<EpisodeResult> results;
  std::vector<int> widths;
  std::vector<ResetCall> resets;
  std::vector<int> called_back;
  std::vector<double> called_back_rewards;
};

// Runs `episodes` at `max_envs` with run seed 7.
Played play(const Model& model, int episodes, int max_envs) {
  Played r;
  r.results = run_batched_episodes(
      model,
      [&](int num_envs) {
        r.widths.push_back(num_envs);
        return std::make_unique<PatternController>(model, num_envs, &r.resets);
      },
      episodes, 7, max_envs,
      [&](int e, const EpisodeResult& result) {
        r.called_back.push_back(e);
        r.called_back_rewards.push_back(result.discounted_reward);
      });
  return r;
}

TEST(EpisodeRunner, EpisodesDoNotDependOnTheBatchWidth) {
  const Model model = make_model(testing::paper_config());
  const Played wide = play(model, 5, 16), narrow = play(model, 5, 2);
  ASSERT_EQ(wide.results.size(), 5u);
  ASSERT_EQ(narrow.results.size(), 5u);
  for (int e = 0; e < 5; ++e) {
    EXPECT_EQ(wide.results[e].discounted_reward, narrow.results[e].discounted_reward) << e;
    EXPECT_EQ(wide.results[e].coverage, narrow.results[e].coverage) << e;
    EXPECT_EQ(wide.results[e].steps, model.config.episode.max_steps) << e;
  }
  // Different episodes are different worlds (the runner does not replay one seed).
  EXPECT_NE(wide.results[0].discounted_reward, wide.results[1].discounted_reward);
}

TEST(EpisodeRunner, WavesResetEverySlotAndReplayTheFirstEpisodeInIdleSlots) {
  const Model model = make_model(testing::paper_config());
  const Played r = play(model, 5, 2);
  EXPECT_EQ(r.widths, std::vector<int>({2}));
  const std::vector<ResetCall> expected = {{0, 7, 0}, {1, 7, 1}, {0, 7, 2}, {1, 7, 3}, {0, 7, 4}, {1, 7, 4}};
  EXPECT_EQ(r.resets, expected);
  EXPECT_EQ(r.called_back, std::vector<int>({0, 1, 2, 3, 4}));
  for (int e = 0; e < 5; ++e) EXPECT_EQ(r.called_back_rewards[e], r.results[e].discounted_reward) << e;
  const Played one = play(model, 1, 16);
  EXPECT_EQ(one.widths, std::vector<int>({1}));
}

}  // namespace
}  // namespace isac::sim
