// Snapshot: evaluates one frozen geometry with no randomness (shadowing 0, RCS as given):
// every sensing triple with its SNR and sensed flag, the Eq. 1 reward, coverage, and every
// ordered inter-UAV link with its SINR and status. Backs `isac snapshot`.
#pragma once

#include <nlohmann/json.hpp>

#include "services/sim/config.hpp"

namespace isac::sim {

// Evaluates a snapshot document (see docs/cli.md) with `defaults` for every parameter the
// document's "params" does not override. Params are named by dotted config key
// ("comm.antenna_gain_dbi", or an older alias such as "comm_antenna_gain_dbi") and validated
// as in a config file. Throws ConfigError naming the offending field for missing fields,
// wrong types, empty arrays, coincident points and unknown params (listing the allowed ones).
nlohmann::json evaluate_snapshot(const nlohmann::json& input, const Config& defaults);

}  // namespace isac::sim
