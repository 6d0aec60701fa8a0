// The Torch translation unit of isac_train: the network and its optimiser, the batched A2C /
// PPO update over a rollout (services/train/rollout.cpp plays it, without Torch), the
// gradient and stats reductions of a data-parallel run, and a run's checkpoints.
#include "services/train/trainer.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include "agents/policy/checkpoint.hpp"
#include "agents/policy/network.hpp"
#include "agents/policy/policy_impl.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"
#include "services/train/mappo.hpp"
#include "services/train/returns.hpp"
#include "services/train/rollout.hpp"

namespace isac::train {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr int kMoves = sim::kNumMoves;

// Seed of the initial weights of a run.
uint64_t init_seed(uint64_t seed) { return sim::derive_seed(seed, 0, 0, 0x1417); }

// Rank r's first episode of a batch of `batch` episodes split over `ranks` (r = ranks: the end).
int shard_begin(int batch, int r, int ranks) { return static_cast<int>(static_cast<int64_t>(batch) * r / ranks); }

// The episodes per update of this rank (the whole batch without a collective); the batch must
// give every rank one.
int local_episodes(const TrainConfig& tc, const Collective* collective) {
  if (collective == nullptr) return tc.batch_episodes;
  const int ranks = collective->world_size(), r = collective->rank();
  if (tc.batch_episodes < ranks) {
    throw sim::ConfigError("train.batch_episodes = " + std::to_string(tc.batch_episodes) +
                           ": expected at least the world size " + std::to_string(ranks) + " (one episode per rank)");
  }
  return shard_begin(tc.batch_episodes, r + 1, ranks) - shard_begin(tc.batch_episodes, r, ranks);
}

// The optimiser of `parameters` that `tc` names.
std::unique_ptr<torch::optim::Optimizer> make_optimizer(const TrainConfig& tc, std::vector<torch::Tensor> parameters) {
  if (tc.optimizer == Optimizer::kAdam) {
    return std::make_unique<torch::optim::Adam>(std::move(parameters),
                                                torch::optim::AdamOptions(tc.learning_rate).eps(tc.adam_eps));
  }
  return std::make_unique<torch::optim::RMSprop>(
      std::move(parameters),
      torch::optim::RMSpropOptions(tc.learning_rate).alpha(tc.rmsprop_alpha).eps(tc.rmsprop_eps));
}

}  // namespace

struct Trainer::Impl {
  Impl(const sim::Config& cfg, uint64_t run_seed, Collective* group)
      : config(cfg),
        model(sim::make_model(cfg)),
        tc(parse_train_config(cfg)),
        seed(run_seed),
        target_epochs(tc.episodes_per_epoch > 0 ? tc.epochs : 0),
        init_generator(policy::make_init_generator(init_seed(run_seed))),
        policy(policy::make_fresh_policy(cfg, init_generator)),
        net(policy.impl()->network),
        collective(group != nullptr && group->world_size() > 1 ? group : nullptr),
        B(tc.batch_episodes),
        first_episode(collective ? shard_begin(B, collective->rank(), collective->world_size()) : 0),
        E(local_episodes(tc, collective)),
        M(model.num_uavs),
        T(cfg.episode.max_steps),
        rollout(cfg, model, tc, policy, E, first_episode) {
    if (tc.orthogonal_init) net->init_weights_orthogonal(init_generator);
    optimizer = make_optimizer(tc, net->parameters());
    return_buf.assign(static_cast<size_t>(T) * rows(), 0.0f);
    if (tc.algorithm == Algorithm::kMappo) {
      if (collective) {
        throw sim::ConfigError(
            "train.algorithm = \"mappo\": data-parallel runs are not supported (run it in one "
            "process, or use \"a2c\" or \"ppo\")");
      }
      mappo = std::make_unique<Mappo>(tc, model, T, rows(), init_generator);
    }
  }

  // The curriculum of this epoch.
  Curriculum plan() const { return Curriculum{tc, epoch}; }

  // Rows of the rollout buffers per step (one per environment and UAV).
  size_t rows() const { return rollout.rows(); }

  // The loss terms of one recomputation of the whole rollout with autograd (imitation:
  // undefined without a teacher this epoch).
  struct Losses {
    torch::Tensor policy, value, entropy, total, imitation;
  };

  // What PPO keeps from its first pass over a batch: the rollout policy's log-probabilities
  // of the taken actions, the policy term's weights and the value targets.
  struct PpoBatch {
    torch::Tensor old_logp_mov, old_logp_pow, weight, w_pow, returns;
  };

  // The policy term: A2C's -log pi * weight, or PPO's clipped surrogate against `ppo`'s old
  // log-probabilities; the move and power heads share one ratio unless the power head has
  // its own weights (w_pow defined).
  torch::Tensor policy_term(const torch::Tensor& logp_mov_a, const torch::Tensor& logp_pow_a,
                            const torch::Tensor& weight, const torch::Tensor& w_pow, const PpoBatch* ppo) const {
    const double agents = M;
    if (ppo == nullptr) {
      if (w_pow.defined())
        return -(logp_mov_a * weight + logp_pow_a * w_pow * tc.comm_bonus_power_weight).mean() * agents;
      return -((logp_mov_a + logp_pow_a) * weight).mean() * agents;
    }
    const double lo = 1 - tc.ppo_clip, hi = 1 + tc.ppo_clip;
    const auto surrogate = [&](const torch::Tensor& ratio, const torch::Tensor& w) {
      return torch::min(ratio * w, torch::clamp(ratio, lo, hi) * w);
    };
    if (w_pow.defined()) {
      return -(surrogate(torch::exp(logp_mov_a - ppo->old_logp_mov), weight) +
               surrogate(torch::exp(logp_pow_a - ppo->old_logp_pow), w_pow) * tc.comm_bonus_power_weight)
                  .mean() *
             agents;
    }
    const torch::Tensor ratio = torch::exp(logp_mov_a + logp_pow_a - ppo->old_logp_mov - ppo->old_logp_pow);
    return -surrogate(ratio, weight).mean() * agents;
  }

  // Forward over the rollout, advantages (Monte-Carlo or GAE) and the paper's loss
  // (1/T') sum over agents and steps, i.e. a mean over rows times M. With PPO, `ppo` holds
  // the batch's first pass: empty on the first call, which fills it.
  Losses losses(PpoBatch* ppo = nullptr) {
    const double gamma = tc.discount(config.reward.discount);
    const int64_t R = static_cast<int64_t>(rows()), P = model.num_powers, TR = T * R;
    const int64_t in = static_cast<int64_t>(policy.config().input_size());
    RolloutBuffers& buf = rollout.buffers();
    const Curriculum now = plan();
    const torch::Tensor obs = torch::from_blob(buf.obs.data(), {T, R, in});
    const torch::Tensor adapted =
        torch::from_blob(buf.adapted.data(), {T, R, model.num_message_slots, model.adapted_size});
    const torch::Tensor moves = torch::from_blob(buf.move.data(), {TR, 1}, torch::kLong);
    const torch::Tensor powers = torch::from_blob(buf.power.data(), {TR, 1}, torch::kLong);
    torch::Tensor returns = torch::from_blob(return_buf.data(), {TR});
    const policy::NetOutput out = net->sequence(obs, adapted);
    const torch::Tensor logp_mov = torch::log_softmax(out.logits.narrow(1, 0, kMoves), 1);
    const torch::Tensor logp_pow = torch::log_softmax(out.logits.narrow(1, kMoves, P), 1);
    const torch::Tensor value = out.logits.select(1, kMoves + P);
    const torch::Tensor logp_mov_a = logp_mov.gather(1, moves).squeeze(1),
                        logp_pow_a = logp_pow.gather(1, powers).squeeze(1);
    const bool first_pass = ppo == nullptr || !ppo->weight.defined();
    torch::Tensor gae;
    if (!first_pass) {
      returns = ppo->returns;
    } else if (tc.gae_lambda < 1.0) {
      // GAE over the detached values; the value target becomes A_t + V_t.
      const torch::Tensor v = value.detach().contiguous();
      gae = torch::empty({TR});
      gae_advantages(buf.reward.data(), v.data_ptr<float>(), T, rows(), gamma, tc.gae_lambda, gae.data_ptr<float>());
      returns = gae + v;
    }
    const torch::Tensor advantage = returns - value;
    const double agents = M;
    torch::Tensor weight, w_pow;
    if (first_pass) {
      weight = gae.defined() ? gae : advantage.detach();
      if (tc.normalize_advantage) weight = (weight - batch_mean(weight)) / (batch_std(weight) + 1e-8);
      if (now.split_comm()) {
        w_pow = torch::from_blob(buf.comm.data(), {TR}).clone();
        w_pow = w_pow - batch_mean(w_pow);
        if (tc.normalize_advantage) w_pow = w_pow / (batch_std(w_pow) + 1e-8);
      }
    } else {
      weight = ppo->weight;
      w_pow = ppo->w_pow;
    }
    Losses l;
    if (ppo != nullptr && first_pass) {
      ppo->old_logp_mov = logp_mov_a.detach().clone();
      ppo->old_logp_pow = logp_pow_a.detach().clone();
      ppo->weight = weight.detach();
      ppo->w_pow = w_pow.defined() ? w_pow.detach() : w_pow;
      ppo->returns = returns.detach().clone();
    }
    l.policy = policy_term(logp_mov_a, logp_pow_a, weight, w_pow, ppo);
    if (const double w = now.policy_term_weight(); w != 1) l.policy = l.policy * w;
    l.value = advantage.pow(2).mean() * agents;
    l.entropy = -((logp_mov.exp() * logp_mov).sum(1) + (logp_pow.exp() * logp_pow).sum(1)).mean();
    l.total = l.policy + tc.value_coef * l.value;
    if (tc.entropy_coef != 0) l.total = l.total - tc.entropy_coef * agents * l.entropy;
    if (now.imitating()) {
      // from_blob takes a mutable pointer; the labels are only read.
      auto& labels = const_cast<std::vector<int64_t>&>(rollout.teacher()->moves());
      l.imitation = -logp_mov.gather(1, torch::from_blob(labels.data(), {TR, 1}, torch::kLong)).mean();
      l.total = l.total + tc.imitation_coef * agents * l.imitation;
      if (tc.imitation_power) {
        auto& power_labels = const_cast<std::vector<int64_t>&>(rollout.teacher()->powers());
        const torch::Tensor power = torch::from_blob(power_labels.data(), {TR, 1}, torch::kLong);
        l.total = l.total - tc.imitation_coef * agents * logp_pow.gather(1, power).mean();
      }
    }
    return l;
  }

  // The whole batch's count, sum and sum of squares of a (detached) tensor, summed over the ranks.
  std::array<double, 3> batch_moments(const torch::Tensor& x) const {
    const torch::Tensor d = x.detach().to(torch::kFloat64);
    std::array<double, 3> m{static_cast<double>(d.numel()), d.sum().item<double>(), (d * d).sum().item<double>()};
    collective->all_reduce_sum(m.data(), m.size());
    return m;
  }

  // The mean of `x` over the whole batch (all ranks' rows); Torch's mean in one process.
  torch::Tensor batch_mean(const torch::Tensor& x) const {
    if (!collective) return x.mean();
    const std::array<double, 3> m = batch_moments(x);
    return torch::tensor(static_cast<float>(m[1] / m[0]));
  }

  // The standard deviation (n - 1 in the denominator, as Torch's) over the whole batch.
  torch::Tensor batch_std(const torch::Tensor& x) const {
    if (!collective) return x.std();
    const std::array<double, 3> m = batch_moments(x);
    const double variance = m[0] > 1 ? std::max(0.0, (m[2] - m[1] * m[1] / m[0]) / (m[0] - 1)) : NAN;
    return torch::tensor(static_cast<float>(std::sqrt(variance)));
  }

  // Sums every rank's gradients, each weighted by its share of the batch's episodes, so that
  // every rank holds the gradient of the whole batch's loss. First waits for every rank to be
  // ready (a one-number all-reduce), so that allreduce_ms is the transfer and
  // allreduce_wait_ms the wait for the slowest rank.
  void all_reduce_gradients() {
    const auto wait0 = Clock::now();
    double ready = 1;
    collective->all_reduce_sum(&ready, 1);
    allreduce_wait_ms = 1e3 * seconds_since(wait0);
    std::vector<torch::Tensor> grads;
    for (auto& p : net->parameters()) {
      if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
      grads.push_back(p.grad().view(-1));
    }
    torch::Tensor flat = torch::cat(grads) * (static_cast<double>(E) / B);
    const auto t0 = Clock::now();
    collective->all_reduce_sum(flat.data_ptr<float>(), static_cast<size_t>(flat.numel()));
    allreduce_ms = 1e3 * seconds_since(t0);
    int64_t offset = 0;
    for (auto& p : net->parameters()) {
      const int64_t n = p.numel();
      p.mutable_grad().copy_(flat.narrow(0, offset, n).view_as(p));
      offset += n;
    }
  }

  // Backward, the gradients summed over the ranks, and one optimiser step after optional
  // clipping; the gradient norm before clipping (0 when clipping is off).
  double step(const torch::Tensor& loss) {
    optimizer->zero_grad();
    loss.backward();
    if (collective) all_reduce_gradients();
    double grad_norm = 0;
    if (tc.grad_clip_norm > 0) grad_norm = torch::nn::utils::clip_grad_norm_(net->parameters(), tc.grad_clip_norm);
    optimizer->step();
    return grad_norm;
  }

  // The stats of one update: its losses and the means over its episodes.
  EpochStats update_stats(const Losses& l, const std::vector<sim::EpisodeAccumulator>& acc) const {
    EpochStats st = episode_stats(acc);
    st.policy_loss = l.policy.item<double>();
    st.value_loss = l.value.item<double>();
    st.entropy = l.entropy.item<double>();
    st.total_loss = l.total.item<double>();
    if (l.imitation.defined()) {
      st.imitation_loss = l.imitation.item<double>();
      st.teacher_agreement = rollout.teacher()->agreement(rollout.buffers().move);
    }
    return st;
  }

  // The counts of one update and the means over its episodes.
  EpochStats episode_stats(const std::vector<sim::EpisodeAccumulator>& acc) const {
    EpochStats st;
    st.episodes = E;
    st.updates = 1;
    st.env_steps = static_cast<long>(E) * T;
    for (const auto& a : acc) {
      const sim::EpisodeResult r = a.result();
      st.coverage += r.coverage / E;
      st.instant_coverage += r.instant_coverage_mean / E;
      st.discounted_reward += r.discounted_reward / E;
      st.efficiency += r.efficiency / E;
    }
    return st;
  }

  // Makes one rank's stats of an update the whole batch's: means weighted by each rank's share
  // of the episodes, counts summed (the gradient norm is already the whole batch's).
  void reduce_stats(EpochStats& st) const {
    const double share = static_cast<double>(E) / B;
    std::array<double*, 10> means{&st.coverage,       &st.instant_coverage, &st.discounted_reward, &st.efficiency,
                                  &st.policy_loss,    &st.value_loss,       &st.entropy,           &st.total_loss,
                                  &st.imitation_loss, &st.teacher_agreement};
    std::array<double, 12> sums{};
    for (size_t i = 0; i < means.size(); ++i) sums[i] = *means[i] * share;
    sums[10] = st.episodes;
    sums[11] = static_cast<double>(st.env_steps);
    collective->all_reduce_sum(sums.data(), sums.size());
    for (size_t i = 0; i < means.size(); ++i) *means[i] = sums[i];
    st.episodes = static_cast<int>(std::lround(sums[10]));
    st.env_steps = std::lround(sums[11]);
    st.allreduce_ms = allreduce_ms;
    st.allreduce_wait_ms = allreduce_wait_ms;
  }

  // One batch: rollout without autograd, returns, then one batched forward + backward + step.
  EpochStats update() {
    const auto t0 = Clock::now();
    for (auto& group : optimizer->param_groups()) group.options().set_lr(plan().learning_rate());
    const std::vector<sim::EpisodeAccumulator> acc = rollout.play(epoch, episodes_done, seed);
    episodes_done += B;
    RolloutBuffers& buf = rollout.buffers();
    const double gamma = tc.discount(config.reward.discount);
    discounted_returns(buf.reward.data(), T, rows(), gamma, 1.0, return_buf.data());
    // The (scaled) communication bonus' returns, in place.
    if (plan().split_comm()) discounted_returns(buf.comm.data(), T, rows(), gamma, tc.reward_scale, buf.comm.data());
    const auto t1 = Clock::now();
    double grad_norm = 0;
    Losses l;
    if (mappo) {
      // Seeded by the run and the episode count: a resumed run draws the same minibatches.
      const MappoLosses m =
          mappo->update(net, *optimizer, buf, plan(), gamma, sim::derive_seed(seed, episodes_done, 0, 0x3A770));
      EpochStats st = episode_stats(acc);
      st.policy_loss = m.policy;
      st.value_loss = m.value;
      st.entropy = m.entropy;
      st.total_loss = m.total;
      st.grad_norm = m.grad_norm;
      st.rollout_seconds = std::chrono::duration<double>(t1 - t0).count();
      st.update_seconds = seconds_since(t1);
      st.seconds = seconds_since(t0);
      return st;
    }
    if (tc.algorithm == Algorithm::kPpo) {
      // The first pass keeps the rollout policy's log-probabilities and the advantages; the
      // stats are of that pass (the same loss A2C would report).
      PpoBatch batch;
      for (int k = 0; k < tc.ppo_epochs; ++k) {
        const Losses pass = losses(&batch);
        if (k == 0) l = pass;
        grad_norm = step(pass.total);
      }
    } else {
      l = losses();
      grad_norm = step(l.total);
    }
    const double update_seconds = seconds_since(t1);
    EpochStats st = update_stats(l, acc);
    st.grad_norm = grad_norm;
    if (collective) reduce_stats(st);
    st.rollout_seconds = std::chrono::duration<double>(t1 - t0).count();
    st.update_seconds = update_seconds;
    st.seconds = seconds_since(t0);
    return st;
  }

  nlohmann::json meta() const {
    // The scenario document with the train and policy sections in force (they may have been
    // changed in memory, e.g. by bench_training).
    nlohmann::json document = config.source;
    document["train"] = config.train;
    document["policy"] = config.policy;
    return {{"config", document},
            {"seed", seed},
            {"epoch", epoch},
            {"episodes_done", episodes_done},
            {"target_epochs", target_epochs},
            {"train", train_config_json(tc)}};
  }

  sim::Config config;
  sim::Model model;
  TrainConfig tc;
  uint64_t seed;
  int epoch = 0;
  uint64_t episodes_done = 0;
  int target_epochs;
  // Draws the initial weights (the run's own, never Torch's global one); kept in checkpoints.
  at::Generator init_generator;
  policy::Policy policy;
  policy::Network net;
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  // MAPPO's critic, its optimiser and value normaliser (null for the other algorithms).
  std::unique_ptr<Mappo> mappo;
  // The ranks of a data-parallel run (nullptr in one process, or with one rank).
  Collective* collective;
  // The whole batch's episodes per update, and this rank's first of them.
  int B, first_episode;
  // This rank's environments, UAVs and steps per episode.
  int E, M, T;
  // Milliseconds of the last gradient all-reduce, and of waiting for every rank before it.
  double allreduce_ms = 0, allreduce_wait_ms = 0;
  // This rank's environments, played without autograd, and what they recorded.
  Rollout rollout;
  // The returns of the rollout's rewards per (step, env, uav).
  std::vector<float> return_buf;
};

Trainer::Trainer(const sim::Config& config, uint64_t seed, Collective* collective)
    : impl_(std::make_unique<Impl>(config, seed, collective)) {}
Trainer::Trainer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Trainer::~Trainer() = default;

std::unique_ptr<Trainer> Trainer::resume(const std::string& path, Collective* collective) {
  const policy::CheckpointReader reader(path);
  const nlohmann::json& meta = reader.meta();
  constexpr uint64_t kAnyUint64 = std::numeric_limits<uint64_t>::max();
  constexpr uint64_t kAnyInt = static_cast<uint64_t>(std::numeric_limits<int>::max());
  const uint64_t seed = policy::checkpoint_integer(meta, path, "meta", "seed", 0, kAnyUint64);
  const int epoch = static_cast<int>(policy::checkpoint_integer(meta, path, "meta", "epoch", 0, kAnyInt));
  const uint64_t episodes_done = policy::checkpoint_integer(meta, path, "meta", "episodes_done", 0, kAnyUint64);
  std::unique_ptr<Impl> impl;
  try {
    impl = std::make_unique<Impl>(sim::parse_config(meta.at("config")), seed, collective);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(path + ": config: " + e.what());
  }
  {
    torch::NoGradGuard no_grad;
    const policy::Network loaded = reader.load_network();
    const auto src = loaded->parameters();
    auto dst = impl->net->parameters();
    for (size_t i = 0; i < dst.size(); ++i) dst[i].copy_(src[i]);
  }
  reader.load_optimizer(*impl->optimizer);
  reader.load_init_generator(impl->init_generator);
  if (impl->mappo) impl->mappo->load(path, epoch);
  impl->epoch = epoch;
  impl->episodes_done = episodes_done;
  if (meta.contains("target_epochs")) {
    impl->target_epochs = static_cast<int>(policy::checkpoint_integer(meta, path, "meta", "target_epochs", 0, kAnyInt));
  } else {
    impl->target_epochs = impl->tc.epochs;
  }
  return std::unique_ptr<Trainer>(new Trainer(std::move(impl)));
}

EpochStats Trainer::run_update() { return impl_->update(); }

EpochStats Trainer::run_epoch() {
  Impl& im = *impl_;
  const int updates = im.tc.episodes_per_epoch / im.tc.batch_episodes;
  EpochStats sum;
  const auto t0 = Clock::now();
  for (int u = 0; u < updates; ++u) {
    add_update_stats(im.update(), updates, sum);
  }
  sum.seconds = seconds_since(t0);
  sum.env_steps_per_s = sum.seconds > 0 ? sum.env_steps / sum.seconds : 0;
  sum.epoch = ++im.epoch;
  return sum;
}

void Trainer::save_checkpoint(const std::string& path) const {
  // MAPPO's critic goes beside the checkpoint, written first: the checkpoint itself stays the
  // policy that the twin and the agents load, and a crash between the two writes leaves the
  // critic of the checkpoint's epoch in place.
  if (impl_->mappo) impl_->mappo->save(path, impl_->epoch);
  policy::save_checkpoint(path, impl_->meta(), impl_->net, impl_->optimizer.get(), &impl_->init_generator);
  if (impl_->mappo) Mappo::remove_other_states(path, impl_->epoch);
}

int Trainer::epoch() const { return impl_->epoch; }
uint64_t Trainer::episodes_done() const { return impl_->episodes_done; }
int Trainer::target_epochs() const { return impl_->target_epochs; }
void Trainer::set_target_epochs(int epochs) { impl_->target_epochs = epochs; }
uint64_t Trainer::seed() const { return impl_->seed; }
const TrainConfig& Trainer::train_config() const { return impl_->tc; }
const sim::Config& Trainer::config() const { return impl_->config; }
const policy::Policy& Trainer::policy() const { return impl_->policy; }

void Trainer::set_reward_override(RewardOverride f) { impl_->rollout.set_reward_override(std::move(f)); }

std::vector<float> Trainer::flat_parameters() const {
  std::vector<float> out;
  for (const auto& p : impl_->net->parameters()) {
    const torch::Tensor c = p.detach().contiguous();
    out.insert(out.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
  return out;
}

}  // namespace isac::train
