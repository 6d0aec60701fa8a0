// Global state: what MAPPO's centralised critic sees of an environment at a step (no Torch).
// One row per UAV, agent-specific as MAPPO's "feature-pruned" state, so that per-UAV credit
// gets a per-UAV value: the UAV's own position and transmit power first, then the other UAVs'
// in index order, a coarse grid of the targets not yet sensed this episode and one of all
// targets (counts per cell scaled so that an even spread reads 1), the episode coverage so
// far and the step fraction t / T. The actors never see it: execution stays decentralised.
#pragma once

#include <cstddef>

#include "services/sim/world.hpp"

namespace isac::train {

// Floats of one row of the global state of `model` with a `grid` x `grid` coverage grid:
// 3 M (x, y, power of every UAV) + 2 grid^2 + 2.
size_t global_state_size(const sim::Model& model, int grid);

// Writes the M rows of environment `env` at step `step` of `steps` into out [M][size]:
// positions as fractions of the area, the power as a fraction of the level range (-1 when
// silent), then the two grids, the coverage and the step fraction.
void write_global_state(const sim::Model& model, const sim::BatchState& state, int env, int step, int steps, int grid,
                        float* out);

}  // namespace isac::train
