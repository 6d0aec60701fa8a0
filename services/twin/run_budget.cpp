#include "services/twin/run_budget.hpp"

#include "services/api/twin_control.hpp"
#include "services/sim/memory_budget.hpp"
#include "services/sim/world.hpp"

namespace isac::twin {

namespace {

// The fit of the twin's peak resident memory over M (bytes): a + b M + c M^2.
constexpr double kBaseBytes = 28.4e6, kBytesPerUav = 3.5026e6, kBytesPerUavPair = 1131.0;

}  // namespace

double state_bytes(const sim::Model& model) { return 2807.0 + 177.2 * model.num_targets; }

double twin_run_bytes(const sim::Model& model) {
  const double m = model.num_uavs;
  return kBaseBytes + kBytesPerUav * m + kBytesPerUavPair * m * m + sim::batch_state_bytes(model, 1);
}

void check_twin_run_fits(const sim::Model& model) {
  if (state_bytes(model) > kMaxStateBytes) {
    throw api::ScenarioTooLarge("targets.count = " + std::to_string(model.num_targets) +
                                ": every state would be about " + sim::format_bytes(state_bytes(model)) +
                                ", over the " + sim::format_bytes(kMaxStateBytes) +
                                " one answer or stream event may carry");
  }
  const double need = twin_run_bytes(model);
  const sim::MemoryLimit limit = sim::memory_limit();
  if (need <= limit.bytes) return;
  throw api::ScenarioTooLarge("uav.count = " + std::to_string(model.num_uavs) + ": a twin run needs about " +
                              sim::format_bytes(need) + " (DDS endpoints, samples and histories of " +
                              std::to_string(model.num_uavs) + " UAVs, and the world's arrays); this process may use " +
                              sim::format_bytes(limit.bytes) + " (" + limit.source + ")");
}

}  // namespace isac::twin
