// Whole episodes of the learned swarm on the one batched runner (services/sim/runner.hpp), the
// BatchActor as its controller. No Torch.
#include <memory>

#include "agents/policy/policy.hpp"
#include "services/sim/runner.hpp"

namespace isac::policy {

namespace {

// A BatchActor as the runner's controller of the whole batch.
class LearnedBatch : public sim::BatchController {
 public:
  LearnedBatch(const Policy& policy, const sim::Model& model, int num_envs, CommMode comm, PowerMode power,
               ActionMode actions)
      : actor_(policy, model, num_envs, comm, power) {
    actor_.set_action_mode(actions);
  }
  void reset_env(int env, uint64_t seed, uint64_t episode) override { actor_.reset_env(env, seed, episode); }
  void act(const sim::BatchState& state, sim::BatchActions& actions) override { actor_.act(state, actions); }

 private:
  BatchActor actor_;
};

}  // namespace

std::vector<sim::EpisodeResult> run_policy_episodes(const sim::Model& model, const Policy& policy, CommMode comm,
                                                    PowerMode power, int episodes, uint64_t seed, int max_envs,
                                                    const EpisodeCallback& on_episode, ActionMode actions) {
  return sim::run_batched_episodes(
      model,
      [&](int num_envs) { return std::make_unique<LearnedBatch>(policy, model, num_envs, comm, power, actions); },
      episodes, seed, max_envs, on_episode);
}

}  // namespace isac::policy
