// PolicyControl: the checkpoints a twin knows and the policy of its live swarm, as the HTTP
// API sees them (GET /api/v1/checkpoints, POST /api/v1/policy). Checkpoints come from the
// models folder and the store's folder only; a reference to anything else is refused. The
// twin implements it (services/twin/twin_policy); the API's tests implement a fake.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "services/api/twin_control.hpp"

namespace isac::api {

// One checkpoint file the twin can activate.
struct CheckpointInfo {
  // How POST /api/v1/policy names it: "models/paper.pt", "jobs/3", "data/<path>".
  std::string id;
  // The file.
  std::string path;
  uint64_t bytes = 0;
  // Last modification, UTC ISO 8601.
  std::string modified;
  // SHA-256 of the bytes (hex).
  std::string sha256;
  // The training job that wrote it, when one did.
  std::optional<int64_t> job_id;
  // Whether it is the live swarm's policy (offered to the agents).
  bool active = false;
};

// An accepted activation.
struct PolicyActivation {
  // The checkpoint's id and SHA-256.
  std::string checkpoint, sha256;
  // The run and the first episode it plays.
  uint64_t run_id = 0;
  uint32_t from_episode = 0;
};

// The checkpoints and the live policy.
class PolicyControl {
 public:
  virtual ~PolicyControl() = default;
  // Every checkpoint under the models folder and the store's folder, by id.
  virtual std::vector<CheckpointInfo> checkpoints() const = 0;
  // Activates checkpoint `reference` (an id of checkpoints(), or a path inside one of the two
  // folders) for the live swarm from the next episode. Throws sim::ConfigError naming
  // "checkpoint" for a reference outside the folders (400), StoreNotFound-like
  // std::out_of_range for one that does not exist (404); a Refusal (409) when the checkpoint
  // does not fit the scenario (naming each size that differs) or no run is live.
  virtual std::variant<PolicyActivation, Refusal> activate(const std::string& reference) = 0;
};

}  // namespace isac::api
