// Policy backend: what decides for the UAVs an isac-agent serves, behind one interface so that
// the learned policy (agents/policy, LibTorch) plugs in beside the scripted baselines. A
// backend sees exactly what the in-process world model gives a policy: the UAV's observation
// (Model::obs_size floats) and its adapted messages in the world's layout, M-1 slots of
// message_size values followed by status and sender index (sim::BatchState::adapted); an
// agent serving several UAVs hands them over together (act_batch), one call per step.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "services/sim/world.hpp"

namespace isac::uav {

// One UAV's decision at one step.
struct UavDecision {
  // Move in [0, 8] (8 = hover).
  int move = sim::kHoverMove;
  // Power index in [-1, P) (-1 = silent).
  int power = sim::kSilentPower;
  // The message it transmits: message_size finite values.
  std::vector<float> message;
};

// Decides for the UAVs of one agent process.
class PolicyBackend {
 public:
  virtual ~PolicyBackend() = default;
  // Name for logs, e.g. "greedy" or the checkpoint path.
  virtual std::string name() const = 0;
  // Starts episode `episode` of a run seeded with `seed` for `uav_ids`: each UAV's generator
  // is seeded with sim::agent_seed(seed, episode, uav) and its recurrent state cleared.
  virtual void reset(const std::vector<int>& uav_ids, uint64_t episode, uint64_t seed) = 0;
  // Decides for `uav_id` (reset before) from its observation and adapted messages.
  virtual void act(int uav_id, std::span<const float> observation, std::span<const float> adapted,
                   UavDecision& decision) = 0;
  // Decides for the distinct UAVs `uav_ids` (each reset before) at once: uav_ids[i]'s
  // observation is the i-th obs_size block of `observations`, its adapted messages the i-th
  // block of `adapted` (num_message_slots slots each); writes decisions[i]. The default calls
  // act() per UAV (the scripted backends); the learned one runs one forward over them.
  virtual void act_batch(std::span<const int> uav_ids, std::span<const float> observations,
                         std::span<const float> adapted, std::vector<UavDecision>& decisions);
};

// Which backend to build.
struct BackendSpec {
  // Scripted policy: a name of scripted::scripted_policy_names() (when no checkpoint is given).
  std::string policy;
  // Checkpoint of the learned policy; needs the policy library (see make_policy_backend).
  std::string checkpoint;
  // How the learned policy takes its actions: "sampled" (the default) or "argmax".
  std::string actions = "sampled";
};

// Builds a backend for `model` (which must outlive it). Throws std::invalid_argument for an
// unknown policy, and for a checkpoint while this build has no policy library.
// A checkpoint is served by agents/uav/checkpoint_backend.cpp (LibTorch builds).
std::unique_ptr<PolicyBackend> make_policy_backend(const BackendSpec& spec, const sim::Model& model);

// Checks a spec without a model (unknown policy name, checkpoint without the policy library);
// throws std::invalid_argument like make_policy_backend.
void validate_backend_spec(const BackendSpec& spec);

#ifdef ISAC_AGENT_WITH_POLICY
// The learned policy from a checkpoint (agents/uav/checkpoint_backend.cpp).
std::unique_ptr<PolicyBackend> make_checkpoint_backend(const std::string& checkpoint, const sim::Model& model,
                                                       const std::string& actions = "sampled");
#endif

}  // namespace isac::uav
