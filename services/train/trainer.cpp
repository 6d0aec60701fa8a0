// The Torch translation unit of isac_train: rollouts, the batched A2C update, checkpoints
// of a run and the throughput benchmark.
#include "services/train/trainer.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "agents/policy/checkpoint.hpp"
#include "agents/policy/network.hpp"
#include "agents/policy/policy_impl.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"
#include "services/train/returns.hpp"
#include "services/train/reward_shaping.hpp"
#include "services/train/teacher.hpp"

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
        state(sim::make_batch_state(model, E)),
        actions(sim::make_batch_actions(model, E)),
        parts(std::clamp(tc.rollout_threads, 1, E)),
        shaper(cfg, model, tc, E) {
    for (int p = 0; p < parts; ++p) {
      const int e0 = part_begin(p), n = part_begin(p + 1) - e0;
      actors.push_back(std::make_unique<policy::BatchActor>(policy, model, n, tc.comm));
      sensed_by_parts.emplace_back(model.num_targets, 0);
    }
    optimizer = std::make_unique<torch::optim::RMSprop>(
        net->parameters(), torch::optim::RMSpropOptions(tc.learning_rate).alpha(tc.rmsprop_alpha).eps(tc.rmsprop_eps));
    const size_t R = static_cast<size_t>(E) * M;
    obs_buf.assign(static_cast<size_t>(T) * R * policy.config().input_size(), 0.0f);
    adapted_buf.assign(static_cast<size_t>(T) * R * model.num_message_slots * model.adapted_size, 0.0f);
    move_buf.assign(static_cast<size_t>(T) * R, 0);
    power_buf.assign(static_cast<size_t>(T) * R, 0);
    reward_buf.assign(static_cast<size_t>(T) * R, 0.0f);
    return_buf.assign(static_cast<size_t>(T) * R, 0.0f);
    step_rewards.assign(R, 0.0f);
    comm_buf.assign(static_cast<size_t>(T) * R, 0.0f);
    covered_before.assign(state.covered.size(), 0);
    if (tc.imitation != Imitation::kNone) teacher = std::make_unique<Teacher>(tc, model, E, T);
  }

  // Whether the teacher's term applies this epoch (from the epoch counter: resume-safe).
  bool imitating() const { return tc.imitation != Imitation::kNone && epoch < tc.imitation_epochs; }

  // Whether the teacher's moves are flown this epoch (behaviour cloning).
  bool teacher_flies() const { return imitating() && epoch < tc.imitation_teacher_epochs; }

  // The weight of the policy-gradient term this epoch: 0 while the teacher flies (the taken
  // moves are not the policy's), imitation_rl_weight in the DAgger epochs, else 1.
  double policy_term_weight() const {
    if (teacher_flies()) return 0;
    return imitating() ? tc.imitation_rl_weight : 1;
  }

  // The communication bonus in force this epoch (0 before train.comm_bonus_start_epoch; from
  // the epoch counter, so a resumed run gets the same).
  double comm_bonus_now() const { return epoch >= tc.comm_bonus_start_epoch ? tc.comm_bonus : 0.0; }

  // First environment of rollout part p (p = parts: one past the last environment).
  int part_begin(int p) const { return static_cast<int>(static_cast<int64_t>(E) * p / parts); }

  // Plays the episodes of environments e0 .. e1 - 1 with `actor` (sized e1 - e0), writing
  // their rows of the rollout buffers. Disjoint ranges touch disjoint rows, environments and
  // generators, so they may run concurrently. The reward hook runs each step only when the
  // range is the whole batch.
  void roll(int e0, int e1, policy::BatchActor& actor, std::vector<int>& sensed_by,
            std::vector<sim::EpisodeAccumulator>& acc) {
    const bool call_hook = e0 == 0 && e1 == E;
    for (int e = e0; e < e1; ++e) {
      const uint64_t episode = episodes_done + first_episode + e;  // the index in the whole batch
      sim::reset_env(model, state, e, sim::episode_world_seed(seed, episode));
      actor.reset_env(e - e0, seed, episode);
      shaper.reset_env(e, state);
      if (imitating()) teacher->reset_env(e, seed, episode);
    }
    const double comm_bonus = comm_bonus_now();
    for (int t = 0; t < T; ++t) {
      record_inputs(t, e0, e1);
      const size_t r0 = static_cast<size_t>(e0) * M, r1 = static_cast<size_t>(e1) * M;
      // The teacher's labels on the swarm's state (DAgger's, or behaviour cloning's).
      if (imitating()) teacher->label(t, r0, r1, state);
      actor.act(state, actions, e0);
      if (teacher_flies()) {
        // Behaviour cloning: the teacher's moves are flown (and recorded as the moves taken).
        teacher->fly(t, r0, r1, actions);
        for (size_t r = r0; r < r1; ++r) actor.set_previous_move(static_cast<int>(r - r0), actions.move[r]);
      }
      record_actions(t, e0, e1, actor);
      if (shaper.needs_covered_before()) {
        const int q = model.num_targets;
        std::copy(state.covered.begin() + static_cast<std::ptrdiff_t>(e0) * q,
                  state.covered.begin() + static_cast<std::ptrdiff_t>(e1) * q,
                  covered_before.begin() + static_cast<std::ptrdiff_t>(e0) * q);
      }
      for (int e = e0; e < e1; ++e) sim::step_env(model, state, actions, e);
      for (int e = e0; e < e1; ++e) {
        acc[e].add(state.metrics[e]);
        const size_t row = static_cast<size_t>(e) * M;
        float* comm_row = comm_bonus > 0 && tc.comm_bonus_power_only ? &comm_buf[t * rows() + row] : nullptr;
        shaper.shape(e, state, &covered_before[static_cast<size_t>(e) * model.num_targets], comm_bonus, sensed_by,
                     &step_rewards[row], comm_row);
      }
      if (call_hook && reward_override) reward_override(t, state, actions, step_rewards);
      for (size_t r = static_cast<size_t>(e0) * M; r < static_cast<size_t>(e1) * M; ++r) {
        reward_buf[t * rows() + r] = static_cast<float>(step_rewards[r] * tc.reward_scale);
      }
    }
  }

  // Rows of the rollout buffers per step (one per environment and UAV).
  size_t rows() const { return static_cast<size_t>(E) * M; }

  // Records the network inputs of step t of environments e0 .. e1 - 1 (with the previous move).
  void record_inputs(int t, int e0, int e1) {
    const policy::PolicyConfig& pc = policy.config();
    const size_t R = rows(), in = pc.input_size();
    for (size_t r = static_cast<size_t>(e0) * M; r < static_cast<size_t>(e1) * M; ++r) {
      const policy::InputContext context{t > 0 ? static_cast<int>(move_buf[(t - 1) * R + r]) : -1, t,
                                         static_cast<int>(r % M)};
      policy::write_input_row(pc, &state.obs[r * model.obs_size], context, &obs_buf[(t * R + r) * in]);
    }
  }

  // Records the adapted messages the actor saw at step t and the actions it took.
  void record_actions(int t, int e0, int e1, const policy::BatchActor& actor) {
    const size_t R = rows(), r0 = static_cast<size_t>(e0) * M, r1 = static_cast<size_t>(e1) * M;
    const size_t per_row_adapted = static_cast<size_t>(model.num_message_slots) * model.adapted_size;
    std::memcpy(&adapted_buf[(t * R + r0) * per_row_adapted], actor.last_adapted().data(),
                sizeof(float) * (r1 - r0) * per_row_adapted);
    for (size_t r = r0; r < r1; ++r) {
      move_buf[t * R + r] = actions.move[r];
      power_buf[t * R + r] = actions.power[r];
    }
  }

  // Plays the batch's episodes, in rollout parts on their own threads unless the reward hook
  // needs the whole batch each step; returns the episodes' metrics.
  std::vector<sim::EpisodeAccumulator> play_batch() {
    std::vector<sim::EpisodeAccumulator> acc(E, sim::EpisodeAccumulator(config.reward.discount));
    // The comm curriculum depends only on the epoch counter, so a resumed run hears the same.
    const policy::CommMode hears = epoch < tc.comm_perfect_epochs ? policy::CommMode::kPerfect : tc.comm;
    for (auto& a : actors) a->set_comm(hears);
    if (parts == 1 || reward_override) {
      if (parts > 1 && !whole_actor) whole_actor = std::make_unique<policy::BatchActor>(policy, model, E, tc.comm);
      policy::BatchActor& actor = parts == 1 ? *actors[0] : *whole_actor;
      actor.set_comm(hears);
      roll(0, E, actor, sensed_by_parts[0], acc);
    } else {
      // Part 0 on this thread, the others on their own; the first failure is rethrown here.
      std::exception_ptr failure;
      std::mutex failure_mu;
      const auto roll_part = [&](int p) {
        try {
          roll(part_begin(p), part_begin(p + 1), *actors[p], sensed_by_parts[p], acc);
        } catch (...) {
          std::lock_guard<std::mutex> lock(failure_mu);
          if (!failure) failure = std::current_exception();
        }
      };
      std::vector<std::thread> workers;
      for (int p = 1; p < parts; ++p) workers.emplace_back(roll_part, p);
      roll_part(0);
      for (auto& w : workers) w.join();
      if (failure) std::rethrow_exception(failure);
    }
    episodes_done += B;
    return acc;
  }

  // Whether the comm bonus of this epoch trains the power head apart (comm_buf).
  bool split_comm() const { return comm_bonus_now() > 0 && tc.comm_bonus_power_only; }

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
    const double gamma = config.reward.discount;
    const int64_t R = static_cast<int64_t>(rows()), P = model.num_powers, TR = T * R;
    const int64_t in = static_cast<int64_t>(policy.config().input_size());
    const torch::Tensor obs = torch::from_blob(obs_buf.data(), {T, R, in});
    const torch::Tensor adapted =
        torch::from_blob(adapted_buf.data(), {T, R, model.num_message_slots, model.adapted_size});
    const torch::Tensor moves = torch::from_blob(move_buf.data(), {TR, 1}, torch::kLong);
    const torch::Tensor powers = torch::from_blob(power_buf.data(), {TR, 1}, torch::kLong);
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
      gae_advantages(reward_buf.data(), v.data_ptr<float>(), T, rows(), gamma, tc.gae_lambda, gae.data_ptr<float>());
      returns = gae + v;
    }
    const torch::Tensor advantage = returns - value;
    const double agents = M;
    torch::Tensor weight, w_pow;
    if (first_pass) {
      weight = gae.defined() ? gae : advantage.detach();
      if (tc.normalize_advantage) weight = (weight - batch_mean(weight)) / (batch_std(weight) + 1e-8);
      if (split_comm()) {
        w_pow = torch::from_blob(comm_buf.data(), {TR}).clone();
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
    if (const double w = policy_term_weight(); w != 1) l.policy = l.policy * w;
    l.value = advantage.pow(2).mean() * agents;
    l.entropy = -((logp_mov.exp() * logp_mov).sum(1) + (logp_pow.exp() * logp_pow).sum(1)).mean();
    l.total = l.policy + tc.value_coef * l.value;
    if (tc.entropy_coef != 0) l.total = l.total - tc.entropy_coef * agents * l.entropy;
    if (imitating()) {
      // from_blob takes a mutable pointer; the labels are only read.
      auto& labels = const_cast<std::vector<int64_t>&>(teacher->moves());
      l.imitation = -logp_mov.gather(1, torch::from_blob(labels.data(), {TR, 1}, torch::kLong)).mean();
      l.total = l.total + tc.imitation_coef * agents * l.imitation;
      if (tc.imitation_power) {
        auto& power_labels = const_cast<std::vector<int64_t>&>(teacher->powers());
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
    EpochStats st;
    st.episodes = E;
    st.updates = 1;
    st.env_steps = static_cast<long>(E) * T;
    st.policy_loss = l.policy.item<double>();
    st.value_loss = l.value.item<double>();
    st.entropy = l.entropy.item<double>();
    st.total_loss = l.total.item<double>();
    if (l.imitation.defined()) {
      st.imitation_loss = l.imitation.item<double>();
      st.teacher_agreement = teacher->agreement(move_buf);
    }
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

  // The learning rate of this epoch (train.imitation_learning_rate while imitating).
  double learning_rate_now() const {
    return imitating() && tc.imitation_learning_rate > 0 ? tc.imitation_learning_rate : tc.learning_rate;
  }

  // One batch: rollout without autograd, returns, then one batched forward + backward + step.
  EpochStats update() {
    const auto t0 = Clock::now();
    for (auto& group : optimizer->param_groups()) {
      static_cast<torch::optim::RMSpropOptions&>(group.options()).lr(learning_rate_now());
    }
    const std::vector<sim::EpisodeAccumulator> acc = play_batch();
    const double gamma = config.reward.discount;
    discounted_returns(reward_buf.data(), T, rows(), gamma, 1.0, return_buf.data());
    // The (scaled) communication bonus' returns, in place.
    if (split_comm()) discounted_returns(comm_buf.data(), T, rows(), gamma, tc.reward_scale, comm_buf.data());
    const auto t1 = Clock::now();
    double grad_norm = 0;
    Losses l;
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
  std::unique_ptr<torch::optim::RMSprop> optimizer;
  // The ranks of a data-parallel run (nullptr in one process, or with one rank).
  Collective* collective;
  // The whole batch's episodes per update, and this rank's first of them.
  int B, first_episode;
  // This rank's environments, UAVs and steps per episode.
  int E, M, T;
  // Milliseconds of the last gradient all-reduce, and of waiting for every rank before it.
  double allreduce_ms = 0, allreduce_wait_ms = 0;
  sim::BatchState state;
  sim::BatchActions actions;
  // Rollout parts (threads), their actors and scratch; a whole-batch actor for the reward hook.
  int parts;
  // Credit and bonuses of each step's reward.
  RewardShaper shaper;
  std::vector<std::unique_ptr<policy::BatchActor>> actors;
  std::vector<std::vector<int>> sensed_by_parts;
  std::unique_ptr<policy::BatchActor> whole_actor;
  // Per (step, env, uav) scaled rewards and returns; the unscaled rewards of one step.
  std::vector<float> obs_buf, adapted_buf, reward_buf, return_buf, step_rewards;
  // Communication bonus per (step, env, uav), then its returns (comm_bonus_power_only).
  std::vector<float> comm_buf;
  // Coverage before the step (agent credit of new targets).
  std::vector<uint8_t> covered_before;
  RewardOverride reward_override;
  std::vector<int64_t> move_buf, power_buf;
  // The scripted teacher and its labels (train.imitation; null without one).
  std::unique_ptr<Teacher> teacher;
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
  policy::save_checkpoint(path, impl_->meta(), impl_->net, impl_->optimizer.get(), &impl_->init_generator);
}

int Trainer::epoch() const { return impl_->epoch; }
uint64_t Trainer::episodes_done() const { return impl_->episodes_done; }
int Trainer::target_epochs() const { return impl_->target_epochs; }
void Trainer::set_target_epochs(int epochs) { impl_->target_epochs = epochs; }
uint64_t Trainer::seed() const { return impl_->seed; }
const TrainConfig& Trainer::train_config() const { return impl_->tc; }
const sim::Config& Trainer::config() const { return impl_->config; }
const policy::Policy& Trainer::policy() const { return impl_->policy; }

void Trainer::set_reward_override(RewardOverride f) { impl_->reward_override = std::move(f); }

std::vector<float> Trainer::flat_parameters() const {
  std::vector<float> out;
  for (const auto& p : impl_->net->parameters()) {
    const torch::Tensor c = p.detach().contiguous();
    out.insert(out.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
  return out;
}

TrainBench bench_training(sim::Config config, int envs, int updates, uint64_t seed) {
  config.train["batch_episodes"] = envs;
  config.train["episodes_per_epoch"] = envs;
  Trainer trainer(config, seed);
  trainer.run_update();  // warm-up
  TrainBench b;
  b.envs = envs;
  b.updates = updates;
  b.threads = trainer.train_config().threads;
  b.rollout_threads = std::clamp(trainer.train_config().rollout_threads, 1, envs);
  b.parameters = trainer.policy().num_parameters();
  const auto t0 = Clock::now();
  for (int u = 0; u < updates; ++u) {
    const EpochStats s = trainer.run_update();
    b.env_steps += s.env_steps;
    b.rollout_seconds += s.rollout_seconds;
    b.update_seconds += s.update_seconds;
  }
  b.seconds = seconds_since(t0);
  b.env_steps_per_s = b.seconds > 0 ? b.env_steps / b.seconds : 0;
  // One UAV's decision at batch 1.
  const sim::Model model = sim::make_model(config);
  policy::UavActor uav(trainer.policy(), model.num_uavs, policy::PowerMode::kLearned, model.num_message_slots);
  sim::BatchState state = sim::make_batch_state(model, 1);
  sim::reset_env(model, state, 0, sim::episode_world_seed(seed, 0));
  uav.reset(seed, 0, 0);
  const int reps = 2000;
  for (int i = 0; i < 100; ++i) uav.act(state.obs.data(), state.adapted.data());
  const auto t1 = Clock::now();
  for (int i = 0; i < reps; ++i) uav.act(state.obs.data(), state.adapted.data());
  b.uav_decision_us = 1e6 * seconds_since(t1) / reps;
  return b;
}

}  // namespace isac::train
