#include "services/twin/policy_offer.hpp"

#include <algorithm>

namespace isac::twin {

isac::msg::PolicyOffer make_policy_offer(const PolicyCheckpoint& checkpoint, uint64_t run_id, uint32_t from_episode) {
  isac::msg::PolicyOffer offer;
  offer.run_id(run_id);
  offer.from_episode(from_episode);
  offer.name(checkpoint.name);
  offer.sha256(checkpoint.sha256);
  offer.bytes(checkpoint.bytes);
  return offer;
}

void PolicyConfirmations::note(const isac::msg::AgentStatus& status) { by_agent_[status.agent()] = status; }

namespace {

bool has(const std::vector<int32_t>& ids, int uav) { return std::find(ids.begin(), ids.end(), uav) != ids.end(); }

}  // namespace

bool PolicyConfirmations::uav_ready(uint64_t run_id, const std::string& sha256, uint32_t episode, int uav,
                                    std::string* why) const {
  bool confirmed = false;
  for (const auto& [agent, s] : by_agent_) {
    const bool confirms =
        s.policy_run_id() == run_id && s.policy_sha256() == sha256 && s.policy_from_episode() <= episode;
    const bool serves = s.run_id() == run_id && s.state() == isac::msg::AGENT_SERVING && has(s.uav_ids(), uav);
    if (serves && !confirms) {
      if (why) *why = "UAV " + std::to_string(uav) + " (" + agent + " has not loaded it)";
      return false;
    }
    if (confirms && (has(s.uav_ids(), uav) || has(s.unserved_uav_ids(), uav))) confirmed = true;
  }
  if (!confirmed && why) *why = "UAV " + std::to_string(uav) + " (no agent has confirmed it)";
  return confirmed;
}

bool PolicyConfirmations::confirmed(uint64_t run_id, const std::string& sha256, uint32_t episode, int num_uavs) const {
  for (int uav = 0; uav < num_uavs; ++uav) {
    if (!uav_ready(run_id, sha256, episode, uav, nullptr)) return false;
  }
  return true;
}

std::string PolicyConfirmations::unconfirmed(uint64_t run_id, const std::string& sha256, uint32_t episode,
                                             int num_uavs) const {
  std::string text;
  for (int uav = 0; uav < num_uavs; ++uav) {
    std::string why;
    if (!uav_ready(run_id, sha256, episode, uav, &why)) text += (text.empty() ? "" : ", ") + why;
  }
  return text;
}

}  // namespace isac::twin
