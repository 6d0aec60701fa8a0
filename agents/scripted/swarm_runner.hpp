// Scripted swarm runner: whole episodes of the scripted swarms on the one episode runner
// (services/sim/runner.hpp, which the learned policy uses too), each UAV's controller reset
// with agent_seed(seed, e, uav), exactly as the twin and its agents seed them. No Torch.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "agents/scripted/scripted.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/runner.hpp"
#include "services/sim/world.hpp"

namespace isac::scripted {

// Makes one UAV's controller (agents/scripted/scripted.hpp).
using PolicyFactory = std::function<std::unique_ptr<ScriptedPolicy>()>;

// Runs `episodes` episodes of a swarm whose every UAV gets a controller from `make_policy`,
// reset with its UAV index and agent seed, up to `max_envs` at a time.
std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const PolicyFactory& make_policy,
                                                      int episodes, uint64_t seed, int max_envs = 16,
                                                      const sim::EpisodeCallback& on_episode = {});

// Runs `episodes` episodes of the scripted swarm `policy`, up to `max_envs` at a time.
std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const std::string& policy, int episodes,
                                                      uint64_t seed, int max_envs = 16,
                                                      const sim::EpisodeCallback& on_episode = {});

}  // namespace isac::scripted
