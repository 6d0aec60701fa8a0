// The learned policy as an isac-agent backend: one policy::UavGroupActor over the served
// UAVs (one row each: its LSTM state, cleared in reset, and a generator seeded
// agent_seed(seed, episode, uav), exactly as the in-process BatchActor seeds them), so an
// agent's UAVs are decided by one forward per step (act_batch).
#include <memory>
#include <stdexcept>

#include "agents/policy/policy.hpp"
#include "agents/uav/policy_backend.hpp"

namespace isac::uav {

namespace {

class CheckpointBackend : public PolicyBackend {
 public:
  CheckpointBackend(const std::string& checkpoint, const sim::Model& model, policy::ActionMode actions)
      : checkpoint_(checkpoint),
        policy_(policy::Policy::load(checkpoint)),
        group_(policy_, model.num_uavs, policy::PowerMode::kLearned, model.num_message_slots) {
    policy_.check_compatible(model);
    group_.set_action_mode(actions);
  }
  std::string name() const override { return checkpoint_; }
  void reset(const std::vector<int>& uav_ids, uint64_t episode, uint64_t seed) override {
    for (int id : uav_ids) group_.reset(seed, episode, id);
  }
  void act(int uav_id, std::span<const float> observation, std::span<const float> adapted,
           UavDecision& decision) override {
    std::vector<UavDecision> one;
    act_batch(std::span<const int>(&uav_id, 1), observation, adapted, one);
    decision = std::move(one[0]);
  }
  void act_batch(std::span<const int> uav_ids, std::span<const float> observations, std::span<const float> adapted,
                 std::vector<UavDecision>& decisions) override {
    group_.act(uav_ids, observations.data(), adapted.data(), decided_);
    decisions.resize(uav_ids.size());
    for (size_t i = 0; i < uav_ids.size(); ++i) {
      decisions[i].move = decided_[i].move;
      decisions[i].power = decided_[i].power;
      decisions[i].message.assign(decided_[i].message.begin(), decided_[i].message.end());
    }
  }

 private:
  std::string checkpoint_;
  policy::Policy policy_;
  policy::UavGroupActor group_;
  std::vector<policy::UavDecision> decided_;
};

}  // namespace

std::unique_ptr<PolicyBackend> make_checkpoint_backend(const std::string& checkpoint, const sim::Model& model,
                                                       const std::string& actions) {
  return std::make_unique<CheckpointBackend>(checkpoint, model, policy::parse_action_mode(actions));
}

}  // namespace isac::uav
