#include "services/sim/runner.hpp"

#include <algorithm>
#include <memory>

namespace isac::sim {

std::vector<EpisodeResult> run_batched_episodes(const Model& model, const ControllerFactory& make_controller,
                                                int episodes, uint64_t seed, int max_envs,
                                                const EpisodeCallback& on_episode) {
  std::vector<EpisodeResult> results(episodes);
  const int width = std::max(1, std::min(max_envs, episodes));
  BatchState state = make_batch_state(model, width);
  BatchActions actions = make_batch_actions(model, width);
  const std::unique_ptr<BatchController> controller = make_controller(width);
  for (int first = 0; first < episodes; first += width) {
    const int n = std::min(width, episodes - first);
    std::vector<EpisodeAccumulator> acc(n, EpisodeAccumulator(model.config.reward.discount));
    for (int e = 0; e < width; ++e) {
      const int episode = first + (e < n ? e : 0);
      reset_env(model, state, e, episode_world_seed(seed, episode));
      controller->reset_env(e, seed, episode);
    }
    // Every environment of a wave runs the same number of steps (episode.max_steps).
    while (std::find(state.done.begin(), state.done.end(), 0) != state.done.end()) {
      controller->act(state, actions);
      step(model, state, actions);
      for (int e = 0; e < n; ++e) acc[e].add(state.metrics[e]);
    }
    for (int e = 0; e < n; ++e) {
      results[first + e] = acc[e].result();
      if (on_episode) on_episode(first + e, results[first + e]);
    }
  }
  return results;
}

}  // namespace isac::sim
