#include "agents/scripted/swarm_runner.hpp"

#include <algorithm>
#include <memory>

#include "agents/scripted/scripted.hpp"

namespace isac::scripted {

namespace {

// One scripted controller per (environment, UAV) row.
class ScriptedBatch : public sim::BatchController {
 public:
  ScriptedBatch(const sim::Model& model, const PolicyFactory& make_policy, int num_envs) : model_(model) {
    for (int i = 0; i < num_envs * model.num_uavs; ++i) controllers_.push_back(make_policy());
  }
  void reset_env(int env, uint64_t seed, uint64_t episode) override {
    const int M = model_.num_uavs;
    for (int m = 0; m < M; ++m) controllers_[env * M + m]->reset(m, sim::agent_seed(seed, episode, m));
  }
  void act(const sim::BatchState& state, sim::BatchActions& actions) override {
    for (size_t row = 0; row < controllers_.size(); ++row) {
      const auto d = controllers_[row]->act(&state.obs[row * model_.obs_size]);
      actions.move[row] = d.move;
      actions.power[row] = d.power;
    }
  }

 private:
  const sim::Model& model_;
  std::vector<std::unique_ptr<ScriptedPolicy>> controllers_;
};

}  // namespace

std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const PolicyFactory& make_policy,
                                                      int episodes, uint64_t seed, int max_envs,
                                                      const sim::EpisodeCallback& on_episode) {
  return sim::run_batched_episodes(
      model, [&](int num_envs) { return std::make_unique<ScriptedBatch>(model, make_policy, num_envs); }, episodes,
      seed, max_envs, on_episode);
}

std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const std::string& policy, int episodes,
                                                      uint64_t seed, int max_envs,
                                                      const sim::EpisodeCallback& on_episode) {
  return run_scripted_episodes(
      model, [&] { return make_scripted_policy(policy, model); }, episodes, seed, max_envs, on_episode);
}

}  // namespace isac::scripted
