#include "services/sim/throughput.hpp"

#include <chrono>

namespace isac::sim {

void randomize_actions(const Model& model, BatchActions& actions, Rng& rng) {
  for (size_t i = 0; i < actions.move.size(); ++i) {
    actions.move[i] = static_cast<int>(rng.below(kNumMoves));
    actions.power[i] = static_cast<int>(rng.below(model.num_powers));
  }
  for (auto& x : actions.message) x = static_cast<float>(rng.uniform(-1, 1));
}

ThroughputResult measure_step_throughput(const Model& model, int num_envs, int steps, uint64_t seed,
                                         StepProfile* profile) {
  using Clock = std::chrono::steady_clock;
  BatchState state = make_batch_state(model, num_envs);
  BatchActions actions = make_batch_actions(model, num_envs);
  Rng rng(seed);
  reset_all(model, state, seed);
  long episode = num_envs;
  ThroughputResult r;
  const auto t0 = Clock::now();
  for (int t = 0; t < steps; ++t) {
    if (profile == nullptr) {
      randomize_actions(model, actions, rng);
      step(model, state, actions);
      for (int e = 0; e < num_envs; ++e) {
        if (state.done[e]) reset_env(model, state, e, episode_world_seed(seed, episode++));
      }
      continue;
    }
    const auto before_actions = Clock::now();
    randomize_actions(model, actions, rng);
    r.actions_s += std::chrono::duration<double>(Clock::now() - before_actions).count();
    for (int e = 0; e < num_envs; ++e) step_env_profiled(model, state, actions, e, *profile);
    const auto before_resets = Clock::now();
    for (int e = 0; e < num_envs; ++e) {
      if (state.done[e]) reset_env(model, state, e, episode_world_seed(seed, episode++));
    }
    r.resets_s += std::chrono::duration<double>(Clock::now() - before_resets).count();
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  r.env_steps = static_cast<long>(num_envs) * steps;
  r.seconds = seconds;
  r.env_steps_per_s = seconds > 0 ? r.env_steps / seconds : 0;
  return r;
}

}  // namespace isac::sim
