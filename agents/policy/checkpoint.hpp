// Checkpoint: the file a training run writes and every policy user reads: the meta object
// (scenario JSON under "config", the policy sizes under "policy", the trainer's counters),
// the network weights, the optimiser state and the state of the generator that drew the
// initial weights. Written atomically (tmp file, then rename). Reading names the file and
// the field in every error ("FILE: policy.obs_size missing"). Torch header; for the policy
// and trainer translation units only.
#pragma once

#include <cstdint>
#include <string>

#include <ATen/core/Generator.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "agents/policy/network.hpp"
#include "agents/policy/policy_config.hpp"

namespace isac::policy {

// The integer `key` of the object `object`, the meta section `section` of checkpoint `file`
// ("meta" for the top level), from `min` to `max`; throws std::runtime_error
// "FILE: SECTION.KEY missing" or "FILE: SECTION.KEY = VALUE: expected an integer from MIN"
// (" to MAX" added when MAX is below the largest int).
uint64_t checkpoint_integer(const nlohmann::json& object, const std::string& file, const std::string& section,
                            const char* key, uint64_t min, uint64_t max);

// Writes a checkpoint: `meta` (must hold "config", the scenario JSON; "format" and "policy"
// are added), the network, the optimiser state when given and the initial-weight generator's
// state when given.
void save_checkpoint(const std::string& path, const nlohmann::json& meta, Network& network,
                     torch::optim::Optimizer* optimizer, const at::Generator* init_generator = nullptr);

// Writes `data` to `path` through `path`.tmp and a rename (parent folders created); on failure
// removes the .tmp and throws std::runtime_error "PATH: cannot write WHAT (why)".
void write_file_atomically(const std::string& path, const std::string& data, const std::string& what);

// An opened checkpoint.
class CheckpointReader {
 public:
  // Reads `path`; throws std::runtime_error naming it when unreadable or not a checkpoint.
  explicit CheckpointReader(const std::string& path);
  // The file it was read from.
  const std::string& path() const { return path_; }
  // The meta object written by save_checkpoint.
  const nlohmann::json& meta() const { return meta_; }
  // Policy config stored in the checkpoint; throws std::runtime_error naming the file and
  // the policy field that is missing or not what is expected.
  PolicyConfig policy_config() const;
  // A network with the stored weights; throws std::runtime_error naming the file when the
  // weights do not fit the stored sizes.
  Network load_network() const;
  // Restores the optimiser state; false when the checkpoint holds none.
  bool load_optimizer(torch::optim::Optimizer& optimizer) const;
  // Restores the initial-weight generator's state; false when the checkpoint holds none
  // (checkpoints written before the generator was the trainer's own).
  bool load_init_generator(at::Generator& generator) const;

 private:
  // The file, its archive and its meta object.
  std::string path_;
  mutable torch::serialize::InputArchive archive_;
  nlohmann::json meta_;
};

}  // namespace isac::policy
