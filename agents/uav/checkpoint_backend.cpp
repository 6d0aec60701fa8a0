// The learned policy as an isac-agent backend: one policy::UavActor (batch 1, no autograd)
// per served UAV, each with its own LSTM state and a generator seeded agent_seed(seed,
// episode, uav), exactly as the in-process BatchActor seeds them.
#include <map>
#include <memory>
#include <stdexcept>

#include "agents/policy/policy.hpp"
#include "agents/uav/policy_backend.hpp"

namespace isac::uav {

namespace {

class CheckpointBackend : public PolicyBackend {
 public:
  CheckpointBackend(const std::string& checkpoint, const sim::Model& model)
      : checkpoint_(checkpoint), model_(model), policy_(policy::Policy::load(checkpoint)) {
    policy_.check_compatible(model);
  }
  std::string name() const override { return checkpoint_; }
  void reset(const std::vector<int>& uav_ids, uint64_t episode, uint64_t seed) override {
    for (int id : uav_ids) {
      auto& actor = actors_[id];
      if (!actor) actor = std::make_unique<policy::UavActor>(policy_, model_.num_uavs);
      actor->reset(seed, episode, id);
    }
  }
  void act(int uav_id, std::span<const float> observation, std::span<const float> adapted,
           UavDecision& decision) override {
    auto it = actors_.find(uav_id);
    if (it == actors_.end()) throw std::logic_error("act before reset for UAV " + std::to_string(uav_id));
    const policy::UavDecision d = it->second->act(observation.data(), adapted.data());
    decision.move = d.move;
    decision.power = d.power;
    decision.message = d.message;
  }

 private:
  std::string checkpoint_;
  const sim::Model& model_;
  policy::Policy policy_;
  std::map<int, std::unique_ptr<policy::UavActor>> actors_;
};

}  // namespace

std::unique_ptr<PolicyBackend> make_checkpoint_backend(const std::string& checkpoint, const sim::Model& model) {
  return std::make_unique<CheckpointBackend>(checkpoint, model);
}

}  // namespace isac::uav
