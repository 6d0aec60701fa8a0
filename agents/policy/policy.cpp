// The Torch translation unit of isac_policy: the network, checkpoints and the actors.
#include "agents/policy/policy.hpp"

#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include <ATen/CPUGeneratorImpl.h>

#include "agents/policy/gemm.hpp"
#include "agents/policy/network.hpp"
#include "agents/policy/policy_impl.hpp"

namespace isac::policy {

namespace {

constexpr int kMoves = sim::kNumMoves;
constexpr const char* kCheckpointFormat = "isac-policy-checkpoint/1";

// y = x w^T + b with the Eigen kernels: x [N, in], w [out, in], b [out].
torch::Tensor gemm_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  const torch::Tensor xc = x.contiguous(), wc = w.contiguous(), bc = b.contiguous();
  const int64_t n = xc.size(0), in = xc.size(1), out = wc.size(0);
  torch::Tensor y = torch::empty({n, out});
  gemm_abt(xc.data_ptr<float>(), wc.data_ptr<float>(), bc.data_ptr<float>(), y.data_ptr<float>(), static_cast<int>(n),
           static_cast<int>(out), static_cast<int>(in));
  return y;
}

// The same product as an autograd function, its backward on the Eigen kernels too.
struct GemmLinear : public torch::autograd::Function<GemmLinear> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& w,
                               const torch::Tensor& b) {
    const torch::Tensor xc = x.contiguous();
    ctx->save_for_backward({xc, w});
    return gemm_linear(xc, w, b);
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor x = saved[0], w = saved[1].contiguous(), dy = grads[0].contiguous();
    const int n = static_cast<int>(x.size(0)), in = static_cast<int>(x.size(1)), out = static_cast<int>(w.size(0));
    torch::Tensor dx, dw = torch::empty({out, in});
    if (ctx->needs_input_grad(0)) {  // not for the first layers, whose inputs are data
      dx = torch::empty({n, in});
      gemm_ab(dy.data_ptr<float>(), w.data_ptr<float>(), dx.data_ptr<float>(), n, in, out);
    }
    gemm_atb(dy.data_ptr<float>(), x.data_ptr<float>(), dw.data_ptr<float>(), out, in, n);
    return {dx, dw, dy.sum(0)};
  }
};

// x [..., in] -> [..., out] through `w` [out, in] and `b` [out].
torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  const torch::Tensor x2 = x.reshape({-1, x.size(-1)});
  torch::Tensor y = torch::GradMode::is_enabled() ? GemmLinear::apply(x2, w, b) : gemm_linear(x2, w, b);
  if (x.dim() == 2) return y;
  std::vector<int64_t> shape(x.sizes().begin(), x.sizes().end());
  shape.back() = w.size(0);
  return y.view(shape);
}

torch::Tensor linear(const torch::nn::Linear& l, const torch::Tensor& x) { return linear(x, l->weight, l->bias); }

// In-place logistic function of n floats (Torch's vectorised kernel).
void sigmoid_inplace(float* x, int64_t n) { torch::from_blob(x, {n}).sigmoid_(); }

// One LSTM step for b rows of size s. On entry `gates` [b, 4s] holds the input projection
// (x W_ih^T + bias); on exit the activations i, f, g, o. Reads h_prev, c_prev [b, s]; writes
// c, tanh(c) and h [b, s]. tanh(x) is computed as 2 sigmoid(2x) - 1.
void lstm_step_raw(float* gates, const float* w_hh, const float* h_prev, const float* c_prev, float* c, float* tc,
                   float* h, int b, int s) {
  gemm_abt_add(h_prev, w_hh, gates, b, 4 * s, s);
  for (int r = 0; r < b; ++r) {
    float* g = gates + static_cast<size_t>(r) * 4 * s + 2 * s;
    for (int j = 0; j < s; ++j) g[j] *= 2.0f;
  }
  sigmoid_inplace(gates, static_cast<int64_t>(b) * 4 * s);
  for (int r = 0; r < b; ++r) {
    float* a = gates + static_cast<size_t>(r) * 4 * s;
    const size_t o = static_cast<size_t>(r) * s;
    for (int j = 0; j < s; ++j) {
      const float g = 2.0f * a[2 * s + j] - 1.0f;
      a[2 * s + j] = g;
      const float cv = a[s + j] * c_prev[o + j] + a[j] * g;
      c[o + j] = cv;
      tc[o + j] = 2.0f * cv;
    }
  }
  sigmoid_inplace(tc, static_cast<int64_t>(b) * s);
  for (int r = 0; r < b; ++r) {
    const float* a = gates + static_cast<size_t>(r) * 4 * s;
    const size_t o = static_cast<size_t>(r) * s;
    for (int j = 0; j < s; ++j) {
      const float t = 2.0f * tc[o + j] - 1.0f;
      tc[o + j] = t;
      h[o + j] = a[3 * s + j] * t;
    }
  }
}

// The LSTM recurrence over a whole sequence from zero states, as one autograd node:
// x_proj [T, B, 4s] (input projections with bias), w_hh [4s, s] -> h [T, B, s]. The backward
// pass is backpropagation through time with the gate gradients of all steps kept, so the
// weight gradient is one product over all T * B rows.
struct LstmSequence : public torch::autograd::Function<LstmSequence> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x_proj,
                               const torch::Tensor& w_hh) {
    const int t_len = static_cast<int>(x_proj.size(0)), b = static_cast<int>(x_proj.size(1));
    const int s = static_cast<int>(w_hh.size(1));
    torch::Tensor act = x_proj.contiguous().clone();
    torch::Tensor c = torch::empty({t_len, b, s}), tc = torch::empty({t_len, b, s}), h = torch::empty({t_len, b, s});
    const torch::Tensor zeros = torch::zeros({b, s}), w = w_hh.contiguous();
    const size_t gate_step = static_cast<size_t>(b) * 4 * s, step = static_cast<size_t>(b) * s;
    for (int t = 0; t < t_len; ++t) {
      const float* h_prev = t > 0 ? h.data_ptr<float>() + (t - 1) * step : zeros.data_ptr<float>();
      const float* c_prev = t > 0 ? c.data_ptr<float>() + (t - 1) * step : zeros.data_ptr<float>();
      lstm_step_raw(act.data_ptr<float>() + t * gate_step, w.data_ptr<float>(), h_prev, c_prev,
                    c.data_ptr<float>() + t * step, tc.data_ptr<float>() + t * step, h.data_ptr<float>() + t * step, b,
                    s);
    }
    ctx->saved_data["act"] = act;
    ctx->saved_data["c"] = c;
    ctx->saved_data["tc"] = tc;
    ctx->saved_data["h"] = h.clone();
    ctx->saved_data["w"] = w;
    return h;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::Tensor act = ctx->saved_data["act"].toTensor(), c = ctx->saved_data["c"].toTensor();
    const torch::Tensor tc = ctx->saved_data["tc"].toTensor(), h = ctx->saved_data["h"].toTensor();
    const torch::Tensor w = ctx->saved_data["w"].toTensor();
    const int t_len = static_cast<int>(act.size(0)), b = static_cast<int>(act.size(1)), s = static_cast<int>(w.size(1));
    const torch::Tensor dh_out = grads[0].defined() ? grads[0].contiguous() : torch::zeros({t_len, b, s});
    torch::Tensor dgates = torch::empty({t_len, b, 4 * s});
    torch::Tensor dh_next = torch::zeros({b, s}), dc_next = torch::zeros({b, s});
    const size_t gate_step = static_cast<size_t>(b) * 4 * s, step = static_cast<size_t>(b) * s;
    float* dhn = dh_next.data_ptr<float>();
    float* dcn = dc_next.data_ptr<float>();
    for (int t = t_len - 1; t >= 0; --t) {
      const float* a = act.data_ptr<float>() + t * gate_step;
      const float* tcv = tc.data_ptr<float>() + t * step;
      const float* cp = t > 0 ? c.data_ptr<float>() + (t - 1) * step : nullptr;
      const float* dh_t = dh_out.data_ptr<float>() + t * step;
      float* dg = dgates.data_ptr<float>() + t * gate_step;
      for (int r = 0; r < b; ++r) {
        const float* ar = a + static_cast<size_t>(r) * 4 * s;
        float* dr = dg + static_cast<size_t>(r) * 4 * s;
        const size_t o = static_cast<size_t>(r) * s;
        for (int j = 0; j < s; ++j) {
          const float i = ar[j], f = ar[s + j], g = ar[2 * s + j], og = ar[3 * s + j], tv = tcv[o + j];
          const float dh = dh_t[o + j] + dhn[o + j];
          const float dc = dcn[o + j] + dh * og * (1.0f - tv * tv);
          const float c_prev = cp != nullptr ? cp[o + j] : 0.0f;
          dr[j] = dc * g * i * (1.0f - i);
          dr[s + j] = dc * c_prev * f * (1.0f - f);
          dr[2 * s + j] = dc * i * (1.0f - g * g);
          dr[3 * s + j] = dh * tv * og * (1.0f - og);
          dcn[o + j] = dc * f;
        }
      }
      if (t > 0) gemm_ab(dg, w.data_ptr<float>(), dhn, b, s, 4 * s);
    }
    // dW = sum_t dgates_t^T h_{t-1}, h_{-1} = 0: one product over the rows of steps 1..T-1.
    torch::Tensor dw = torch::zeros({4 * s, s});
    if (t_len > 1) {
      gemm_atb(dgates.data_ptr<float>() + gate_step, h.data_ptr<float>(), dw.data_ptr<float>(), 4 * s, s,
               (t_len - 1) * b);
    }
    return {dgates, dw};
  }
};

}  // namespace

// ---------------------------------------------------------------------------------------
// Network

NetworkImpl::NetworkImpl(const PolicyConfig& c) : config_(c) {
  const int64_t s = c.message_size;
  obs_fc_ = register_module("obs_fc", torch::nn::Linear(c.input_size(), s));
  obs_ih_ = register_module("obs_lstm_ih", torch::nn::Linear(s, 4 * s));
  obs_hh_ = register_parameter("obs_lstm_hh", torch::empty({4 * s, s}));
  msg_fc_ = register_module("msg_fc", torch::nn::Linear(s + 2, s));
  msg_ih_ = register_module("msg_lstm_ih", torch::nn::Linear(s, 4 * s));
  msg_hh_ = register_parameter("msg_lstm_hh", torch::empty({4 * s, s}));
  attn_q_ = register_module("attn_q", torch::nn::Linear(s, s));
  attn_k_ = register_module("attn_k", torch::nn::Linear(s, s));
  attn_v_ = register_module("attn_v", torch::nn::Linear(s, s));
  attn_out_ = register_module("attn_out", torch::nn::Linear(s, s));
  dec1_ = register_module("dec1", torch::nn::Linear(s, c.decoder_hidden));
  dec2_ = register_module("dec2", torch::nn::Linear(c.decoder_hidden, s));
  heads_ = register_module("heads", torch::nn::Linear(s, kMoves + c.num_powers + 1));
  torch::NoGradGuard no_grad;
  // LSTM weights as torch.nn.LSTM initialises them: U(-1/sqrt(s), 1/sqrt(s)).
  const double k = 1.0 / std::sqrt(static_cast<double>(s));
  for (auto* l : {&obs_ih_, &msg_ih_}) {
    (*l)->weight.uniform_(-k, k);
    (*l)->bias.uniform_(-k, k);
  }
  obs_hh_.uniform_(-k, k);
  msg_hh_.uniform_(-k, k);
  // Small heads: near-uniform initial policies and a value near zero.
  heads_->weight.mul_(0.01);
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
  const torch::Tensor q = linear(attn_q_, obs_emb).view({n, 1, heads, d});
  const torch::Tensor k = linear(attn_k_, tokens).view({n, l, heads, d});
  const torch::Tensor v = linear(attn_v_, tokens).view({n, l, heads, d});
  const torch::Tensor scores = (q * k).sum(3) * (1.0 / std::sqrt(static_cast<double>(d)));  // [N, L, H]
  const torch::Tensor w = torch::softmax(scores, 1);
  const torch::Tensor attended = linear(attn_out_, (w.unsqueeze(3) * v).sum(1).reshape({n, s}));
  const torch::Tensor message = linear(dec2_, torch::relu(linear(dec1_, attended)));
  return {linear(heads_, message), message};
}

NetOutput NetworkImpl::step(const torch::Tensor& obs, const torch::Tensor& adapted, LstmStates& st) {
  const int64_t rows = obs.size(0), slots = adapted.size(1), s = config_.message_size;
  lstm_cell(linear(obs_ih_, torch::relu(linear(obs_fc_, obs))), obs_hh_, st.obs_h, st.obs_c);
  torch::Tensor msg_emb;
  if (slots > 0) {
    lstm_cell(linear(msg_ih_, torch::relu(linear(msg_fc_, adapted.reshape({rows * slots, s + 2})))), msg_hh_, st.msg_h,
              st.msg_c);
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

NetOutput NetworkImpl::sequence(const torch::Tensor& obs, const torch::Tensor& adapted) {
  const int64_t t_len = obs.size(0), rows = obs.size(1), slots = adapted.size(2), s = config_.message_size;
  // Everything that does not depend on the recurrence runs once over all T * R rows.
  const auto unroll = [&](const torch::Tensor& x_proj, const torch::Tensor& w_hh, int64_t batch) {
    return LstmSequence::apply(x_proj.view({t_len, batch, 4 * s}), w_hh);  // [T, batch, s]
  };
  const torch::Tensor obs_emb =
      unroll(linear(obs_ih_, torch::relu(linear(obs_fc_, obs.reshape({t_len * rows, config_.input_size()})))), obs_hh_,
             rows)
          .view({t_len * rows, s});
  torch::Tensor msg_emb;
  if (slots > 0) {
    msg_emb = unroll(linear(msg_ih_, torch::relu(linear(msg_fc_, adapted.reshape({t_len * rows * slots, s + 2})))),
                     msg_hh_, rows * slots)
                  .view({t_len * rows, slots, s});
  } else {
    msg_emb = torch::zeros({t_len * rows, 0, s});
  }
  return head(obs_emb, msg_emb);
}

torch::Tensor lstm_sequence(const torch::Tensor& x_proj, const torch::Tensor& w_hh) {
  return LstmSequence::apply(x_proj, w_hh);
}

torch::Tensor fast_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  return linear(x, w, b);
}

Network make_network(const PolicyConfig& config, uint64_t init_seed) {
  torch::manual_seed(init_seed);
  return Network(config);
}

// ---------------------------------------------------------------------------------------
// Checkpoints

void save_checkpoint(const std::string& path, const nlohmann::json& meta, Network& network,
                     torch::optim::Optimizer* optimizer) {
  nlohmann::json m = meta;
  m["format"] = kCheckpointFormat;
  m["policy"] = policy_config_json(network->config());
  torch::serialize::OutputArchive archive;
  archive.write("meta", c10::IValue(m.dump()));
  torch::serialize::OutputArchive net_archive;
  network->save(net_archive);
  archive.write("network", net_archive);
  if (optimizer != nullptr) {
    torch::serialize::OutputArchive opt_archive;
    optimizer->save(opt_archive);
    archive.write("optimizer", opt_archive);
  }
  archive.write("torch_rng", at::detail::getDefaultCPUGenerator().get_state(), /*is_buffer=*/true);
  const std::filesystem::path final_path(path);
  if (final_path.has_parent_path()) std::filesystem::create_directories(final_path.parent_path());
  const std::string tmp = path + ".tmp";
  archive.save_to(tmp);
  std::filesystem::rename(tmp, final_path);
}

CheckpointReader::CheckpointReader(const std::string& path) : path_(path) {
  if (!std::filesystem::is_regular_file(path)) throw std::runtime_error("checkpoint \"" + path + "\": no such file");
  try {
    archive_.load_from(path);
    c10::IValue meta;
    archive_.read("meta", meta);
    meta_ = nlohmann::json::parse(meta.toStringRef());
  } catch (const std::exception& e) {
    throw std::runtime_error("checkpoint \"" + path + "\": not a readable checkpoint (" +
                             std::string(e.what()).substr(0, 200) + ")");
  }
  if (meta_.value("format", "") != kCheckpointFormat || !meta_.contains("policy") || !meta_.contains("config")) {
    throw std::runtime_error("checkpoint \"" + path + "\": unknown format");
  }
}

PolicyConfig CheckpointReader::policy_config() const {
  const auto& p = meta_.at("policy");
  PolicyConfig c;
  c.obs_size = p.at("obs_size").get<int>();
  c.message_size = p.at("message_size").get<int>();
  c.num_powers = p.at("num_powers").get<int>();
  c.num_uavs = p.at("num_uavs").get<int>();
  c.num_heads = p.at("heads").get<int>();
  c.decoder_hidden = p.at("decoder_hidden").get<int>();
  c.previous_move = p.value("previous_move", false);
  return c;
}

Network CheckpointReader::load_network() const {
  Network net(policy_config());
  torch::serialize::InputArchive net_archive;
  archive_.read("network", net_archive);
  net->load(net_archive);
  return net;
}

bool CheckpointReader::load_optimizer(torch::optim::Optimizer& optimizer) const {
  torch::serialize::InputArchive opt_archive;
  if (!archive_.try_read("optimizer", opt_archive)) return false;
  optimizer.load(opt_archive);
  return true;
}

void CheckpointReader::load_torch_rng() const {
  torch::Tensor state;
  if (archive_.try_read("torch_rng", state, /*is_buffer=*/true)) {
    at::Generator gen = at::detail::getDefaultCPUGenerator();
    gen.set_state(state);
  }
}

// ---------------------------------------------------------------------------------------
// Policy

Policy::Policy(const sim::Config& config, uint64_t init_seed) {
  const PolicyConfig pc = parse_policy_config(config);
  impl_ = std::make_shared<Impl>(Impl{make_network(pc, init_seed), pc, config.source});
}

Policy Policy::load(const std::string& checkpoint_path) {
  CheckpointReader reader(checkpoint_path);
  return Policy(
      std::make_shared<Impl>(Impl{reader.load_network(), reader.policy_config(), reader.meta().at("config")}));
}

const PolicyConfig& Policy::config() const { return impl_->config; }
const nlohmann::json& Policy::trained_config() const { return impl_->trained_config; }

int64_t Policy::num_parameters() const {
  int64_t n = 0;
  for (const auto& p : impl_->network->parameters()) n += p.numel();
  return n;
}

void Policy::check_compatible(const sim::Model& model) const {
  const PolicyConfig& c = impl_->config;
  if (c.obs_size != model.obs_size || c.message_size != model.message_size || c.num_powers != model.num_powers) {
    throw std::invalid_argument("policy was built for observations of " + std::to_string(c.obs_size) +
                                ", messages of " + std::to_string(c.message_size) + " and " +
                                std::to_string(c.num_powers) + " power levels; the scenario has " +
                                std::to_string(model.obs_size) + ", " + std::to_string(model.message_size) + " and " +
                                std::to_string(model.num_powers));
  }
}

void set_torch_threads(int threads) { torch::set_num_threads(threads); }

void keep_freed_memory() {
  // Rollout and update tensors (up to ~50 MB each at 64 environments) are freed and
  // reallocated every update; glibc would otherwise map them fresh each time and the page
  // faults would cost more than the arithmetic (measured: 15,000 vs 7,000 env-steps/s).
  static const bool done = [] {
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    return true;
  }();
  (void)done;
}

// ---------------------------------------------------------------------------------------
// Actors

// Rows of agents with their LSTM states, advanced by one no-autograd forward per step.
struct RowCore {
  RowCore(Network net, int64_t rows, int64_t slots) : net(std::move(net)), rows(rows), slots(slots) {
    torch::InferenceMode guard;
    states = this->net->zero_states(rows, slots);
    previous_move.assign(rows, -1);
    input.assign(static_cast<size_t>(rows) * this->net->config().input_size(), 0.0f);
  }
  // Zeroes rows [first, first + count) (states, and no previous move).
  void reset_rows(int64_t first, int64_t count) {
    torch::InferenceMode guard;
    std::fill(previous_move.begin() + first, previous_move.begin() + first + count, -1);
    states.obs_h.narrow(0, first, count).zero_();
    states.obs_c.narrow(0, first, count).zero_();
    if (slots > 0) {
      states.msg_h.narrow(0, first * slots, count * slots).zero_();
      states.msg_c.narrow(0, first * slots, count * slots).zero_();
    }
  }
  // obs [rows][obs_size], adapted [rows][slots][s + 2] -> logits [rows][8 + P + 1], message [rows][s].
  void forward(const float* obs, const float* adapted, float* logits, float* message) {
    torch::InferenceMode guard;
    const PolicyConfig& c = net->config();
    const int in = c.input_size();
    for (int64_t r = 0; r < rows; ++r) {
      write_input_row(c, obs + r * c.obs_size, previous_move[r], &input[static_cast<size_t>(r) * in]);
    }
    net->step_raw(input.data(), adapted, static_cast<int>(rows), static_cast<int>(slots),
                  states.obs_h.data_ptr<float>(), states.obs_c.data_ptr<float>(),
                  slots > 0 ? states.msg_h.data_ptr<float>() : nullptr,
                  slots > 0 ? states.msg_c.data_ptr<float>() : nullptr, logits, message, scratch);
  }
  Network net;
  int64_t rows, slots;
  LstmStates states;
  // Each row's previous move (-1 at the episode start) and the encoder input of the last step.
  std::vector<int> previous_move;
  std::vector<float> input;
  // Work buffers of NetworkImpl::step_raw.
  std::vector<float> scratch;
};

struct BatchActor::Core : RowCore {
  using RowCore::RowCore;
};
struct UavActor::Core : RowCore {
  using RowCore::RowCore;
};

BatchActor::BatchActor(const Policy& policy, const sim::Model& model, int num_envs, CommMode comm, PowerMode power)
    : num_envs_(num_envs),
      num_uavs_(model.num_uavs),
      slots_(model.num_uavs - 1),
      message_size_(model.message_size),
      num_powers_(model.num_powers),
      obs_size_(model.obs_size),
      comm_(comm),
      power_(power) {
  policy.check_compatible(model);
  const int rows = num_envs * num_uavs_;
  core_ = std::make_unique<Core>(policy.impl()->network, rows, slots_);
  rngs_.resize(rows);
  has_previous_.assign(num_envs, 0);
  adapted_.assign(static_cast<size_t>(rows) * slots_ * model.adapted_size, 0.0f);
  logits_.assign(static_cast<size_t>(rows) * (kMoves + num_powers_ + 1), 0.0f);
  messages_.assign(static_cast<size_t>(rows) * message_size_, 0.0f);
  previous_messages_ = messages_;
  values_.assign(rows, 0.0f);
  move_probs_.assign(static_cast<size_t>(rows) * kMoves, 0.0);
  power_probs_.assign(static_cast<size_t>(rows) * num_powers_, 0.0);
}

BatchActor::~BatchActor() = default;

void BatchActor::reset_env(int env, uint64_t seed, uint64_t episode) {
  core_->reset_rows(static_cast<int64_t>(env) * num_uavs_, num_uavs_);
  for (int m = 0; m < num_uavs_; ++m) rngs_[env * num_uavs_ + m].reseed(sim::agent_seed(seed, episode, m));
  has_previous_[env] = 0;
}

void BatchActor::act(const sim::BatchState& state, sim::BatchActions& actions, int first_env) {
  const int M = num_uavs_, s = message_size_, P = num_powers_, width = kMoves + P + 1;
  if (first_env < 0 || first_env + num_envs_ > state.num_envs) {
    throw std::invalid_argument("BatchActor::act: environments " + std::to_string(first_env) + ".." +
                                std::to_string(first_env + num_envs_ - 1) + " are not in a batch of " +
                                std::to_string(state.num_envs));
  }
  const size_t row0 = static_cast<size_t>(first_env) * M;
  const auto adapted_in = state.adapted.begin() + static_cast<std::ptrdiff_t>(row0 * slots_ * (s + 2));
  std::copy(adapted_in, adapted_in + static_cast<std::ptrdiff_t>(adapted_.size()), adapted_.begin());
  if (comm_ != CommMode::kChannel) {
    const size_t per_rx = static_cast<size_t>(slots_) * (s + 2);
    for (int e = 0; e < num_envs_; ++e) {
      const float* prev = has_previous_[e] ? &previous_messages_[static_cast<size_t>(e) * M * s] : nullptr;
      for (int m = 0; m < M; ++m) apply_comm_mode(comm_, M, m, s, prev, &adapted_[(e * M + m) * per_rx]);
    }
  }
  core_->forward(&state.obs[row0 * obs_size_], adapted_.data(), logits_.data(), messages_.data());
  int* move_out = &actions.move[row0];
  int* power_out = &actions.power[row0];
  for (int r = 0; r < num_envs_ * M; ++r) {
    const float* lg = &logits_[static_cast<size_t>(r) * width];
    double* pm = &move_probs_[static_cast<size_t>(r) * kMoves];
    double* pp = &power_probs_[static_cast<size_t>(r) * P];
    softmax(lg, kMoves, pm);
    softmax(lg + kMoves, P, pp);
    values_[r] = lg[kMoves + P];
    move_out[r] = sample_categorical(pm, kMoves, rngs_[r]);
    core_->previous_move[r] = move_out[r];
    const int pw = sample_categorical(pp, P, rngs_[r]);
    power_out[r] = power_ == PowerMode::kMax ? P - 1 : pw;
  }
  std::copy(messages_.begin(), messages_.end(), actions.message.begin() + static_cast<std::ptrdiff_t>(row0 * s));
  previous_messages_ = messages_;
  std::fill(has_previous_.begin(), has_previous_.end(), 1);
}

UavActor::UavActor(const Policy& policy, int num_uavs, PowerMode power)
    : num_powers_(policy.config().num_powers), message_size_(policy.config().message_size), power_(power) {
  core_ = std::make_unique<Core>(policy.impl()->network, 1, num_uavs - 1);
  logits_.assign(kMoves + num_powers_ + 1, 0.0f);
  message_.assign(message_size_, 0.0f);
}

UavActor::~UavActor() = default;

void UavActor::reset(uint64_t seed, uint64_t episode, int uav) {
  core_->reset_rows(0, 1);
  rng_.reseed(sim::agent_seed(seed, episode, uav));
}

UavDecision UavActor::act(const float* obs, const float* adapted) {
  core_->forward(obs, adapted, logits_.data(), message_.data());
  UavDecision d;
  d.move_probs.assign(kMoves, 0.0);
  d.power_probs.assign(num_powers_, 0.0);
  softmax(logits_.data(), kMoves, d.move_probs.data());
  softmax(logits_.data() + kMoves, num_powers_, d.power_probs.data());
  d.value = logits_[kMoves + num_powers_];
  d.move = sample_categorical(d.move_probs.data(), kMoves, rng_);
  core_->previous_move[0] = d.move;
  const int pw = sample_categorical(d.power_probs.data(), num_powers_, rng_);
  d.power = power_ == PowerMode::kMax ? num_powers_ - 1 : pw;
  d.message = message_;
  return d;
}

std::vector<sim::EpisodeResult> run_policy_episodes(const sim::Model& model, const Policy& policy, CommMode comm,
                                                    PowerMode power, int episodes, uint64_t seed, int max_envs,
                                                    const EpisodeCallback& on_episode) {
  std::vector<sim::EpisodeResult> results(episodes);
  const int width = std::max(1, std::min(max_envs, episodes));
  sim::BatchState state = sim::make_batch_state(model, width);
  sim::BatchActions actions = sim::make_batch_actions(model, width);
  keep_freed_memory();
  BatchActor actor(policy, model, width, comm, power);
  for (int first = 0; first < episodes; first += width) {
    const int n = std::min(width, episodes - first);
    std::vector<sim::EpisodeAccumulator> acc(n, sim::EpisodeAccumulator(model.config.reward.discount));
    for (int e = 0; e < width; ++e) {
      // Idle slots of the last wave replay episode `first` and are not counted.
      const int episode = first + (e < n ? e : 0);
      sim::reset_env(model, state, e, sim::episode_world_seed(seed, episode));
      actor.reset_env(e, seed, episode);
    }
    while (!state.done[0]) {
      actor.act(state, actions);
      sim::step(model, state, actions);
      for (int e = 0; e < n; ++e) acc[e].add(state.metrics[e]);
    }
    for (int e = 0; e < n; ++e) {
      results[first + e] = acc[e].result();
      if (on_episode) on_episode(first + e, results[first + e]);
    }
  }
  return results;
}

}  // namespace isac::policy
