// Wire: the conversions between the world model (sim) and the DDS samples of idl/isac.idl,
// shared by the twin and the agent so that both sides read one layout: a UAV's observation
// with its adapted messages (sim::BatchState -> msg::Observation -> the world model's adapted
// layout; or every UAV's in one msg::ObservationBatch), the scenario (sim::Model <-> msg::ScenarioInfo), an agent's
// decision as msg::Action and msg::Message (or an agent's msg::AnswerBatch), and the world after a step as
// msg::ScenarioState. No DDS entities here: plain functions on samples, tested by round trips
// (tests/twin/wire_test.cpp).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "isac_idl/isac.h"
#include "services/sim/world.hpp"

namespace isac::dds {

// The run, episode and step a sample belongs to.
struct WireStep {
  uint64_t run_id = 0;
  uint32_t episode = 0;
  uint32_t step = 0;
};

// Writes UAV `uav`'s observation of environment 0 of `state` into `out`: its obs_size values
// and the Model::num_message_slots adapted messages it received (M-1, or the strongest
// comm.max_received_messages in rank order) (sender, status, SINR at `uav`, message_size
// values). Reuses `out`'s storage when it already has the sizes.
void fill_observation(const sim::Model& model, const sim::BatchState& state, int uav, const WireStep& at, uint64_t seed,
                      isac::msg::Observation& out);

// Why `obs` does not fit `model`, as "field = value: expected ..." ("" when it fits).
std::string observation_misfit(const sim::Model& model, const isac::msg::Observation& obs);

// The adapted messages of a fitting observation in the world model's layout:
// [num_message_slots][adapted_size] (values, then status and sender at adapted_*_offset).
void read_adapted(const sim::Model& model, const isac::msg::Observation& obs, std::vector<float>& adapted);

// Writes every UAV's observation of environment 0 of `state` into `out` (isac-twin --batched):
// the world model's obs and adapted arrays as they are, and each slot's SINR. Reuses `out`'s
// storage.
void fill_observation_batch(const sim::Model& model, const sim::BatchState& state, const WireStep& at, uint64_t seed,
                            isac::msg::ObservationBatch& out);

// Why `batch` does not fit `model`, as "field = value: expected ..." ("" when it fits).
std::string observation_batch_misfit(const sim::Model& model, const isac::msg::ObservationBatch& batch);

// The step a batch belongs to.
inline WireStep step_of(const isac::msg::ObservationBatch& b) { return {b.run_id(), b.episode(), b.step()}; }

// Appends UAV `uav`'s decision for step `at` to an agent's answer batch (whose run, episode
// and step the caller set): its move, power index and message.
void add_answer(int uav, int move, int power_index, std::span<const float> message, isac::msg::AnswerBatch& out);

// Why `batch` is malformed for `model` (entries of different lengths, a message length other
// than message_size per entry), "" when well formed; each entry's values are checked like
// an Action's and a Message's (twin::check_action, check_message).
std::string answer_batch_misfit(const sim::Model& model, const isac::msg::AnswerBatch& batch);

// Entry `i` of a well-formed answer batch as the per-UAV samples it stands for.
void answer_of(const sim::Model& model, const isac::msg::AnswerBatch& batch, size_t i, isac::msg::Action& action,
               isac::msg::Message& message);

// UAV `uav`'s action sample for step `at`.
void fill_action(int uav, const WireStep& at, int move, int power_index, isac::msg::Action& out);

// UAV `uav`'s message sample for step `at`.
void fill_message(int uav, const WireStep& at, std::span<const float> values, isac::msg::Message& out);

// The scenario sample of a twin run: the config text and the sizes an agent checks, and the
// run's `label` (isac-twin --label).
isac::msg::ScenarioInfo scenario_info(const sim::Model& model, uint64_t run_id, uint64_t seed, uint32_t deadline_ms,
                                      bool realtime, const std::string& label = "dds");

// The model a scenario sample describes (throws on a config the twin could not have sent).
sim::Model model_of(const isac::msg::ScenarioInfo& info);

// Writes the world of environment 0 (UAVs with the applied `actions` and whether each agent
// `answered`, targets, base stations, links of transmitting senders, the world's step
// metrics) into `out`; the lockstep's own fields (run id, episode, metrics.missed_actions,
// missing_messages, step_latency_ms, counters) are the caller's.
void fill_state(const sim::Model& model, const sim::BatchState& state, const sim::BatchActions& actions,
                const std::vector<uint8_t>& answered, isac::msg::ScenarioState& out);

}  // namespace isac::dds
