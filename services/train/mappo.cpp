// MAPPO's critic, value normaliser, losses, chunk replay and update, and its state file.
#include "services/train/mappo.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "agents/policy/checkpoint.hpp"
#include "agents/policy/kernels.hpp"
#include "services/sim/rng.hpp"
#include "services/train/global_state.hpp"
#include "services/train/returns.hpp"

namespace isac::train {

namespace {

// The floor of the debiasing term and of the variance (on-policy's ValueNorm).
constexpr double kDebiasFloor = 1e-5, kVarianceFloor = 1e-2;
// The file format of the state beside a checkpoint.
constexpr const char* kStateFormat = "isac-mappo-state/1";

// from_blob over a rollout buffer that is only read (from_blob takes a mutable pointer).
template <typename T>
torch::Tensor view_of(const std::vector<T>& v, at::IntArrayRef shape, torch::Dtype dtype = torch::kFloat) {
  return torch::from_blob(const_cast<T*>(v.data()), shape, dtype);
}

}  // namespace

ValueNormalizer::ValueNormalizer(double beta) : beta_(beta) {}

void ValueNormalizer::update(const torch::Tensor& targets) {
  const torch::Tensor d = targets.detach().to(torch::kFloat64);
  const double batch_mean = d.mean().item<double>(), batch_mean_sq = (d * d).mean().item<double>();
  running_mean_ = running_mean_ * beta_ + batch_mean * (1 - beta_);
  running_mean_sq_ = running_mean_sq_ * beta_ + batch_mean_sq * (1 - beta_);
  debiasing_ = debiasing_ * beta_ + (1 - beta_);
}

double ValueNormalizer::mean() const { return running_mean_ / std::max(debiasing_, kDebiasFloor); }

double ValueNormalizer::stddev() const {
  const double mu = mean(), mean_sq = running_mean_sq_ / std::max(debiasing_, kDebiasFloor);
  return std::sqrt(std::max(mean_sq - mu * mu, kVarianceFloor));
}

torch::Tensor ValueNormalizer::normalize(const torch::Tensor& x) const { return (x - mean()) / stddev(); }
torch::Tensor ValueNormalizer::denormalize(const torch::Tensor& x) const { return x * stddev() + mean(); }

torch::Tensor ValueNormalizer::state() const {
  return torch::tensor({running_mean_, running_mean_sq_, debiasing_}, torch::kFloat64);
}

void ValueNormalizer::load_state(const torch::Tensor& state) {
  const torch::Tensor s = state.to(torch::kFloat64).contiguous();
  if (s.numel() != 3) throw std::runtime_error("value_norm: expected 3 numbers, got " + std::to_string(s.numel()));
  running_mean_ = s[0].item<double>();
  running_mean_sq_ = s[1].item<double>();
  debiasing_ = s[2].item<double>();
}

CriticImpl::CriticImpl(int64_t input_size, int64_t hidden) {
  input_norm_ = register_module("input_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({input_size})));
  fc1_ = register_module("fc1", torch::nn::Linear(input_size, hidden));
  norm1_ = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden})));
  fc2_ = register_module("fc2", torch::nn::Linear(hidden, hidden));
  norm2_ = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden})));
  out_ = register_module("out", torch::nn::Linear(hidden, 1));
}

void CriticImpl::init_weights(at::Generator& generator, bool orthogonal) {
  torch::NoGradGuard no_grad;
  const std::pair<torch::nn::Linear*, double> layers[] = {
      {&fc1_, std::sqrt(2.0)}, {&fc2_, std::sqrt(2.0)}, {&out_, 1.0}};
  for (const auto& [l, gain] : layers) {
    if (orthogonal) {
      policy::fill_orthogonal((*l)->weight, gain, generator);
      (*l)->bias.zero_();
    } else {
      // torch::nn::Linear's own initialisation, U(-1/sqrt(fan_in), 1/sqrt(fan_in)), from `generator`.
      const double bound = 1 / std::sqrt(static_cast<double>((*l)->weight.size(1)));
      (*l)->weight.uniform_(-bound, bound, generator);
      (*l)->bias.uniform_(-bound, bound, generator);
    }
  }
}

torch::Tensor CriticImpl::forward(const torch::Tensor& x) {
  // The layers on the network's Eigen kernels: Debian's LibTorch multiplies with the reference
  // BLAS, which took two thirds of an update's time here.
  const auto layer = [](const torch::nn::Linear& l, const torch::Tensor& in) {
    return policy::fast_linear(in, l->weight, l->bias);
  };
  torch::Tensor h = norm1_(torch::relu(layer(fc1_, input_norm_(x))));
  h = norm2_(torch::relu(layer(fc2_, h)));
  return layer(out_, h).squeeze(1);
}

torch::Tensor huber_loss(const torch::Tensor& e, double delta) {
  const torch::Tensor a = e.abs();
  return torch::where(a <= delta, 0.5 * e * e, delta * (a - 0.5 * delta));
}

torch::Tensor clipped_surrogate(const torch::Tensor& ratio, const torch::Tensor& advantage, double eps) {
  return torch::min(ratio * advantage, torch::clamp(ratio, 1 - eps, 1 + eps) * advantage);
}

policy::NetOutput replay_chunks(policy::Network& net, const RolloutBuffers& buf, const sim::Model& model,
                                const ChunkLayout& chunks, int steps, const torch::Tensor& chunk_rows,
                                torch::Tensor& flat_rows) {
  const int64_t T = steps, R = static_cast<int64_t>(buf.move.size()) / T, K = chunks.count, L = chunks.length;
  const int64_t in = net->config().input_size(), slots = model.num_message_slots, A = model.adapted_size;
  const int64_t s = model.message_size;
  const torch::Tensor obs = view_of(buf.obs, {T * R, in});
  const torch::Tensor adapted = view_of(buf.adapted, {T * R, slots, A});
  const torch::Tensor obs_h = view_of(buf.chunk_obs_h, {K * R, s}), obs_c = view_of(buf.chunk_obs_c, {K * R, s});
  const torch::Tensor msg_h = view_of(buf.chunk_msg_h, {K * R, slots, s});
  const torch::Tensor msg_c = view_of(buf.chunk_msg_c, {K * R, slots, s});
  // The chunks of full length, and the last one apart when it is shorter.
  const int64_t tail = chunks.steps_of(static_cast<int>(K - 1), steps);
  const torch::Tensor is_tail = chunk_rows.div(R, "floor") == K - 1;
  std::vector<std::pair<torch::Tensor, int64_t>> groups;
  if (tail == L) {
    groups.emplace_back(chunk_rows, L);
  } else {
    groups.emplace_back(chunk_rows.masked_select(is_tail.logical_not()), L);
    groups.emplace_back(chunk_rows.masked_select(is_tail), tail);
  }
  std::vector<torch::Tensor> logits, messages, flats;
  for (const auto& [rows, length] : groups) {
    const int64_t n = rows.numel();
    if (n == 0) continue;
    const torch::Tensor k = rows.div(R, "floor"), r = rows.remainder(R);
    const torch::Tensor t = torch::arange(length, torch::kLong).unsqueeze(1);
    const torch::Tensor flat = ((k.unsqueeze(0) * L + t) * R + r.unsqueeze(0)).reshape({-1});  // [length * n], (l, j)
    policy::LstmStates init{obs_h.index_select(0, rows), obs_c.index_select(0, rows),
                            msg_h.index_select(0, rows).reshape({n * slots, s}),
                            msg_c.index_select(0, rows).reshape({n * slots, s})};
    const policy::NetOutput out = net->sequence(obs.index_select(0, flat).view({length, n, in}),
                                                adapted.index_select(0, flat).view({length, n, slots, A}), &init);
    logits.push_back(out.logits);
    messages.push_back(out.message);
    flats.push_back(flat);
  }
  flat_rows = torch::cat(flats);
  return {torch::cat(logits), torch::cat(messages)};
}

struct Mappo::Impl {
  Impl(const TrainConfig& config, const sim::Model& m, int t, size_t r, at::Generator& generator)
      : tc(config),
        model(m),
        steps(t),
        rows(r),
        chunks(chunk_layout(config, t)),
        centralised(config.critic == CriticInput::kCentralised),
        critic(static_cast<int64_t>(global_state_size(m, config.critic_grid)), config.critic_hidden),
        value_norm(config.value_norm_beta) {
    critic->init_weights(generator, config.orthogonal_init);
    const double lr = config.critic_learning_rate > 0 ? config.critic_learning_rate : config.learning_rate;
    if (config.optimizer == Optimizer::kAdam) {
      critic_optimizer = std::make_unique<torch::optim::Adam>(critic->parameters(),
                                                              torch::optim::AdamOptions(lr).eps(config.adam_eps));
    } else {
      critic_optimizer = std::make_unique<torch::optim::RMSprop>(
          critic->parameters(), torch::optim::RMSpropOptions(lr).alpha(config.rmsprop_alpha).eps(config.rmsprop_eps));
    }
  }

  // The rollout's values (as the critic predicts them: normalised with value_norm) [T * R].
  torch::Tensor rollout_values(policy::Network& net, const RolloutBuffers& buf) {
    torch::NoGradGuard no_grad;
    const int64_t TR = static_cast<int64_t>(steps) * static_cast<int64_t>(rows);
    if (centralised) return critic(view_of(buf.global_state, {TR, critic_input_size()})).contiguous();
    torch::Tensor flat;
    const policy::NetOutput out =
        replay_chunks(net, buf, model, chunks, steps, torch::arange(chunks.count * static_cast<int64_t>(rows)), flat);
    torch::Tensor values = torch::empty({TR});
    values.index_put_({flat}, out.logits.select(1, policy::value_column(net->config())));
    return values;
  }

  int64_t critic_input_size() const { return static_cast<int64_t>(global_state_size(model, tc.critic_grid)); }

  // The value loss of predictions `v` (normalised space) against returns `ret`, with the
  // rollout's predictions `v_old` for clipping.
  torch::Tensor value_loss(const torch::Tensor& v, const torch::Tensor& v_old, const torch::Tensor& ret) {
    torch::Tensor target = ret;
    if (tc.value_norm) {
      value_norm.update(ret);
      target = value_norm.normalize(ret);
    }
    const auto loss_of = [&](const torch::Tensor& e) {
      return tc.value_loss == ValueLoss::kHuber ? huber_loss(e, tc.huber_delta) : 0.5 * e * e;
    };
    if (tc.value_clip <= 0) return loss_of(target - v).mean();
    const torch::Tensor v_clipped = v_old + (v - v_old).clamp(-tc.value_clip, tc.value_clip);
    return torch::max(loss_of(target - v_clipped), loss_of(target - v)).mean();
  }

  const TrainConfig& tc;
  const sim::Model& model;
  int steps;
  size_t rows;
  ChunkLayout chunks;
  bool centralised;
  Critic critic;
  std::unique_ptr<torch::optim::Optimizer> critic_optimizer;
  ValueNormalizer value_norm;
};

namespace {

// What one update's passes read: the rollout's actions, behaviour log-probabilities and global
// states, the advantages (policy weights) and the value targets.
struct UpdateBatch {
  torch::Tensor moves, powers, old_logp_move, old_logp_power, global_state, weight, w_pow, returns, old_values;
};

// The policy term of rows `flat` with logits `logits`: the clipped surrogate of the joint
// ratio, or of the move and power ratios apart when the power head has its own weights.
struct PolicyTerms {
  torch::Tensor policy, entropy;
};

PolicyTerms policy_terms(const torch::Tensor& logits, const torch::Tensor& flat, const UpdateBatch& b,
                         const TrainConfig& tc, int num_powers) {
  const torch::Tensor logp_mov = torch::log_softmax(logits.narrow(1, 0, sim::kNumMoves), 1);
  const torch::Tensor logp_pow = torch::log_softmax(logits.narrow(1, sim::kNumMoves, num_powers), 1);
  const torch::Tensor lm = logp_mov.gather(1, b.moves.index_select(0, flat).unsqueeze(1)).squeeze(1);
  const torch::Tensor lp = logp_pow.gather(1, b.powers.index_select(0, flat).unsqueeze(1)).squeeze(1);
  const torch::Tensor old_lm = b.old_logp_move.index_select(0, flat), old_lp = b.old_logp_power.index_select(0, flat);
  const torch::Tensor weight = b.weight.index_select(0, flat);
  PolicyTerms terms;
  if (b.w_pow.defined()) {
    terms.policy = -(clipped_surrogate(torch::exp(lm - old_lm), weight, tc.ppo_clip) +
                     clipped_surrogate(torch::exp(lp - old_lp), b.w_pow.index_select(0, flat), tc.ppo_clip) *
                         tc.comm_bonus_power_weight)
                        .mean();
  } else {
    terms.policy = -clipped_surrogate(torch::exp(lm + lp - old_lm - old_lp), weight, tc.ppo_clip).mean();
  }
  terms.entropy = -((logp_mov.exp() * logp_mov).sum(1) + (logp_pow.exp() * logp_pow).sum(1)).mean();
  return terms;
}

// (x - mean) / (std + 1e-5) over the batch, as on-policy standardises its advantages.
torch::Tensor standardised(const torch::Tensor& x) { return (x - x.mean()) / (x.std() + 1e-5); }

// The order of the chunk rows for one pass: 0 .. n - 1, shuffled by `rng` (Fisher-Yates) when
// there are several minibatches.
void shuffle(std::vector<int64_t>& order, sim::Rng& rng) {
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.below(static_cast<uint32_t>(i))]);
}

}  // namespace

MappoLosses Mappo::update(policy::Network& net, torch::optim::Optimizer& actor_optimizer, RolloutBuffers& buf,
                          const Curriculum& plan, double gamma, uint64_t update_seed) {
  Impl& im = *impl_;
  const TrainConfig& tc = im.tc;
  const int64_t T = im.steps, R = static_cast<int64_t>(im.rows), TR = T * R;
  UpdateBatch b;
  b.old_values = im.rollout_values(net, buf);
  const torch::Tensor values = (tc.value_norm ? im.value_norm.denormalize(b.old_values) : b.old_values).contiguous();
  torch::Tensor advantage = torch::empty({TR});
  gae_advantages(buf.reward.data(), values.data_ptr<float>(), static_cast<int>(T), im.rows, gamma, tc.gae_lambda,
                 advantage.data_ptr<float>());
  b.returns = advantage + values;
  b.weight = tc.normalize_advantage ? standardised(advantage) : advantage;
  if (plan.split_comm()) {
    const torch::Tensor comm = view_of(buf.comm, {TR});
    b.w_pow = tc.normalize_advantage ? standardised(comm) : comm - comm.mean();
  }
  b.moves = view_of(buf.move, {TR}, torch::kLong);
  b.powers = view_of(buf.power, {TR}, torch::kLong);
  b.old_logp_move = view_of(buf.logp_move, {TR});
  b.old_logp_power = view_of(buf.logp_power, {TR});
  if (im.centralised) b.global_state = view_of(buf.global_state, {TR, im.critic_input_size()});
  for (auto& group : im.critic_optimizer->param_groups()) {
    group.options().set_lr(tc.critic_learning_rate > 0 ? tc.critic_learning_rate : plan.learning_rate());
  }
  const int64_t chunk_rows = im.chunks.count * R;
  std::vector<int64_t> order(static_cast<size_t>(chunk_rows));
  std::iota(order.begin(), order.end(), 0);
  sim::Rng rng(update_seed);
  MappoLosses first;
  for (int pass = 0; pass < tc.ppo_epochs; ++pass) {
    if (tc.minibatches > 1) shuffle(order, rng);
    for (int mb = 0; mb < tc.minibatches; ++mb) {
      const int64_t begin = chunk_rows * mb / tc.minibatches, end = chunk_rows * (mb + 1) / tc.minibatches;
      if (begin == end) continue;
      const torch::Tensor rows = torch::from_blob(order.data() + begin, {end - begin}, torch::kLong).clone();
      torch::Tensor flat;
      const policy::NetOutput out = replay_chunks(net, buf, im.model, im.chunks, static_cast<int>(T), rows, flat);
      const PolicyTerms terms = policy_terms(out.logits, flat, b, tc, im.model.num_powers);
      const torch::Tensor v = im.centralised ? im.critic(b.global_state.index_select(0, flat))
                                             : out.logits.select(1, policy::value_column(net->config()));
      const torch::Tensor value_loss =
          im.value_loss(v, b.old_values.index_select(0, flat), b.returns.index_select(0, flat));
      const torch::Tensor total = terms.policy - tc.entropy_coef * terms.entropy + tc.value_coef * value_loss;
      actor_optimizer.zero_grad();
      im.critic_optimizer->zero_grad();
      total.backward();
      double grad_norm = 0;
      if (tc.grad_clip_norm > 0) {
        grad_norm = torch::nn::utils::clip_grad_norm_(net->parameters(), tc.grad_clip_norm);
        if (im.centralised) torch::nn::utils::clip_grad_norm_(im.critic->parameters(), tc.grad_clip_norm);
      }
      actor_optimizer.step();
      if (im.centralised) im.critic_optimizer->step();
      if (pass == 0 && mb == 0) {
        first = {terms.policy.item<double>(), value_loss.item<double>(), terms.entropy.item<double>(),
                 total.item<double>(), grad_norm};
      }
    }
  }
  return first;
}

std::string Mappo::state_path(const std::string& checkpoint_path, int epoch) {
  return checkpoint_path + ".mappo-" + std::to_string(epoch);
}

void Mappo::save(const std::string& checkpoint_path, int epoch) const {
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string(kStateFormat)));
  archive.write("epoch", c10::IValue(static_cast<int64_t>(epoch)));
  torch::serialize::OutputArchive critic_archive, optimizer_archive;
  impl_->critic->save(critic_archive);
  archive.write("critic", critic_archive);
  impl_->critic_optimizer->save(optimizer_archive);
  archive.write("critic_optimizer", optimizer_archive);
  archive.write("value_norm", impl_->value_norm.state(), /*is_buffer=*/true);
  std::ostringstream bytes;
  archive.save_to(bytes);
  policy::write_file_atomically(state_path(checkpoint_path, epoch), bytes.str(), "the MAPPO critic state");
}

void Mappo::remove_other_states(const std::string& checkpoint_path, int epoch) {
  namespace fs = std::filesystem;
  const fs::path path(checkpoint_path);
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const std::string prefix = path.filename().string() + ".mappo-",
                    keep = fs::path(state_path(checkpoint_path, epoch)).filename().string();
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && name != keep) fs::remove(entry.path(), ec);
  }
}

void Mappo::load(const std::string& checkpoint_path, int epoch) {
  const std::string path = state_path(checkpoint_path, epoch);
  if (!std::filesystem::is_regular_file(path)) {
    throw std::runtime_error(path + ": missing (the MAPPO critic of " + checkpoint_path + " at epoch " +
                             std::to_string(epoch) + ")");
  }
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    c10::IValue format, saved_epoch;
    archive.read("format", format);
    archive.read("epoch", saved_epoch);
    if (format.toStringRef() != kStateFormat || saved_epoch.toInt() != epoch) {
      throw std::runtime_error("format or epoch does not match");
    }
    torch::serialize::InputArchive critic_archive, optimizer_archive;
    archive.read("critic", critic_archive);
    impl_->critic->load(critic_archive);
    archive.read("critic_optimizer", optimizer_archive);
    impl_->critic_optimizer->load(optimizer_archive);
    torch::Tensor value_norm;
    archive.read("value_norm", value_norm, /*is_buffer=*/true);
    impl_->value_norm.load_state(value_norm);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not a readable MAPPO critic state (" + std::string(e.what()).substr(0, 200) +
                             ")");
  }
}

Mappo::Mappo(const TrainConfig& tc, const sim::Model& model, int steps, size_t rows, at::Generator& generator)
    : impl_(std::make_unique<Impl>(tc, model, steps, rows, generator)) {}
Mappo::~Mappo() = default;

}  // namespace isac::train
