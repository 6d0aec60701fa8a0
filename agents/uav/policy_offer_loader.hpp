// Policy offer loader: turns an isac/policy offer (a checkpoint's bytes and SHA-256, from the
// twin) into a policy backend an agent can switch to: it checks the SHA-256, writes the bytes
// to a private file (TMPDIR/isac-agent-<pid>/<sha256>.pt, removed once read), builds the
// scenario's model and the backend, and says why when it cannot (digest mismatch, not a
// checkpoint, does not fit).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "agents/uav/policy_backend.hpp"
#include "isac_idl/isac.h"
#include "services/sim/world.hpp"

namespace isac::uav {

// A loaded offer, ready to play from its episode on.
struct LoadedPolicyOffer {
  // The run and the first episode it plays, its name and SHA-256.
  uint64_t run_id = 0;
  uint32_t from_episode = 0;
  std::string name, sha256;
  // The scenario's model (the backend refers to it) and the backend.
  std::unique_ptr<sim::Model> model;
  std::unique_ptr<PolicyBackend> backend;
};

// Loads `offer` for the scenario `model` (copied); throws std::runtime_error saying why it
// cannot be played ("policy offer NAME: SHA-256 of the bytes is X, the offer says Y", ...).
// The policy takes its actions as `actions` says (the agent's --actions).
std::unique_ptr<LoadedPolicyOffer> load_policy_offer(const isac::msg::PolicyOffer& offer, const sim::Model& model,
                                                     const std::string& actions = "sampled");

}  // namespace isac::uav
