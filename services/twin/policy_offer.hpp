// Policy offers: how the twin switches the live swarm to another checkpoint (isac/policy). The
// twin offers a checkpoint's bytes and SHA-256 for the next episode of its run; every agent
// checks and loads it and says so in its AgentStatus (policy_run_id, policy_sha256,
// policy_from_episode); before the episode the twin waits until, for every UAV, an agent with
// that UAV has confirmed and no agent serving it has not (PolicyConfirmations), so the whole
// swarm switches at one episode boundary and a seed still gives the in-process episodes.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "isac_idl/isac.h"

namespace isac::twin {

// A checkpoint for the live swarm: its name as the API gives it, its SHA-256 and bytes.
struct PolicyCheckpoint {
  // "models/paper.pt", "jobs/3", ...
  std::string name;
  // 64 lower-case hex digits of the bytes' SHA-256.
  std::string sha256;
  // The file's bytes.
  std::vector<uint8_t> bytes;
};

// The offer of `checkpoint` to the agents of run `run_id` from episode `from_episode` on.
isac::msg::PolicyOffer make_policy_offer(const PolicyCheckpoint& checkpoint, uint64_t run_id, uint32_t from_episode);

// The last status of every agent, and whether they confirm an offer.
class PolicyConfirmations {
 public:
  // Notes agent `status` (replacing that agent's earlier one).
  void note(const isac::msg::AgentStatus& status);
  // Whether episode `episode` of run `run_id` may start with policy `sha256`: for every UAV
  // 0..num_uavs-1 an agent having it confirmed the policy for the run from that episode or
  // earlier, and no agent serving it in the run has not.
  bool confirmed(uint64_t run_id, const std::string& sha256, uint32_t episode, int num_uavs) const;
  // The UAVs for which that does not hold yet, for the log ("UAV 2 (isac-agent[2] pid 42)").
  std::string unconfirmed(uint64_t run_id, const std::string& sha256, uint32_t episode, int num_uavs) const;

 private:
  // Whether UAV `uav` is ready (see confirmed); `why` says what is missing when not.
  bool uav_ready(uint64_t run_id, const std::string& sha256, uint32_t episode, int uav, std::string* why) const;

  std::map<std::string, isac::msg::AgentStatus> by_agent_;
};

}  // namespace isac::twin
