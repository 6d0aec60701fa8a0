// The scripted teacher of train.imitation (no Torch): one controller per (environment, UAV)
// row, its labels (move and power) per (step, environment, UAV) taken on whatever state the
// swarm is in, the moves flown while it flies (behaviour cloning, with train.imitation_noise)
// and how often the flown moves agree with its labels. The trainer owns the schedule (which
// epochs imitate, which fly the teacher) and the loss.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "agents/scripted/scripted.hpp"
#include "services/sim/rng.hpp"
#include "services/sim/world.hpp"
#include "services/train/train_config.hpp"

namespace isac::train {

// The teacher of a batch of `num_envs` environments of `steps` steps (train.imitation not none).
class Teacher {
 public:
  Teacher(const TrainConfig& config, const sim::Model& model, int num_envs, int steps);
  // Starts episode `episode` of the run seeded `seed` in environment `env`: every UAV's
  // controller, and the generator of the noise (seeded per episode: resume-safe).
  void reset_env(int env, uint64_t seed, uint64_t episode);
  // Labels step t of rows [row0, row1) (env × M + uav) from their observations in `state`.
  void label(int t, size_t row0, size_t row1, const sim::BatchState& state);
  // Behaviour cloning: writes the moves flown at step t by rows [row0, row1) into
  // actions.move: the label, or with probability imitation_noise a uniformly random move.
  void fly(int t, size_t row0, size_t row1, sim::BatchActions& actions);
  // The labels, [step][env][uav] (moves in [0, 8), power levels in [0, P)).
  const std::vector<int64_t>& moves() const { return moves_; }
  const std::vector<int64_t>& powers() const { return powers_; }
  // The share of `flown` ([step][env][uav] moves) equal to the labels.
  double agreement(const std::vector<int64_t>& flown) const;

 private:
  // UAVs per environment and rows per step.
  int num_uavs_;
  size_t rows_;
  // Obs floats per row and the noise probability.
  int obs_size_;
  double noise_;
  std::vector<std::unique_ptr<scripted::ScriptedPolicy>> controllers_;
  std::vector<int64_t> moves_, powers_;
  // Per environment: the noise draws.
  std::vector<sim::Rng> noise_rngs_;
};

}  // namespace isac::train
