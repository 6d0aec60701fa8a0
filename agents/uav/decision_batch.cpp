#include "agents/uav/decision_batch.hpp"

namespace isac::uav {

bool DecisionBatch::overtaken_by(const dds::WireStep& at) const {
  if (count_ == 0) return false;
  if (at.run_id != at_.run_id) return true;
  return at.episode != at_.episode ? at.episode > at_.episode : at.step > at_.step;
}

bool DecisionBatch::behind(const dds::WireStep& at) const {
  if (count_ == 0 || at.run_id != at_.run_id) return false;
  return at.episode != at_.episode ? at.episode < at_.episode : at.step < at_.step;
}

DecisionBatch::Slot* DecisionBatch::enter(int uav, const dds::WireStep& at, bool batched) {
  Slot& slot = slots_[uav];
  if (slot.present) return nullptr;
  slot.present = true;
  at_ = at;
  batched_ = batched;
  ++count_;
  return &slot;
}

void DecisionBatch::remove(int uav) {
  auto it = slots_.find(uav);
  if (it == slots_.end() || !it->second.present) return;
  it->second.present = false;
  --count_;
}

void DecisionBatch::take(std::vector<int>& ids, std::vector<float>& observations, std::vector<float>& adapted) {
  ids.clear();
  observations.clear();
  adapted.clear();
  for (auto& [uav, slot] : slots_) {
    if (!slot.present) continue;
    ids.push_back(uav);
    observations.insert(observations.end(), slot.observation.begin(), slot.observation.end());
    adapted.insert(adapted.end(), slot.adapted.begin(), slot.adapted.end());
    slot.present = false;
  }
  count_ = 0;
}

}  // namespace isac::uav
