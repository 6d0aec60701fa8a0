// Swarm runner: plays whole episodes of a scripted swarm on the batched world, episode e
// seeded with episode_world_seed(seed, e) and each UAV's controller with
// agent_seed(seed, e, uav), exactly as the twin and its agents seed them.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"

namespace isac::scripted {

// Called after each finished episode with (episode index, its result).
using EpisodeCallback = std::function<void(int, const sim::EpisodeResult&)>;

// Runs `episodes` episodes of the scripted swarm `policy`, up to `max_envs` at a time.
std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const std::string& policy, int episodes,
                                                      uint64_t seed, int max_envs = 16,
                                                      const EpisodeCallback& on_episode = {});

}  // namespace isac::scripted
