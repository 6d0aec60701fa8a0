#include "services/twin/answers.hpp"

#include <algorithm>

namespace isac::twin {

AnswerTable::AnswerTable(int num_uavs, int message_size) : slots_(num_uavs), message_size_(message_size) {
  for (auto& s : slots_) s.message.assign(message_size, 0.0f);
}

void AnswerTable::clear() {
  complete_count_ = 0;
  for (auto& s : slots_) {
    s.has_action = s.has_message = false;
    s.move = sim::kHoverMove;
    s.power = sim::kSilentPower;
  }
}

Recorded AnswerTable::record(const isac::msg::Action& action) {
  Slot& s = slots_[action.uav_id()];
  if (s.has_action) return Recorded::kDuplicate;
  const bool was_complete = s.complete();
  s.has_action = true;
  s.move = action.move();
  s.power = action.power_index();
  return note_progress(s, was_complete);
}

Recorded AnswerTable::record(const isac::msg::Message& message) {
  Slot& s = slots_[message.sender()];
  if (s.has_message) return Recorded::kDuplicate;
  const bool was_complete = s.complete();
  s.has_message = true;
  std::copy(message.values().begin(), message.values().end(), s.message.begin());
  return note_progress(s, was_complete);
}

Recorded AnswerTable::note_progress(const Slot& slot, bool was_complete) {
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
