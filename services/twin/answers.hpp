// Answers: the twin's per-UAV table of the answers to the open step. Each UAV answers with
// an action and, when the action transmits, a message; the table takes both kinds through
// one path (record), knows when every UAV is complete, and turns the table into the
// world model's actions: a UAV without an action hovers silent; one whose transmitting
// action came without its message keeps its move and stays silent. It also knows which agent
// serves each UAV (claim): the first agent to answer a UAV keeps it for the run; another agent
// found answering the same step of that UAV is dropped, and its answers are refused.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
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

// An agent: the GUID prefix of the participant that wrote an answer.
using AgentId = std::array<uint8_t, 12>;

// The kinds of answer, each claimed on its own (an agent's action and message writers differ).
enum class AnswerKind { kAction, kMessage };

// What claiming an answer found.
struct Claim {
  // Record the answer (it comes from the UAV's agent, or from one standing in for it).
  bool accept = false;
  // Record it over the answer already taken this step (that came from an agent now dropped).
  bool replace = false;
  // The agent dropped now for this UAV (the answer's own, or the one it replaces); the first
  // agent is `first`.
  std::optional<AgentId> dropped;
  AgentId first{};
};

// The answers of every UAV to the open step.
class AnswerTable {
 public:
  // An empty table for `num_uavs` UAVs sending messages of `message_size` values.
  AnswerTable(int num_uavs, int message_size);

  // Forgets every answer (a new step opens); which agent serves each UAV stays.
  void clear();
  // Which agent serves UAV `uav` (in range) given an answer of `kind` from `agent`: the first
  // agent to answer a UAV keeps it; another agent's answers stand in while the first is silent
  // this step, until both answer one step: then the other agent is dropped for the run.
  Claim claim(int uav, const AgentId& agent, AnswerKind kind);
  // Records a checked action (uav_id in range) or message (sender in range, message_size
  // values); `replace` overwrites an answer of the same kind already taken this step.
  Recorded record(const isac::msg::Action& action, bool replace = false);
  Recorded record(const isac::msg::Message& message, bool replace = false);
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

  // Who serves one UAV in the run, and who answered it this step.
  struct Service {
    std::optional<AgentId> first;
    std::vector<AgentId> dropped;
    std::array<std::optional<AgentId>, 2> answered_by;
  };

  std::vector<Slot> slots_;
  std::vector<Service> services_;
  int message_size_ = 0;
  int complete_count_ = 0;
};

}  // namespace isac::twin
