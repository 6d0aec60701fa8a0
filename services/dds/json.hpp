// JSON: the DDS samples as JSON objects (what `isac monitor` prints), with the IDL's field
// names. Non-finite numbers (e.g. the SINR of a silent sender) become null.
#pragma once

#include <nlohmann/json.hpp>

#include "isac_idl/isac.h"

namespace isac::dds {

// A number, or null when it is NaN or infinite.
nlohmann::json finite_or_null(double value);

// isac/state sample.
nlohmann::json to_json(const isac::msg::ScenarioState& state);
// The lockstep counters.
nlohmann::json to_json(const isac::msg::TwinCounters& counters);
// isac/episode sample.
nlohmann::json to_json(const isac::msg::EpisodeEvent& event);
// isac/scenario sample, without the config text (its size in bytes instead).
nlohmann::json to_json(const isac::msg::ScenarioInfo& info);
// Name of an agent state ("serving", "refused", ...).
const char* agent_state_name(isac::msg::AgentState state);
// An agent status sample (isac/agent_status) as JSON.
nlohmann::json to_json(const isac::msg::AgentStatus& status);

// Name of a twin mode ("running", "paused", "stopping").
const char* twin_mode_name(isac::msg::TwinModeKind mode);
// A twin mode sample (isac/twin_mode) as JSON.
nlohmann::json to_json(const isac::msg::TwinMode& mode);

// Name of an episode event kind ("episode_started", "episode_finished", "run_finished").
const char* kind_name(isac::msg::EpisodeEventKind kind);

}  // namespace isac::dds
