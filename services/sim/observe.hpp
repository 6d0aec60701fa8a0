// Observe: what each UAV sees after a step, written into the batch state: its observation
// (own position, the sensed targets with their best BS) and the adapted messages of the other
// UAVs (decoded ones as sent, the rest noise from the environment's generator). Internal to the
// world model: world.cpp calls these from reset_env and each step.
#pragma once

#include <cstdint>

#include "services/sim/world.hpp"

namespace isac::sim::detail {

// Most noise values build_adapted_messages draws in one fill a step (M (M - 1) s, M up to
// about 50 at s = 24), into the front of the environment's adapted messages; beyond it the
// noise is drawn message by message.
inline constexpr int64_t kMessageNoiseBatch = 1 << 16;

// Whether build_adapted_messages draws a step's noise in one fill: every sender has a slot and
// the M (M - 1) s values are at most kMessageNoiseBatch.
inline bool message_noise_in_one_fill(const Model& model) {
  const int64_t M = model.num_uavs;
  return model.num_message_slots == M - 1 && M * (M - 1) * model.message_size <= kMessageNoiseBatch;
}

// Writes the observation of every UAV of one environment.
void build_observations(const Model& model, BatchState& s, int env);

// Builds the adapted messages every receiver sees from the messages of this step (null at
// reset: all noise): all M - 1 senders in order, or the num_message_slots strongest by SINR
// (ties: lower sender first).
void build_adapted_messages(const Model& model, BatchState& s, int env, const float* messages);

}  // namespace isac::sim::detail
