#include "agents/uav/policy_backend.hpp"

#include <map>
#include <stdexcept>

#include "agents/scripted/scripted.hpp"
#ifdef ISAC_AGENT_WITH_POLICY
#include "agents/policy/policy.hpp"
#endif

namespace isac::uav {

void PolicyBackend::act_batch(std::span<const int> uav_ids, std::span<const float> observations,
                              std::span<const float> adapted, std::vector<UavDecision>& decisions) {
  const size_t n = uav_ids.size();
  decisions.resize(n);
  if (n == 0) return;
  const size_t obs_size = observations.size() / n, adapted_size = adapted.size() / n;
  for (size_t i = 0; i < n; ++i) {
    act(uav_ids[i], observations.subspan(i * obs_size, obs_size), adapted.subspan(i * adapted_size, adapted_size),
        decisions[i]);
  }
}

namespace {

// The scripted baselines: one controller per UAV, seeded per episode like the in-process runner.
class ScriptedBackend : public PolicyBackend {
 public:
  ScriptedBackend(std::string policy, const sim::Model& model) : policy_(std::move(policy)), model_(model) {
    scripted::make_scripted_policy(policy_, model_);  // validates the name now
  }
  std::string name() const override { return policy_; }
  void reset(const std::vector<int>& uav_ids, uint64_t episode, uint64_t seed) override {
    for (int id : uav_ids) {
      auto& p = controllers_[id];
      if (!p) p = scripted::make_scripted_policy(policy_, model_);
      p->reset(id, sim::agent_seed(seed, episode, static_cast<uint64_t>(id)));
    }
  }
  void act(int uav_id, std::span<const float> observation, std::span<const float>, UavDecision& d) override {
    auto it = controllers_.find(uav_id);
    if (it == controllers_.end()) throw std::logic_error("act before reset for UAV " + std::to_string(uav_id));
    const scripted::Decision s = it->second->act(observation.data());
    d.move = s.move;
    d.power = s.power;
    // The scripted swarms send the zero message (what run_scripted_episodes sends).
    d.message.assign(model_.message_size, 0.0f);
  }

 private:
  std::string policy_;
  const sim::Model& model_;
  std::map<int, std::unique_ptr<scripted::ScriptedPolicy>> controllers_;
};

}  // namespace

void validate_backend_spec(const BackendSpec& spec) {
  if (!spec.checkpoint.empty()) {
#ifndef ISAC_AGENT_WITH_POLICY
    throw std::invalid_argument(
        "--checkpoint needs the learned policy library (agents/policy), which this "
        "build of isac-agent does not have; use --policy " +
        scripted::scripted_policy_choices());
#else
    // Load once up front, so that a bad file fails before the agent waits for a twin.
    try {
      policy::Policy::load(spec.checkpoint);
    } catch (const std::exception& e) {
      throw std::invalid_argument("--checkpoint = " + spec.checkpoint + ": " + e.what());
    }
#endif
    return;
  }
  if (scripted::is_scripted_policy(spec.policy)) return;
  throw std::invalid_argument("policy = \"" + spec.policy + "\": expected " + scripted::scripted_policy_list());
}

std::unique_ptr<PolicyBackend> make_policy_backend(const BackendSpec& spec, const sim::Model& model) {
  validate_backend_spec(spec);
#ifdef ISAC_AGENT_WITH_POLICY
  if (!spec.checkpoint.empty()) return make_checkpoint_backend(spec.checkpoint, model, spec.actions);
#endif
  return std::make_unique<ScriptedBackend>(spec.policy, model);
}

}  // namespace isac::uav
