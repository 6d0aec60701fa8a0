// The Algorithm 1 network: layers, initial weights, step, step_raw and sequence.
#include "agents/policy/network.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ATen/CPUGeneratorImpl.h>

#include "agents/policy/gemm.hpp"
#include "agents/policy/kernels.hpp"

namespace isac::policy {

namespace {

// `l` applied to x [..., in] on the Eigen kernels.
torch::Tensor layer(const torch::nn::Linear& l, const torch::Tensor& x) { return fast_linear(x, l->weight, l->bias); }

}  // namespace

NetworkImpl::NetworkImpl(const PolicyConfig& c) : config_(c) {
  const int64_t s = c.message_size;
  obs_fc_ = register_module("obs_fc", torch::nn::Linear(c.input_size(), s));
  obs_ih_ = register_module("obs_lstm_ih", torch::nn::Linear(s, 4 * s));
  obs_hh_ = register_parameter("obs_lstm_hh", torch::empty({4 * s, s}));
  msg_fc_ = register_module("msg_fc", torch::nn::Linear(sim::adapted_size_of(s), s));
  msg_ih_ = register_module("msg_lstm_ih", torch::nn::Linear(s, 4 * s));
  msg_hh_ = register_parameter("msg_lstm_hh", torch::empty({4 * s, s}));
  attn_q_ = register_module("attn_q", torch::nn::Linear(s, s));
  attn_k_ = register_module("attn_k", torch::nn::Linear(s, s));
  attn_v_ = register_module("attn_v", torch::nn::Linear(s, s));
  attn_out_ = register_module("attn_out", torch::nn::Linear(s, s));
  dec1_ = register_module("dec1", torch::nn::Linear(s, c.decoder_hidden));
  dec2_ = register_module("dec2", torch::nn::Linear(c.decoder_hidden, s));
  heads_ = register_module("heads", torch::nn::Linear(s, head_width(c.num_powers)));
}

void NetworkImpl::init_weights(at::Generator& generator) {
  torch::NoGradGuard no_grad;
  // torch::nn::Linear's reset_parameters() as LibTorch 1.13 computes it (kaiming_uniform_
  // with a = sqrt(5), fan in; the bias U(-1/sqrt(fan_in), 1/sqrt(fan_in))), the same draws in
  // the same order: a seed gives the weights torch::manual_seed(seed) and construction gave.
  const double gain = std::sqrt(2.0 / (1 + std::pow(std::sqrt(5.0), 2)));
  for (torch::nn::Linear* l :
       {&obs_fc_, &obs_ih_, &msg_fc_, &msg_ih_, &attn_q_, &attn_k_, &attn_v_, &attn_out_, &dec1_, &dec2_, &heads_}) {
    const int64_t fan_in = (*l)->weight.size(1);
    const double weight_bound = std::sqrt(3.0) * (gain / std::sqrt(fan_in));
    (*l)->weight.uniform_(-weight_bound, weight_bound, generator);
    const double bias_bound = 1 / std::sqrt(fan_in);
    (*l)->bias.uniform_(-bias_bound, bias_bound, generator);
  }
  // LSTM weights as torch.nn.LSTM initialises them: U(-1/sqrt(s), 1/sqrt(s)).
  const double k = 1.0 / std::sqrt(static_cast<double>(config_.message_size));
  for (auto* l : {&obs_ih_, &msg_ih_}) {
    (*l)->weight.uniform_(-k, k, generator);
    (*l)->bias.uniform_(-k, k, generator);
  }
  obs_hh_.uniform_(-k, k, generator);
  msg_hh_.uniform_(-k, k, generator);
  // Small heads: near-uniform initial policies and a value near zero.
  heads_->weight.mul_(0.01);
  heads_->bias.zero_();
}

void fill_orthogonal(torch::Tensor w, double gain, at::Generator& generator) {
  const int64_t rows = w.size(0), cols = w.size(1);
  torch::Tensor a = torch::empty({rows, cols});
  a.normal_(0, 1, generator);
  const bool wide = rows < cols;
  if (wide) a = a.t();
  auto [q, r] = torch::linalg_qr(a);
  q = q * torch::sign(torch::diagonal(r));
  if (wide) q = q.t();
  w.copy_(q * gain);
}

void NetworkImpl::init_weights_orthogonal(at::Generator& generator) {
  torch::NoGradGuard no_grad;
  const double relu_gain = std::sqrt(2.0);
  const std::pair<torch::nn::Linear*, double> layers[] = {
      {&obs_fc_, relu_gain}, {&obs_ih_, 1.0}, {&msg_fc_, relu_gain}, {&msg_ih_, 1.0},     {&attn_q_, 1.0},
      {&attn_k_, 1.0},       {&attn_v_, 1.0}, {&attn_out_, 1.0},     {&dec1_, relu_gain}, {&dec2_, 1.0}};
  for (const auto& [l, gain] : layers) {
    fill_orthogonal((*l)->weight, gain, generator);
    (*l)->bias.zero_();
  }
  fill_orthogonal(obs_hh_, 1.0, generator);
  fill_orthogonal(msg_hh_, 1.0, generator);
  // The fused heads: the move and power rows are the policy's outputs (gain 0.01), the last
  // row the value (gain 1).
  fill_orthogonal(heads_->weight, 1.0, generator);
  const int64_t value_row = value_column(config_);
  heads_->weight.narrow(0, 0, value_row).mul_(0.01);
  heads_->bias.zero_();
}

LstmStates NetworkImpl::zero_states(int64_t rows, int64_t slots) const {
  const int64_t s = config_.message_size;
  return {torch::zeros({rows, s}), torch::zeros({rows, s}), torch::zeros({rows * slots, s}),
          torch::zeros({rows * slots, s})};
}

void NetworkImpl::lstm_cell(const torch::Tensor& x_proj, const torch::Tensor& w_hh, torch::Tensor& h,
                            torch::Tensor& c) const {
  // Acting path only (no autograd): one raw step on fresh buffers.
  const int b = static_cast<int>(h.size(0)), s = static_cast<int>(h.size(1));
  torch::Tensor gates = x_proj.contiguous().clone(), c_new = torch::empty({b, s}), tc = torch::empty({b, s}),
                h_new = torch::empty({b, s});
  const torch::Tensor hc = h.contiguous(), cc = c.contiguous(), w = w_hh.contiguous();
  lstm_step_raw(gates.data_ptr<float>(), w.data_ptr<float>(), hc.data_ptr<float>(), cc.data_ptr<float>(),
                c_new.data_ptr<float>(), tc.data_ptr<float>(), h_new.data_ptr<float>(), b, s);
  h = h_new;
  c = c_new;
}

NetOutput NetworkImpl::head(const torch::Tensor& obs_emb, const torch::Tensor& msg_emb) {
  const int64_t n = obs_emb.size(0), s = config_.message_size, heads = config_.num_heads, d = s / heads;
  const torch::Tensor tokens =
      msg_emb.size(1) > 0 ? torch::cat({obs_emb.unsqueeze(1), msg_emb}, 1) : obs_emb.unsqueeze(1);  // [N, L, s]
  const int64_t l = tokens.size(1);
  // One query (the observation token) against the L tokens, per head; with L <= 7 and
  // d = s / H small, broadcast products beat batched matrix products.
  const torch::Tensor q = layer(attn_q_, obs_emb).view({n, 1, heads, d});
  const torch::Tensor k = layer(attn_k_, tokens).view({n, l, heads, d});
  const torch::Tensor v = layer(attn_v_, tokens).view({n, l, heads, d});
  const torch::Tensor scores = (q * k).sum(3) * (1.0 / std::sqrt(static_cast<double>(d)));  // [N, L, H]
  const torch::Tensor w = torch::softmax(scores, 1);
  const torch::Tensor attended = layer(attn_out_, (w.unsqueeze(3) * v).sum(1).reshape({n, s}));
  const torch::Tensor message = layer(dec2_, torch::relu(layer(dec1_, attended)));
  return {layer(heads_, message), message};
}

NetOutput NetworkImpl::step(const torch::Tensor& obs, const torch::Tensor& adapted, LstmStates& st) {
  const int64_t rows = obs.size(0), slots = adapted.size(1), s = config_.message_size;
  lstm_cell(layer(obs_ih_, torch::relu(layer(obs_fc_, obs))), obs_hh_, st.obs_h, st.obs_c);
  torch::Tensor msg_emb;
  if (slots > 0) {
    lstm_cell(layer(msg_ih_, torch::relu(layer(msg_fc_, adapted.reshape({rows * slots, sim::adapted_size_of(s)})))),
              msg_hh_, st.msg_h, st.msg_c);
    msg_emb = st.msg_h.view({rows, slots, s});
  } else {
    msg_emb = torch::zeros({rows, 0, s});
  }
  return head(st.obs_h, msg_emb);
}

void NetworkImpl::step_raw(const float* obs, const float* adapted, int rows, int slots, float* obs_h, float* obs_c,
                           float* msg_h, float* msg_c, float* logits, float* message,
                           std::vector<float>& scratch) const {
  const int s = config_.message_size, heads = config_.num_heads, d = s / heads, tokens = slots + 1;
  const auto out_of = [](const torch::nn::Linear& l) { return static_cast<int>(l->weight.size(0)); };
  const auto lin = [](const torch::nn::Linear& l, const float* x, int m, float* y) {
    gemm_abt(x, l->weight.data_ptr<float>(), l->bias.data_ptr<float>(), y, m, static_cast<int>(l->weight.size(0)),
             static_cast<int>(l->weight.size(1)));
  };
  const auto relu = [](float* x, size_t n) {
    for (size_t i = 0; i < n; ++i) x[i] = x[i] > 0.0f ? x[i] : 0.0f;
  };
  const size_t r = static_cast<size_t>(rows), rs = r * static_cast<size_t>(slots), rt = r * tokens;
  const size_t sizes[] = {r * out_of(obs_fc_),
                          r * 4 * s,
                          r * s,
                          rs * out_of(msg_fc_),
                          rs * 4 * s,
                          rs * s,
                          rt * s,
                          r * s,
                          rt * s,
                          rt * s,
                          r * s,
                          r * s,
                          r * out_of(dec1_),
                          static_cast<size_t>(tokens)};
  size_t total = 0;
  for (size_t n : sizes) total += n;
  if (scratch.size() < total) scratch.resize(total);
  float* next = scratch.data();
  const auto take = [&](size_t n) {
    float* p = next;
    next += n;
    return p;
  };
  float *obs_hidden = take(sizes[0]), *obs_gates = take(sizes[1]), *obs_tc = take(sizes[2]);
  float *msg_hidden = take(sizes[3]), *msg_gates = take(sizes[4]), *msg_tc = take(sizes[5]);
  float *token = take(sizes[6]), *q = take(sizes[7]), *k = take(sizes[8]), *v = take(sizes[9]);
  float *mixed = take(sizes[10]), *attended = take(sizes[11]), *dec_hidden = take(sizes[12]);
  float* weight = take(sizes[13]);
  // Encoders: FFN -> ReLU -> LSTM cell (states updated in place: the cell reads each value
  // before it writes it).
  lin(obs_fc_, obs, rows, obs_hidden);
  relu(obs_hidden, sizes[0]);
  lin(obs_ih_, obs_hidden, rows, obs_gates);
  lstm_step_raw(obs_gates, obs_hh_.data_ptr<float>(), obs_h, obs_c, obs_c, obs_tc, obs_h, rows, s);
  if (slots > 0) {
    lin(msg_fc_, adapted, rows * slots, msg_hidden);
    relu(msg_hidden, sizes[3]);
    lin(msg_ih_, msg_hidden, rows * slots, msg_gates);
    lstm_step_raw(msg_gates, msg_hh_.data_ptr<float>(), msg_h, msg_c, msg_c, msg_tc, msg_h, rows * slots, s);
  }
  // Tokens [rows][obs, msg_1..msg_slots][s]; one query (the observation token) per head.
  for (size_t row = 0; row < r; ++row) {
    std::copy(obs_h + row * s, obs_h + (row + 1) * s, token + row * tokens * s);
    std::copy(msg_h + row * slots * s, msg_h + (row + 1) * slots * s, token + (row * tokens + 1) * s);
  }
  lin(attn_q_, obs_h, rows, q);
  lin(attn_k_, token, rows * tokens, k);
  lin(attn_v_, token, rows * tokens, v);
  const float scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(d)));
  for (size_t row = 0; row < r; ++row) {
    for (int h = 0; h < heads; ++h) {
      const float* qh = q + row * s + h * d;
      float top = -std::numeric_limits<float>::infinity();
      for (int l = 0; l < tokens; ++l) {
        const float* kh = k + (row * tokens + l) * s + h * d;
        float dot = 0.0f;
        for (int j = 0; j < d; ++j) dot += qh[j] * kh[j];
        weight[l] = dot * scale;
        top = std::max(top, weight[l]);
      }
      float sum = 0.0f;
      for (int l = 0; l < tokens; ++l) sum += (weight[l] = std::exp(weight[l] - top));
      float* out = mixed + row * s + h * d;
      std::fill(out, out + d, 0.0f);
      for (int l = 0; l < tokens; ++l) {
        const float w = weight[l] / sum;
        const float* vh = v + (row * tokens + l) * s + h * d;
        for (int j = 0; j < d; ++j) out[j] += w * vh[j];
      }
    }
  }
  lin(attn_out_, mixed, rows, attended);
  lin(dec1_, attended, rows, dec_hidden);
  relu(dec_hidden, sizes[12]);
  lin(dec2_, dec_hidden, rows, message);
  lin(heads_, message, rows, logits);
}

NetOutput NetworkImpl::sequence(const torch::Tensor& obs, const torch::Tensor& adapted, const LstmStates* init) {
  const int64_t t_len = obs.size(0), rows = obs.size(1), slots = adapted.size(2), s = config_.message_size;
  // Everything that does not depend on the recurrence runs once over all T * R rows.
  const auto unroll = [&](const torch::Tensor& x_proj, const torch::Tensor& w_hh, int64_t batch,
                          const torch::Tensor& h0, const torch::Tensor& c0) {
    return lstm_sequence(x_proj.view({t_len, batch, 4 * s}), w_hh, h0, c0);  // [T, batch, s]
  };
  const torch::Tensor none;
  const torch::Tensor obs_emb =
      unroll(layer(obs_ih_, torch::relu(layer(obs_fc_, obs.reshape({t_len * rows, config_.input_size()})))), obs_hh_,
             rows, init ? init->obs_h : none, init ? init->obs_c : none)
          .view({t_len * rows, s});
  torch::Tensor msg_emb;
  if (slots > 0) {
    msg_emb =
        unroll(layer(msg_ih_,
                     torch::relu(layer(msg_fc_, adapted.reshape({t_len * rows * slots, sim::adapted_size_of(s)})))),
               msg_hh_, rows * slots, init ? init->msg_h : none, init ? init->msg_c : none)
            .view({t_len * rows, slots, s});
  } else {
    msg_emb = torch::zeros({t_len * rows, 0, s});
  }
  return head(obs_emb, msg_emb);
}

at::Generator make_init_generator(uint64_t seed) { return at::make_generator<at::CPUGeneratorImpl>(seed); }

Network make_network(const PolicyConfig& config, at::Generator& generator) {
  Network net(config);
  net->init_weights(generator);
  return net;
}

Network make_network(const PolicyConfig& config, uint64_t init_seed) {
  at::Generator generator = make_init_generator(init_seed);
  return make_network(config, generator);
}

}  // namespace isac::policy
