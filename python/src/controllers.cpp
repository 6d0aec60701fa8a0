#include "python/src/controllers.hpp"

#include <stdexcept>

namespace isac::python {

const std::vector<uint8_t>& EpisodeTracker::update(const int64_t* episodes, int num_envs) {
  const bool fresh = static_cast<int>(last_.size()) != num_envs;
  if (fresh) last_.assign(num_envs, -1);
  started_.assign(num_envs, 0);
  for (int e = 0; e < num_envs; ++e) {
    if (fresh || last_[e] != episodes[e]) started_[e] = 1;
    last_[e] = episodes[e];
  }
  return started_;
}

ScriptedSwarm::ScriptedSwarm(const std::string& name, const sim::Model& model, int num_envs)
    : name_(name), num_envs_(num_envs), num_uavs_(model.num_uavs), obs_size_(model.obs_size) {
  if (num_envs < 1) throw std::invalid_argument("num_envs must be >= 1");
  for (int i = 0; i < num_envs * model.num_uavs; ++i) rows_.push_back(scripted::make_scripted_policy(name, model));
}

void ScriptedSwarm::act(const float* obs, const int64_t* episodes, uint64_t seed, int32_t* move, int32_t* power) {
  const auto& started = tracker_.update(episodes, num_envs_);
  for (int e = 0; e < num_envs_; ++e) {
    if (!started[e]) continue;
    for (int m = 0; m < num_uavs_; ++m) {
      rows_[static_cast<size_t>(e) * num_uavs_ + m]->reset(
          m, sim::agent_seed(seed, static_cast<uint64_t>(episodes[e]), static_cast<uint64_t>(m)));
    }
  }
  for (size_t row = 0; row < rows_.size(); ++row) {
    const scripted::Decision d = rows_[row]->act(obs + row * obs_size_);
    move[row] = d.move;
    power[row] = d.power;
  }
}

EpisodeRecorder::EpisodeRecorder(int count, double discount)
    : running_(count, sim::EpisodeAccumulator(discount)), done_(count, 0), results_(count) {
  if (count < 1) throw std::invalid_argument("episodes must be >= 1");
}

void EpisodeRecorder::record(const VectorEnv& env) {
  const StepInfo& info = env.info();
  for (int e = 0; e < env.num_envs(); ++e) {
    const int64_t episode = info.episode[e];
    if (episode >= static_cast<int64_t>(results_.size()) || done_[episode]) continue;
    running_[episode].add(info.metrics[e]);
    if (info.done[e]) {
      results_[episode] = running_[episode].result();
      done_[episode] = 1;
      ++finished_;
    }
  }
}

std::string EpisodeRecorder::summary(const std::string& policy) const {
  if (!complete()) throw std::logic_error("EpisodeRecorder::summary: episodes still running");
  return sim::summarize_episodes(policy, results_).dump();
}

}  // namespace isac::python
