// BatchBuffers: the one table of a batch's arrays. for_each_batch_buffer names every vector of
// BatchState once, with its element count per environment as a function of the model and the
// value it starts with (for_each_action_buffer the same for BatchActions). make_batch_state and
// make_batch_actions allocate by these tables, batch_state_bytes (memory_budget.cpp) counts by
// them, and memory_budget_test checks that they cover the structs and that the allocation is
// what the budget says.
//
// A function of visit calls rather than a constexpr array of member pointers: the buffers are
// vectors of seven element types (int, uint8_t, double, float, Rng, LinkStatus, StepMetrics),
// whose member pointers share no type without erasure, and the table wants the model's sizes
// as plain expressions. An X-macro would declare the members too, but would hide BatchState's
// declaration and its comments inside a macro; the struct stays as it was, and the test ties it
// to the table.
#pragma once

#include <cstddef>
#include <limits>

#include "services/sim/radio.hpp"
#include "services/sim/sensing.hpp"
#include "services/sim/world.hpp"

namespace isac::sim {

// Calls visit(name, vector, per_env, initial) for every vector of `state` (a BatchState, const
// or not), in declaration order: the vector holds num_envs * per_env elements, each `initial`
// after make_batch_state.
template <typename State, typename Visit>
void for_each_batch_buffer(const Model& model, State& state, Visit&& visit) {
  const size_t M = model.num_uavs, K = model.num_bs, q = model.num_targets, qm = model.q_max;
  // Random waypoint only: the leg state and generators of each target (none for static targets).
  const size_t moving = model.targets_move ? q : 0;
  // Ranking scratch only when receivers keep fewer than M - 1 messages.
  const size_t ranked = static_cast<int>(model.num_message_slots) < model.num_uavs - 1 ? M : 0;
  const double kMinusInf = -std::numeric_limits<double>::infinity();
  auto& s = state;
  visit("step", s.step, 1, 0);
  visit("done", s.done, 1, 0);
  visit("rng", s.rng, 1, Rng{});
  visit("uav_xyz", s.uav_xyz, M * 3, 0.0);
  visit("target_xyz", s.target_xyz, q * 3, 0.0);
  visit("target_waypoint_xy", s.target_waypoint_xy, q * 2, 0.0);
  visit("target_speed_mps", s.target_speed_mps, moving, 0.0);
  visit("target_pause_s", s.target_pause_s, moving, 0.0);
  visit("target_rng", s.target_rng, moving, Rng{});
  visit("target_model", s.target_model, q, 0);
  visit("target_rcs_dbsm", s.target_rcs_dbsm, q, 0.0);
  visit("bs_target_gain", s.bs_target_gain, K * q, 0.0);
  visit("covered", s.covered, q, 0);
  visit("sensed_link", s.sensed_link, M * qm, -1);
  visit("sensed_snr_db", s.sensed_snr_db, M * qm, 0.0);
  visit("sensed_count", s.sensed_count, M, 0);
  visit("target_sensed_now", s.target_sensed_now, q, 0);
  visit("tx_power_dbm", s.tx_power_dbm, M, 0.0);
  visit("transmits", s.transmits, M, 0);
  visit("sinr_db", s.sinr_db, M * M, kMinusInf);
  visit("shadowing_db", s.shadowing_db, M * M, 0.0);
  visit("link_status", s.link_status, M * M, LinkStatus::kLost);
  visit("obs", s.obs, M * model.obs_size, 0.0f);
  visit("adapted", s.adapted, M * model.num_message_slots * model.adapted_size, 0.0f);
  visit("metrics", s.metrics, 1, StepMetrics{});
  visit("scratch_snr", s.scratch_snr, sensing_scratch_doubles(model.num_bs, model.num_targets), 0.0);
  visit("scratch_rx_mw", s.scratch_rx_mw, radio_scratch_doubles(model.num_uavs), 0.0);
  visit("scratch_senders", s.scratch_senders, ranked, 0);
  visit("scratch_obs_targets", s.scratch_obs_targets, qm, 0);
  visit("scratch_listed_targets", s.scratch_listed_targets, q, 0);
}

// The same for every vector of `actions` (a BatchActions): all hover, silent, zero messages.
template <typename Actions, typename Visit>
void for_each_action_buffer(const Model& model, Actions& actions, Visit&& visit) {
  const size_t M = model.num_uavs;
  visit("move", actions.move, M, kHoverMove);
  visit("power", actions.power, M, kSilentPower);
  visit("message", actions.message, M * model.message_size, 0.0f);
}

}  // namespace isac::sim
