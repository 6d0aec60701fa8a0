// Validate: the twin's checks of what agents send. A sample is rejected when it is malformed
// (unknown UAV id, out-of-range move or power index, wrong message length, NaN or infinite
// values) and stale when it is well formed but not for the step the twin is waiting on
// (another run, episode or step). Pure functions, no DDS: the twin counts and logs each verdict.
#pragma once

#include <cstdint>
#include <string>

#include "isac_idl/isac.h"
#include "services/sim/world.hpp"

namespace isac::twin {

// The step the twin is collecting answers for.
struct StepKey {
  uint64_t run_id = 0;
  uint32_t episode = 0;
  uint32_t step = 0;
};

// What the twin does with a sample.
enum class Verdict { kAccepted, kRejected, kStale };

// A verdict and, unless accepted, why.
struct Check {
  Verdict verdict = Verdict::kAccepted;
  std::string reason;
};

// Checks an action against the model and the open step (`open` false: no step is open).
Check check_action(const sim::Model& model, const isac::msg::Action& action, const StepKey& key, bool open);

// Checks a message against the model and the open step.
Check check_message(const sim::Model& model, const isac::msg::Message& message, const StepKey& key, bool open);

}  // namespace isac::twin
