// State JSON text: an isac/state sample written straight to JSON text, byte for byte what
// dds::to_json(state).dump() writes (keys in the same sorted order, numbers through
// nlohmann's own formatting, non-finite numbers as null), without building the JSON tree,
// which costs about ten times the text (e.g. 0.6 ms against 0.06 ms for the paper scenario).
// The twin serializes each published state once, for GET /api/v1/state and the stream.
#pragma once

#include <string>

#include "isac_idl/isac.h"

namespace isac::twin {

// The JSON text of `state`, equal to dds::to_json(state).dump().
std::string state_json_text(const isac::msg::ScenarioState& state);

}  // namespace isac::twin
