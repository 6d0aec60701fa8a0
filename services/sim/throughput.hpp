// Throughput: measures env-steps per second of the batched world under random actions
// (moves, powers and messages), resets included. Backs `isac bench sim` and bench/sim_bench.
#pragma once

#include <cstdint>

#include "services/sim/world.hpp"

namespace isac::sim {

struct ThroughputResult {
  // Environment steps taken (envs x steps).
  long env_steps = 0;
  // Wall-clock seconds spent stepping.
  double seconds = 0;
  // env_steps / seconds.
  double env_steps_per_s = 0;
  // CPU seconds the calling thread spent stepping (what a loaded, shared machine does not
  // take away, unlike `seconds`).
  double cpu_seconds = 0;
  // With a profile: seconds drawing the random actions and resetting finished episodes.
  double actions_s = 0, resets_s = 0;
};

// Steps `num_envs` environments `steps` times on the calling thread. With `profile`, each
// part of each step is timed into it (clock reads add to `seconds`), and the actions and
// resets into the result.
ThroughputResult measure_step_throughput(const Model& model, int num_envs, int steps, uint64_t seed,
                                         StepProfile* profile = nullptr);

// Random actions for every UAV of a batch, drawn from `rng`: moves and powers uniform over
// their ranges, message values uniform in [-1, 1) (24-bit grid).
void randomize_actions(const Model& model, BatchActions& actions, Rng& rng);

}  // namespace isac::sim
