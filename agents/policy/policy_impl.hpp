// Policy::Impl: the Torch side of a Policy (its network and where it came from), and fresh
// weights drawn from a caller's generator. Torch header; for the policy and trainer
// translation units only.
#pragma once

#include <string>

#include <ATen/core/Generator.h>
#include <nlohmann/json.hpp>

#include "agents/policy/network.hpp"
#include "agents/policy/policy.hpp"

namespace isac::policy {

// The network, its sizes, the scenario it was trained with and the checkpoint it was read
// from (empty when fresh).
struct Policy::Impl {
  Network network;
  PolicyConfig config;
  nlohmann::json trained_config;
  std::string source;
};

// Fresh weights for `config`'s scenario and policy section, drawn from `generator` (the
// trainer's own, whose state its checkpoints keep).
Policy make_fresh_policy(const sim::Config& config, at::Generator& generator);

}  // namespace isac::policy
