#include "services/dds/counters.hpp"

namespace isac::dds {

using isac::msg::TwinCounters;

const std::array<TwinCounterField, 21> kTwinCounterFields = {{
    {"steps", [](TwinCounters& c) -> uint64_t& { return c.steps(); }, "Lockstep steps taken."},
    {"episodes", [](TwinCounters& c) -> uint64_t& { return c.episodes(); }, "Episodes finished."},
    {"missed_actions", [](TwinCounters& c) -> uint64_t& { return c.missed_actions(); },
     "UAV-steps hovered silent because the agent's action missed the deadline."},
    {"missing_messages", [](TwinCounters& c) -> uint64_t& { return c.missing_messages(); },
     "UAV-steps whose action asked to transmit but whose message missed the deadline (sent nothing)."},
    {"accepted_actions", [](TwinCounters& c) -> uint64_t& { return c.accepted_actions(); },
     "Actions accepted for the open step."},
    {"accepted_messages", [](TwinCounters& c) -> uint64_t& { return c.accepted_messages(); },
     "Messages accepted for the open step."},
    {"rejected_actions", [](TwinCounters& c) -> uint64_t& { return c.rejected_actions(); },
     "Malformed actions (unknown UAV id, out-of-range index)."},
    {"rejected_messages", [](TwinCounters& c) -> uint64_t& { return c.rejected_messages(); },
     "Malformed messages (unknown UAV id, wrong length, NaN or infinite values)."},
    {"stale_actions", [](TwinCounters& c) -> uint64_t& { return c.stale_actions(); },
     "Well-formed actions for another run, episode or step, or duplicates."},
    {"stale_messages", [](TwinCounters& c) -> uint64_t& { return c.stale_messages(); },
     "Well-formed messages for another run, episode or step, or duplicates."},
    {"resent_observations", [](TwinCounters& c) -> uint64_t& { return c.resent_observations(); },
     "Observations written again to UAVs still silent resend_ms into a step's wait."},
    {"incompatible_qos", [](TwinCounters& c) -> uint64_t& { return c.incompatible_qos(); },
     "Offered or requested incompatible QoS events."},
    {"samples_lost", [](TwinCounters& c) -> uint64_t& { return c.samples_lost(); }, "DDS samples lost."},
    {"samples_rejected", [](TwinCounters& c) -> uint64_t& { return c.samples_rejected(); }, "DDS samples rejected."},
    {"received_actions", [](TwinCounters& c) -> uint64_t& { return c.received_actions(); },
     "Valid action samples taken (= accepted + rejected + stale)."},
    {"received_messages", [](TwinCounters& c) -> uint64_t& { return c.received_messages(); },
     "Valid message samples taken (= accepted + rejected + stale)."},
    {"superseded_actions", [](TwinCounters& c) -> uint64_t& { return c.superseded_actions(); },
     "Actions a writer wrote after its first received one that never arrived (sequence-number gaps)."},
    {"superseded_messages", [](TwinCounters& c) -> uint64_t& { return c.superseded_messages(); },
     "Messages a writer wrote after its first received one that never arrived (sequence-number gaps)."},
    {"foreign_twins", [](TwinCounters& c) -> uint64_t& { return c.foreign_twins(); },
     "Other twins' runs seen on this domain while running."},
    {"second_writers", [](TwinCounters& c) -> uint64_t& { return c.second_writers(); },
     "Agents found answering a UAV that another agent already answers (told to drop it; the first is kept)."},
    {"refusing_agents", [](TwinCounters& c) -> uint64_t& { return c.refusing_agents(); },
     "Agents that refused the run (isac/agent_status), each counted once."},
}};

}  // namespace isac::dds
