// Observe: what each UAV sees after a step, written into the batch state: its observation
// (own position, the sensed targets with their best BS) and the adapted messages of the other
// UAVs (decoded ones as sent, the rest noise from the environment's generator). Internal to the
// world model: world.cpp calls these from reset_env and each step.
#pragma once

#include "services/sim/world.hpp"

namespace isac::sim::detail {

// Writes the observation of every UAV of one environment.
void build_observations(const Model& model, BatchState& s, int env);

// Builds the adapted messages every receiver sees from the messages of this step (null at
// reset: all noise): all M - 1 senders in order, or the num_message_slots strongest by SINR
// (ties: lower sender first).
void build_adapted_messages(const Model& model, BatchState& s, int env, const float* messages);

}  // namespace isac::sim::detail
