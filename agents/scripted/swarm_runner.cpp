#include "agents/scripted/swarm_runner.hpp"

#include <algorithm>
#include <memory>

#include "agents/scripted/scripted.hpp"

namespace isac::scripted {

std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const std::string& policy, int episodes,
                                                      uint64_t seed, int max_envs, const EpisodeCallback& on_episode) {
  const int M = model.num_uavs;
  std::vector<sim::EpisodeResult> results(episodes);
  const int width = std::max(1, std::min(max_envs, episodes));
  sim::BatchState state = sim::make_batch_state(model, width);
  sim::BatchActions actions = sim::make_batch_actions(model, width);
  std::vector<std::unique_ptr<ScriptedPolicy>> controllers;
  for (int i = 0; i < width * M; ++i) controllers.push_back(make_scripted_policy(policy, model));
  for (int first = 0; first < episodes; first += width) {
    const int n = std::min(width, episodes - first);
    std::vector<sim::EpisodeAccumulator> acc(n, sim::EpisodeAccumulator(model.config.reward.discount));
    for (int e = 0; e < width; ++e) {
      if (e < n) {
        sim::reset_env(model, state, e, sim::episode_world_seed(seed, first + e));
        for (int m = 0; m < M; ++m) controllers[e * M + m]->reset(m, sim::agent_seed(seed, first + e, m));
      } else {
        state.done[e] = 1;  // idle slot in the last wave
      }
    }
    std::vector<uint8_t> active(n, 0);
    while (true) {
      bool any = false;
      for (int e = 0; e < n; ++e) {
        active[e] = !state.done[e];
        if (!active[e]) continue;
        any = true;
        for (int m = 0; m < M; ++m) {
          const auto d = controllers[e * M + m]->act(&state.obs[(static_cast<size_t>(e) * M + m) * model.obs_size]);
          actions.move[e * M + m] = d.move;
          actions.power[e * M + m] = d.power;
        }
      }
      if (!any) break;
      sim::step(model, state, actions);
      for (int e = 0; e < n; ++e) {
        if (active[e]) acc[e].add(state.metrics[e]);
      }
    }
    for (int e = 0; e < n; ++e) {
      results[first + e] = acc[e].result();
      if (on_episode) on_episode(first + e, results[first + e]);
    }
  }
  return results;
}

}  // namespace isac::scripted
