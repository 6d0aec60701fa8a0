// Controllers for the Python package: the scripted baselines acting on a VectorEnv's
// observations (one agents/scripted controller per environment and UAV, each reset with its
// UAV index and sim::agent_seed(seed, episode, uav) when its environment starts an episode,
// as the swarm runner of `isac eval` resets them), and the episode statistics of `isac eval`
// gathered from a VectorEnv's steps. No Torch, no Python.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "agents/scripted/scripted.hpp"
#include "python/src/vector_env.hpp"
#include "services/sim/episode_stats.hpp"

namespace isac::python {

// Which environments start an episode: rows whose episode index differs from the last one
// seen (all of them the first time, or after forget()).
class EpisodeTracker {
 public:
  // Records `episodes` (one per environment) and returns, per environment, 1 when it changed.
  const std::vector<uint8_t>& update(const int64_t* episodes, int num_envs);
  // Treats every environment as new at the next update.
  void forget() { last_.clear(); }

 private:
  // The episode of each environment at the last update, and which ones changed then.
  std::vector<int64_t> last_;
  std::vector<uint8_t> started_;
};

// A scripted swarm (a name of scripted::scripted_policy_names()) for N environments of a model.
class ScriptedSwarm {
 public:
  // The baseline `name` for every UAV of `num_envs` environments of `model`.
  ScriptedSwarm(const std::string& name, const sim::Model& model, int num_envs);
  // The baseline's name.
  const std::string& name() const { return name_; }
  // Decides for every UAV from obs (N x M x obs_size floats); environments whose episode index
  // changed are reset first. Writes N x M moves and power indices.
  void act(const float* obs, const int64_t* episodes, uint64_t seed, int32_t* move, int32_t* power);
  // Every environment starts afresh at the next act().
  void forget() { tracker_.forget(); }

 private:
  // The name, the sizes, one controller per (environment, UAV) row, and the episodes seen.
  std::string name_;
  int num_envs_, num_uavs_, obs_size_;
  std::vector<std::unique_ptr<scripted::ScriptedPolicy>> rows_;
  EpisodeTracker tracker_;
};

// The statistics of episodes 0 .. count - 1 of a VectorEnv's run, gathered step by step.
class EpisodeRecorder {
 public:
  // For episodes 0 .. count - 1 under the config's reward.discount.
  EpisodeRecorder(int count, double discount);
  // Adds the last step of `env` (its StepInfo) to the episodes it played.
  void record(const VectorEnv& env);
  // True once every episode has finished.
  bool complete() const { return finished_ == static_cast<int>(results_.size()); }
  // The summary object of `isac eval --json` under `policy`'s name, as JSON text.
  std::string summary(const std::string& policy) const;

 private:
  // Per episode: its accumulator, whether it has finished, and its result once it has.
  std::vector<sim::EpisodeAccumulator> running_;
  std::vector<uint8_t> done_;
  std::vector<sim::EpisodeResult> results_;
  // Episodes finished.
  int finished_ = 0;
};

}  // namespace isac::python
