// MAPPO (Yu et al. 2022, "The Surprising Effectiveness of PPO in Cooperative Multi-Agent
// Games"; the defaults of marlbenchmark/on-policy): the parts the trainer's update adds to
// PPO. A centralised critic on the global state (global_state.hpp), value normalisation
// (running mean and std of the returns), the Huber value loss with clipped values, and the
// update itself: GAE from the critic's values, several passes of minibatches of recurrent
// chunks, each chunk replayed from the LSTM states the rollout had at its start. The actor is
// the paper's network and acts alone: the critic is saved beside the checkpoint, never in it,
// so the twin and the agents load a MAPPO checkpoint as any other. Torch header; for the
// trainer's translation units only.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <ATen/core/Generator.h>
#include <torch/torch.h>

#include "agents/policy/network.hpp"
#include "services/sim/world.hpp"
#include "services/train/rollout.hpp"
#include "services/train/train_config.hpp"

namespace isac::train {

// Running mean and variance of value targets, as on-policy's ValueNorm: exponential moving
// averages of the batch mean and mean square with weight beta, debiased by the EMA of 1.
class ValueNormalizer {
 public:
  explicit ValueNormalizer(double beta);
  // Folds a batch of targets into the running statistics.
  void update(const torch::Tensor& targets);
  // (x - mean) / std, and its inverse.
  torch::Tensor normalize(const torch::Tensor& x) const;
  torch::Tensor denormalize(const torch::Tensor& x) const;
  // The debiased mean and standard deviation (variance floored at 1e-2, as the reference).
  double mean() const;
  double stddev() const;
  // The three running sums, for checkpoints.
  torch::Tensor state() const;
  void load_state(const torch::Tensor& state);

 private:
  double beta_;
  double running_mean_ = 0, running_mean_sq_ = 0, debiasing_ = 0;
};

// The centralised critic: LayerNorm of the input, two hidden layers of Linear, ReLU and
// LayerNorm (on-policy's MLPBase with feature normalisation), and a linear value output.
class CriticImpl : public torch::nn::Module {
 public:
  CriticImpl(int64_t input_size, int64_t hidden);
  // Weights from `generator`: orthogonal (gain sqrt 2 hidden, 1 output; zero biases) or
  // torch::nn::Linear's uniform initialisation.
  void init_weights(at::Generator& generator, bool orthogonal);
  // Values [N] of global states x [N, input_size].
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::LayerNorm input_norm_{nullptr}, norm1_{nullptr}, norm2_{nullptr};
  torch::nn::Linear fc1_{nullptr}, fc2_{nullptr}, out_{nullptr};
};
TORCH_MODULE(Critic);

// The Huber loss of errors `e` with threshold `delta` (0.5 e^2 within it, delta (|e| - delta / 2)
// beyond), element-wise.
torch::Tensor huber_loss(const torch::Tensor& e, double delta);

// PPO's clipped surrogate per row, min(ratio A, clip(ratio, 1 - eps, 1 + eps) A).
torch::Tensor clipped_surrogate(const torch::Tensor& ratio, const torch::Tensor& advantage, double eps);

// The actor replayed over chunks of the rollout: for the chunk rows `chunk_rows` (indices
// k * R + r: chunk k of row r), the network's outputs for every step of those chunks, each
// chunk started from the LSTM states the rollout recorded at its first step. `flat_rows`
// receives each output row's index in the rollout's step-major order (t * R + r).
policy::NetOutput replay_chunks(policy::Network& net, const RolloutBuffers& buf, const sim::Model& model,
                                const ChunkLayout& chunks, int steps, const torch::Tensor& chunk_rows,
                                torch::Tensor& flat_rows);

// The losses of one MAPPO update (of its first minibatch pass) and the actor's gradient norm.
struct MappoLosses {
  double policy = 0, value = 0, entropy = 0, total = 0, grad_norm = 0;
};

// MAPPO's learner state beside the actor: the critic, its optimiser and the value normaliser.
class Mappo {
 public:
  // For `tc` (algorithm mappo) on `model` with T = steps and R rows per step; the critic's
  // weights are drawn from `generator` after the actor's.
  Mappo(const TrainConfig& tc, const sim::Model& model, int steps, size_t rows, at::Generator& generator);
  ~Mappo();
  // One update of `net` with `actor_optimizer` on the rollout in `buf` (buf.comm already holds
  // the comm bonus' returns when plan.split_comm()); `update_seed` seeds the minibatch order.
  MappoLosses update(policy::Network& net, torch::optim::Optimizer& actor_optimizer, RolloutBuffers& buf,
                     const Curriculum& plan, double gamma, uint64_t update_seed);
  // The file beside checkpoint `path` that holds this state at epoch `epoch`.
  static std::string state_path(const std::string& checkpoint_path, int epoch);
  // Writes the state atomically to state_path(checkpoint_path, epoch) (before the checkpoint).
  void save(const std::string& checkpoint_path, int epoch) const;
  // Removes the state files of the other epochs of that checkpoint (after the checkpoint is
  // written: a crash in between leaves the state of the checkpoint's epoch in place).
  static void remove_other_states(const std::string& checkpoint_path, int epoch);
  // Reads the state of epoch `epoch`; throws std::runtime_error naming the file.
  void load(const std::string& checkpoint_path, int epoch);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace isac::train
