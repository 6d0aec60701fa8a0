// Returns and advantages of a rollout (no Torch), over buffers laid out [step][row] with
// T steps and R rows (one row per environment and UAV); every episode ends inside the batch.
#pragma once

#include <cstddef>

namespace isac::train {

// Discounted returns G_t = scale r_t + gamma G_{t+1}, G_T = 0, accumulated in double and
// stored as float; `returns` may be `rewards` (in place).
void discounted_returns(const float* rewards, int T, size_t R, double gamma, double scale, float* returns);

// Generalised advantage estimates A_t = delta_t + gamma lambda A_{t+1}, A_T = 0, with
// delta_t = r_t + gamma V_{t+1} - V_t and V_T = 0.
void gae_advantages(const float* rewards, const float* values, int T, size_t R, double gamma, double lambda,
                    float* advantages);

}  // namespace isac::train
