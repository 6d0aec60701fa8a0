#include "services/twin/validate.hpp"

#include <cmath>

namespace isac::twin {

namespace {

Check rejected(std::string reason) { return {Verdict::kRejected, std::move(reason)}; }

Check staleness(uint64_t run_id, uint32_t episode, uint32_t step, const StepKey& key, bool open) {
  if (run_id != key.run_id) return {Verdict::kStale, "for run " + std::to_string(run_id) + ", not this twin's run"};
  if (!open) return {Verdict::kStale, "no step is open"};
  if (episode != key.episode || step != key.step) {
    return {Verdict::kStale, "for episode " + std::to_string(episode) + " step " + std::to_string(step) +
                                 ", the open step is episode " + std::to_string(key.episode) + " step " +
                                 std::to_string(key.step)};
  }
  return {};
}

// "0..M-1 (the scenario's UAVs)".
std::string uav_range(const sim::Model& model) {
  return "0.." + std::to_string(model.num_uavs - 1) + " (the scenario's UAVs)";
}

}  // namespace

Check check_action(const sim::Model& model, const isac::msg::Action& a, const StepKey& key, bool open) {
  if (a.uav_id() < 0 || a.uav_id() >= model.num_uavs) {
    return rejected("uav_id = " + std::to_string(a.uav_id()) + ": expected " + uav_range(model));
  }
  if (a.move() < 0 || a.move() > sim::kHoverMove) {
    return rejected("UAV " + std::to_string(a.uav_id()) + ": move = " + std::to_string(a.move()) + ": expected 0.." +
                    std::to_string(sim::kHoverMove));
  }
  if (a.power_index() < sim::kSilentPower || a.power_index() >= model.num_powers) {
    return rejected("UAV " + std::to_string(a.uav_id()) + ": power_index = " + std::to_string(a.power_index()) +
                    ": expected " + std::to_string(sim::kSilentPower) + ".." + std::to_string(model.num_powers - 1));
  }
  return staleness(a.run_id(), a.episode(), a.step(), key, open);
}

Check check_message(const sim::Model& model, const isac::msg::Message& m, const StepKey& key, bool open) {
  if (m.sender() < 0 || m.sender() >= model.num_uavs) {
    return rejected("sender = " + std::to_string(m.sender()) + ": expected " + uav_range(model));
  }
  if (static_cast<int>(m.values().size()) != model.message_size) {
    return rejected("UAV " + std::to_string(m.sender()) + ": values size = " + std::to_string(m.values().size()) +
                    ": expected " + std::to_string(model.message_size) + " (message_size)");
  }
  for (size_t i = 0; i < m.values().size(); ++i) {
    if (!std::isfinite(m.values()[i])) {
      return rejected("UAV " + std::to_string(m.sender()) + ": values[" + std::to_string(i) +
                      "] = " + std::to_string(m.values()[i]) + ": expected a finite number");
    }
  }
  return staleness(m.run_id(), m.episode(), m.step(), key, open);
}

}  // namespace isac::twin
