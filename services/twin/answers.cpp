#include "services/twin/answers.hpp"

#include <algorithm>

namespace isac::twin {

AnswerTable::AnswerTable(int num_uavs, int message_size)
    : slots_(num_uavs), services_(num_uavs), message_size_(message_size) {
  for (auto& s : slots_) s.message.assign(message_size, 0.0f);
}

void AnswerTable::clear() {
  complete_count_ = 0;
  for (auto& s : slots_) {
    s.has_action = s.has_message = false;
    s.move = sim::kHoverMove;
    s.power = sim::kSilentPower;
  }
  for (auto& v : services_) v.answered_by = {};
}

Claim AnswerTable::claim(int uav, const AgentId& agent, AnswerKind kind) {
  Service& v = services_[uav];
  Claim c;
  if (std::find(v.dropped.begin(), v.dropped.end(), agent) != v.dropped.end()) return c;
  if (!v.first) v.first = agent;
  c.first = *v.first;
  std::optional<AgentId>& by = v.answered_by[static_cast<size_t>(kind)];
  if (agent == *v.first) {
    c.accept = true;
    if (by && *by != agent) {
      // Another agent answered first this step: this answer replaces its, and it is dropped
      // (reported once: it may have stood in with both kinds of answer).
      c.replace = true;
      if (std::find(v.dropped.begin(), v.dropped.end(), *by) == v.dropped.end()) {
        c.dropped = *by;
        v.dropped.push_back(*by);
      }
    }
    by = agent;
    return c;
  }
  if (by) {
    // The first agent (or one standing in) answered this step already: two agents serve it.
    c.dropped = agent;
    v.dropped.push_back(agent);
    return c;
  }
  // The first agent is silent this step (gone, or its participant reopened): stand in.
  c.accept = true;
  by = agent;
  return c;
}

Recorded AnswerTable::record(const isac::msg::Action& action, bool replace) {
  Slot& s = slots_[action.uav_id()];
  if (s.has_action && !replace) return Recorded::kDuplicate;
  const bool was_complete = s.complete();
  s.has_action = true;
  s.move = action.move();
  s.power = action.power_index();
  return note_progress(s, was_complete);
}

Recorded AnswerTable::record(const isac::msg::Message& message, bool replace) {
  Slot& s = slots_[message.sender()];
  if (s.has_message && !replace) return Recorded::kDuplicate;
  const bool was_complete = s.complete();
  s.has_message = true;
  std::copy(message.values().begin(), message.values().end(), s.message.begin());
  return note_progress(s, was_complete);
}

Recorded AnswerTable::note_progress(const Slot& slot, bool was_complete) {
  if (was_complete && !slot.complete()) --complete_count_;  // a replaced action now transmits
  if (was_complete || !slot.complete()) return Recorded::kAccepted;
  return ++complete_count_ == static_cast<int>(slots_.size()) ? Recorded::kCompletedAll : Recorded::kAccepted;
}

AnswerGaps AnswerTable::apply(sim::BatchActions& actions, std::vector<uint8_t>& answered) const {
  AnswerGaps gaps;
  const long s = message_size_;
  for (size_t m = 0; m < slots_.size(); ++m) {
    const Slot& slot = slots_[m];
    answered[m] = slot.has_action;
    auto message = actions.message.begin() + static_cast<long>(m) * s;
    if (!slot.has_action) {
      ++gaps.missed_actions;
      actions.move[m] = sim::kHoverMove;
      actions.power[m] = sim::kSilentPower;
      std::fill(message, message + s, 0.0f);
      continue;
    }
    actions.move[m] = slot.move;
    actions.power[m] = slot.power;
    if (slot.power != sim::kSilentPower && !slot.has_message) {
      ++gaps.missing_messages;
      actions.power[m] = sim::kSilentPower;
    }
    std::copy(slot.message.begin(), slot.message.end(), message);
  }
  return gaps;
}

}  // namespace isac::twin
