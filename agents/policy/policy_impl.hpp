// Policy::Impl: the Torch side of a Policy (its network and where it came from). Torch
// header; for the policy and trainer translation units only.
#pragma once

#include <nlohmann/json.hpp>

#include "agents/policy/network.hpp"
#include "agents/policy/policy.hpp"

namespace isac::policy {

// The network, its sizes and the scenario it was trained with.
struct Policy::Impl {
  Network network;
  PolicyConfig config;
  nlohmann::json trained_config;
};

}  // namespace isac::policy
