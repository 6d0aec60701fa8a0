// Answers: the twin's per-UAV table of the answers to the open step. Each UAV answers with
// an action and, when the action transmits, a message; the table takes both kinds through
// one path (record), knows when every UAV is complete, and turns the table into the
// world model's actions: a UAV without an action hovers silent; one whose transmitting
// action came without its message keeps its move and stays silent.
#pragma once

#include <cstdint>
#include <vector>

#include "isac_idl/isac.h"
#include "services/sim/world.hpp"

namespace isac::twin {

// The UAVs that fell short of a full answer in one step.
struct AnswerGaps {
  // UAVs without an action (they hover silent).
  int missed_actions = 0;
  // UAVs whose action transmits but whose message did not come (they stay silent).
  int missing_messages = 0;
};

// What recording a sample did.
enum class Recorded {
  // First answer of its kind for its UAV this step.
  kAccepted,
  // Accepted, and with it every UAV's answer is complete.
  kCompletedAll,
  // The UAV already answered with this kind this step.
  kDuplicate,
};

// The answers of every UAV to the open step.
class AnswerTable {
 public:
  // An empty table for `num_uavs` UAVs sending messages of `message_size` values.
  AnswerTable(int num_uavs, int message_size);

  // Forgets every answer (a new step opens).
  void clear();
  // Records a checked action (uav_id in range) or message (sender in range, message_size values).
  Recorded record(const isac::msg::Action& action);
  Recorded record(const isac::msg::Message& message);
  // Whether every UAV has a complete answer (an action, and a message when it transmits).
  bool all_complete() const { return complete_count_ == static_cast<int>(slots_.size()); }
  // Whether UAV `uav` has an action.
  bool has_action(int uav) const { return slots_[uav].has_action; }
  // Writes the answers into environment 0 of `actions` and whether each UAV `answered`
  // (has an action); returns who fell short.
  AnswerGaps apply(sim::BatchActions& actions, std::vector<uint8_t>& answered) const;

 private:
  // One UAV's answer to the open step.
  struct Slot {
    bool has_action = false, has_message = false;
    int move = sim::kHoverMove, power = sim::kSilentPower;
    std::vector<float> message;
    bool complete() const { return has_action && (power == sim::kSilentPower || has_message); }
  };
  // Counts `slot` as complete when recording made it so; what the recording did.
  Recorded note_progress(const Slot& slot, bool was_complete);

  std::vector<Slot> slots_;
  int message_size_ = 0;
  int complete_count_ = 0;
};

}  // namespace isac::twin
