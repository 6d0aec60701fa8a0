// Swarm runner: plays whole episodes of a swarm on the batched world, up to max_envs at a
// time, episode e seeded with episode_world_seed(seed, e) and each UAV's controller with
// agent_seed(seed, e, uav), exactly as the twin and its agents seed them. One runner for
// every controller: the scripted swarms here and the learned policy (agents/policy), each
// through the BatchController interface. No Torch.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "agents/scripted/scripted.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"

namespace isac::scripted {

// Called after each finished episode with (episode index, its result).
using EpisodeCallback = std::function<void(int, const sim::EpisodeResult&)>;

// What the runner asks of a swarm controller for a batch of environments.
class BatchController {
 public:
  virtual ~BatchController() = default;
  // Starts episode `episode` (of the run seeded `seed`) in environment slot `env`.
  virtual void reset_env(int env, uint64_t seed, uint64_t episode) = 0;
  // Writes actions.move, actions.power (and actions.message if it sends messages) for every
  // UAV of every environment of the batch from `state`.
  virtual void act(const sim::BatchState& state, sim::BatchActions& actions) = 0;
};

// Makes a controller for a batch of `num_envs` environments.
using ControllerFactory = std::function<std::unique_ptr<BatchController>(int num_envs)>;

// Runs `episodes` episodes in waves of min(max_envs, episodes) environments, the controller
// made once for that width. Idle slots of the last wave replay the wave's first episode and
// are not counted (so every wave has the same width). Results in episode order.
std::vector<sim::EpisodeResult> run_batched_episodes(const sim::Model& model, const ControllerFactory& make_controller,
                                                     int episodes, uint64_t seed, int max_envs = 16,
                                                     const EpisodeCallback& on_episode = {});

// Makes one UAV's controller (agents/scripted/scripted.hpp).
using PolicyFactory = std::function<std::unique_ptr<ScriptedPolicy>()>;

// Runs `episodes` episodes of a swarm whose every UAV gets a controller from `make_policy`,
// reset with its UAV index and agent seed, up to `max_envs` at a time.
std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const PolicyFactory& make_policy,
                                                      int episodes, uint64_t seed, int max_envs = 16,
                                                      const EpisodeCallback& on_episode = {});

// Runs `episodes` episodes of the scripted swarm `policy`, up to `max_envs` at a time.
std::vector<sim::EpisodeResult> run_scripted_episodes(const sim::Model& model, const std::string& policy, int episodes,
                                                      uint64_t seed, int max_envs = 16,
                                                      const EpisodeCallback& on_episode = {});

}  // namespace isac::scripted
