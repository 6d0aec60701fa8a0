// TwinPolicy: the checkpoints of a twin and the activation of one for its live swarm (the HTTP
// API's PolicyControl). Checkpoints are the *.pt files under the models folder (ids
// "models/<path>") and the data folder (a training job's "jobs/<id>", else "data/<path>");
// references that resolve outside both folders are refused. Activating one asks `isac
// checkpoint FILE --json` (a child process: the twin has no LibTorch) for its network sizes,
// refuses it when they differ from the scenario's (naming each), and otherwise offers its
// bytes and SHA-256 to the agents on isac/policy through TwinApi.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <variant>
#include <vector>

#include "services/api/policy_control.hpp"
#include "services/twin/twin_api.hpp"

namespace isac::twin {

// Where a TwinPolicy finds checkpoints and the inspector.
struct TwinPolicyOptions {
  // The models folder (isac-twin --models, default "models").
  std::filesystem::path models_dir = "models";
  // The store's data folder (isac-twin --data).
  std::filesystem::path data_dir = "runs/twin";
  // The `isac` program (checkpoint inspection; jobs::default_isac_program()).
  std::string isac_program;
};

class TwinPolicy : public api::PolicyControl {
 public:
  // `api` outlives this object.
  TwinPolicy(TwinApi& api, TwinPolicyOptions options);

  std::vector<api::CheckpointInfo> checkpoints() const override;
  std::variant<api::PolicyActivation, api::Refusal> activate(const std::string& reference) override;

  // Called with every accepted activation before it is offered (a store keeps it); a throw
  // fails the POST, so no 2xx names an unrecorded activation.
  void set_recorder(std::function<void(const api::PolicyActivation&, const std::string& path)> recorder);
  // The checkpoint `reference` names, read whole, when it is still in the folders with SHA-256
  // `sha256` (what a restarted twin offers again); else null with `why` saying what changed.
  std::shared_ptr<const PolicyCheckpoint> reload(const std::string& reference, const std::string& sha256,
                                                 std::string& why) const;

  // The file a reference names, confined to the two folders; throws sim::ConfigError naming
  // "checkpoint" when it lies outside them, std::out_of_range when it does not exist.
  std::filesystem::path resolve(const std::string& reference) const;
  // The id of a checkpoint file inside the folders.
  std::string id_of(const std::filesystem::path& file) const;

 private:
  // A file's SHA-256, cached by path, size and modification time.
  std::string sha256_of(const std::filesystem::path& file) const;

  // The file read whole as a checkpoint named by its id, with its SHA-256.
  std::shared_ptr<PolicyCheckpoint> read_checkpoint(const std::filesystem::path& file) const;

  TwinApi& api_;
  const TwinPolicyOptions options_;
  std::function<void(const api::PolicyActivation&, const std::string&)> recorder_;
  mutable std::mutex mu_;
  // SHA-256 cache: path -> (size, mtime ticks, digest).
  mutable std::map<std::string, std::tuple<uintmax_t, int64_t, std::string>> digests_;
};

}  // namespace isac::twin
