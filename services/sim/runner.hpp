// Episode runner: plays whole episodes of a swarm on the batched world, up to max_envs at a
// time, episode e seeded with episode_world_seed(seed, e), exactly as the twin and its agents
// seed them. One runner for every controller: the scripted swarms (agents/scripted) and the
// learned policy (agents/policy) each implement BatchController and look down to it here.
// World model only: no Torch, no DDS, no HTTP.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"

namespace isac::sim {

// Called after each finished episode with (episode index, its result).
using EpisodeCallback = std::function<void(int, const EpisodeResult&)>;

// What the runner asks of a swarm controller for a batch of environments.
class BatchController {
 public:
  virtual ~BatchController() = default;
  // Starts episode `episode` (of the run seeded `seed`) in environment slot `env`.
  virtual void reset_env(int env, uint64_t seed, uint64_t episode) = 0;
  // Writes actions.move, actions.power (and actions.message if it sends messages) for every
  // UAV of every environment of the batch from `state`.
  virtual void act(const BatchState& state, BatchActions& actions) = 0;
};

// Makes a controller for a batch of `num_envs` environments.
using ControllerFactory = std::function<std::unique_ptr<BatchController>(int num_envs)>;

// Runs `episodes` episodes in waves of min(max_envs, episodes) environments, the controller
// made once for that width. Idle slots of the last wave replay the wave's first episode and
// are not counted (so every wave has the same width). Results in episode order.
std::vector<EpisodeResult> run_batched_episodes(const Model& model, const ControllerFactory& make_controller,
                                                int episodes, uint64_t seed, int max_envs = 16,
                                                const EpisodeCallback& on_episode = {});

}  // namespace isac::sim
