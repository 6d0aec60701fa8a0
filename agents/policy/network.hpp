// Network: the Algorithm 1 LSTM-attention policy as a LibTorch module (Torch header; only
// the policy and trainer translation units include it). Rows are (environment, agent)
// pairs; one call handles every row at once. step() is one time step for acting (caller
// holds torch::InferenceMode); sequence() recomputes a whole rollout with autograd for the
// update, batching everything but the two LSTM recurrences over time. Fresh weights are
// drawn from a generator the caller owns (never Torch's process-wide one), so networks
// built at the same time in several threads get the weights of their seeds.
#pragma once

#include <cstdint>
#include <vector>

#include <ATen/core/Generator.h>
#include <torch/torch.h>

#include "agents/policy/policy_config.hpp"
#include "services/sim/world.hpp"

namespace isac::policy {

// LSTM states of R rows: observation LSTM [R, s] and message LSTM [R * slots, s].
struct LstmStates {
  torch::Tensor obs_h, obs_c, msg_h, msg_c;
};

// Outputs for N rows: head logits [N, 8 + P + 1] (moves, powers, value), message [N, s].
struct NetOutput {
  torch::Tensor logits, message;
};

// The shared-parameter network of Algorithm 1.
class NetworkImpl : public torch::nn::Module {
 public:
  // The layers for `config`; their weights are placeholders until init_weights() or a
  // checkpoint's load.
  explicit NetworkImpl(const PolicyConfig& config);

  // Draws every weight from `generator`: the linear layers as torch::nn::Linear initialises
  // them (U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases), the LSTM matrices as
  // torch.nn.LSTM does (U(-1/sqrt(s), 1/sqrt(s))), then the heads scaled to near-uniform
  // policies and a value near zero.
  void init_weights(at::Generator& generator);
  // MAPPO's initialisation instead: every weight matrix orthogonal (drawn from `generator`),
  // with gain sqrt 2 before a ReLU, 1 for the LSTMs, attention and message, 0.01 for the move
  // and power heads and 1 for the value; every bias zero.
  void init_weights_orthogonal(at::Generator& generator);

  // Zero LSTM states for `rows` rows with `slots` message slots each.
  LstmStates zero_states(int64_t rows, int64_t slots) const;
  // One step for rows: obs [R, input_size] (see write_input_row), adapted [R, slots, s + 2];
  // updates `states`.
  NetOutput step(const torch::Tensor& obs, const torch::Tensor& adapted, LstmStates& states);
  // The same step on raw float buffers, without a Torch operator per layer (what acting
  // uses: at batch 1 the ~30 operator dispatches of step() cost more than the arithmetic).
  // obs [rows][input_size], adapted [rows][slots][s + 2]; the states are updated in place
  // (obs_h, obs_c [rows][s]; msg_h, msg_c [rows * slots][s]); writes logits [rows][8 + P + 1]
  // and message [rows][s]. `scratch` is grown on first use and reused.
  void step_raw(const float* obs, const float* adapted, int rows, int slots, float* obs_h, float* obs_c, float* msg_h,
                float* msg_c, float* logits, float* message, std::vector<float>& scratch) const;
  // A whole rollout: obs [T, R, input_size], adapted [T, R, slots, s + 2]; returns outputs for
  // the T * R rows in time-major order. The LSTMs start from `init` (obs_h, obs_c [R, s];
  // msg_h, msg_c [R * slots, s], taken as data) or from zero states when it is null.
  NetOutput sequence(const torch::Tensor& obs, const torch::Tensor& adapted, const LstmStates* init = nullptr);

  // The sizes it was built with.
  const PolicyConfig& config() const { return config_; }

 private:
  // One LSTM cell step on precomputed input projections `x_proj` [B, 4s].
  void lstm_cell(const torch::Tensor& x_proj, const torch::Tensor& w_hh, torch::Tensor& h, torch::Tensor& c) const;
  // Attention over the tokens, decoder and heads, for N rows: obs_emb [N, s], msg_emb [N, slots, s].
  NetOutput head(const torch::Tensor& obs_emb, const torch::Tensor& msg_emb);

  // Sizes.
  PolicyConfig config_;
  // The single-layer FFNs of the observation and message encoders.
  torch::nn::Linear obs_fc_{nullptr}, msg_fc_{nullptr};
  // LSTM weights: input projection (with bias) and recurrent matrix [4s, s], gates i, f, g, o.
  torch::nn::Linear obs_ih_{nullptr}, msg_ih_{nullptr};
  torch::Tensor obs_hh_, msg_hh_;

  // Attention projections (query from the observation token; keys and values from all tokens).
  torch::nn::Linear attn_q_{nullptr}, attn_k_{nullptr}, attn_v_{nullptr}, attn_out_{nullptr};
  // The 2-layer message decoder.
  torch::nn::Linear dec1_{nullptr}, dec2_{nullptr};
  // Policy and value heads fused in one layer: [8 moves | P powers | 1 value].
  torch::nn::Linear heads_{nullptr};
};
TORCH_MODULE(Network);

// Column of the value inside the fused head output (see head_value_offset).
inline int value_column(const PolicyConfig& c) { return head_value_offset(c.num_powers); }

// Fills the matrix `w` [rows, cols] (under NoGradGuard) with gain x an orthogonal matrix
// (orthonormal rows or columns, whichever are fewer) from normal draws of `generator`, as
// torch.nn.init.orthogonal_ does with Torch's global generator.
void fill_orthogonal(torch::Tensor w, double gain, at::Generator& generator);

// A CPU generator for initial weights, seeded with `seed` (the same stream that
// torch::manual_seed(seed) gives Torch's global generator).
at::Generator make_init_generator(uint64_t seed);

// Builds a network with weights drawn from `generator` (advanced by the draws).
Network make_network(const PolicyConfig& config, at::Generator& generator);
// Builds a network with weights drawn from a fresh generator seeded with `init_seed`.
Network make_network(const PolicyConfig& config, uint64_t init_seed);

}  // namespace isac::policy
