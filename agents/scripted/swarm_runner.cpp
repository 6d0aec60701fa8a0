#include "agents/scripted/swarm_runner.hpp"

#include <algorithm>
#include <memory>

#include "agents/scripted/scripted.hpp"

namespace isac::scripted {

namespace {

// One scripted controller per (environment, UAV) row.
class ScriptedBatch : public BatchController {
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

std::vector<sim::EpisodeResult> run_batched_episodes(const sim::Model& model, const ControllerFactory& make_controller,
                                                     int episodes, uint64_t seed, int max_envs,
                                                     const EpisodeCallback& on_episode) {
  std::vector<sim::EpisodeResult> results(episodes);
  const int width = std::max(1, std::min(max_envs, episodes));
  sim::BatchState state = sim::make_batch_state(model, width);
  sim::BatchActions actions = sim::make_batch_actions(model, width);
  const std::unique_ptr<BatchController> controller = make_controller(width);
  for (int first = 0; first < episodes; first += width) {
    const int n = std::min(width, episodes - first);
    std::vector<sim::EpisodeAccumulator> acc(n, sim::EpisodeAccumulator(model.config.reward.discount));
    for (int e = 0; e < width; ++e) {
      const int episode = first + (e < n ? e : 0);
      sim::reset_env(model, state, e, sim::episode_world_seed(seed, episode));
      controller->reset_env(e, seed, episode);
    }
    // Every environment of a wave runs the same number of steps (episode.max_steps).
    while (std::find(state.done.begin(), state.done.end(), 0) != state.done.end()) {
      controller->act(state, actions);
      sim::step(model, state, actions);
      for (int e = 0; e < n; ++e) acc[e].add(state.metrics[e]);
    }
    for (int e = 0; e < n; ++e) {
      results[first + e] = acc[e].result();
      if (on_episode) on_episode(first + e, results[first + e]);
    }
  }
  return results;
}

std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const PolicyFactory& make_policy,
                                                      int episodes, uint64_t seed, int max_envs,
                                                      const EpisodeCallback& on_episode) {
  return run_batched_episodes(
      model, [&](int num_envs) { return std::make_unique<ScriptedBatch>(model, make_policy, num_envs); }, episodes,
      seed, max_envs, on_episode);
}

std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const std::string& policy, int episodes,
                                                      uint64_t seed, int max_envs, const EpisodeCallback& on_episode) {
  return run_scripted_episodes(
      model, [&] { return make_scripted_policy(policy, model); }, episodes, seed, max_envs, on_episode);
}

}  // namespace isac::scripted
