// The Torch translation unit of isac_train: rollouts, the batched A2C update, checkpoints
// of a run and the throughput benchmark.
#include "services/train/trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "agents/policy/checkpoint.hpp"
#include "agents/policy/network.hpp"
#include "agents/policy/policy_impl.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"

namespace isac::train {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr int kMoves = sim::kNumMoves;

// Seed of the initial weights of a run.
uint64_t init_seed(uint64_t seed) { return sim::derive_seed(seed, 0, 0, 0x1417); }

}  // namespace

struct Trainer::Impl {
  Impl(const sim::Config& cfg, uint64_t run_seed)
      : config(cfg),
        model(sim::make_model(cfg)),
        tc(parse_train_config(cfg)),
        seed(run_seed),
        target_epochs(tc.episodes_per_epoch > 0 ? tc.epochs : 0),
        init_generator(policy::make_init_generator(init_seed(run_seed))),
        policy(policy::make_fresh_policy(cfg, init_generator)),
        net(policy.impl()->network),
        E(tc.batch_episodes),
        M(model.num_uavs),
        T(cfg.episode.max_steps),
        state(sim::make_batch_state(model, E)),
        actions(sim::make_batch_actions(model, E)),
        parts(std::clamp(tc.rollout_threads, 1, E)) {
    for (int p = 0; p < parts; ++p) {
      const int e0 = part_begin(p), n = part_begin(p + 1) - e0;
      actors.push_back(std::make_unique<policy::BatchActor>(policy, model, n, policy::parse_comm_mode(tc.comm)));
      new_by_parts.emplace_back(model.num_targets, 0);
    }
    optimizer = std::make_unique<torch::optim::RMSprop>(
        net->parameters(), torch::optim::RMSpropOptions(tc.learning_rate).alpha(tc.rmsprop_alpha).eps(tc.rmsprop_eps));
    const size_t R = static_cast<size_t>(E) * M;
    obs_buf.assign(static_cast<size_t>(T) * R * policy.config().input_size(), 0.0f);
    adapted_buf.assign(static_cast<size_t>(T) * R * (M - 1) * model.adapted_size, 0.0f);
    move_buf.assign(static_cast<size_t>(T) * R, 0);
    power_buf.assign(static_cast<size_t>(T) * R, 0);
    reward_buf.assign(static_cast<size_t>(T) * R, 0.0f);
    return_buf.assign(static_cast<size_t>(T) * R, 0.0f);
    step_rewards.assign(R, 0.0f);
    cells_x = std::max(1, static_cast<int>(std::ceil(cfg.area.width_m / tc.novelty_cell_m)));
    cells_y = std::max(1, static_cast<int>(std::ceil(cfg.area.height_m / tc.novelty_cell_m)));
    cells = static_cast<size_t>(cells_x) * cells_y;
    if (tc.novelty_bonus > 0) visited.assign(static_cast<size_t>(E) * cells, 0);
    comm_buf.assign(static_cast<size_t>(T) * R, 0.0f);
    covered_before.assign(state.covered.size(), 0);
  }

  // The communication bonus in force this epoch (0 before train.comm_bonus_start_epoch; from
  // the epoch counter, so a resumed run gets the same).
  double comm_bonus_now() const { return epoch >= tc.comm_bonus_start_epoch ? tc.comm_bonus : 0.0; }

  // First environment of rollout part p (p = parts: one past the last environment).
  int part_begin(int p) const { return static_cast<int>(static_cast<int64_t>(E) * p / parts); }

  // Novelty grid cell of UAV m of environment e.
  size_t cell_of(int e, int m) const {
    const double* p = &state.uav_xyz[(static_cast<size_t>(e) * M + m) * 3];
    const int cx = std::clamp(static_cast<int>(p[0] / tc.novelty_cell_m), 0, cells_x - 1);
    const int cy = std::clamp(static_cast<int>(p[1] / tc.novelty_cell_m), 0, cells_y - 1);
    return static_cast<size_t>(cy) * cells_x + cx;
  }

  // Plays the episodes of environments e0 .. e1 - 1 with `actor` (sized e1 - e0), writing
  // their rows of the rollout buffers. Disjoint ranges touch disjoint rows, environments and
  // generators, so they may run concurrently. The reward hook runs each step only when the
  // range is the whole batch.
  void roll(int e0, int e1, policy::BatchActor& actor, std::vector<int>& new_by,
            std::vector<sim::EpisodeAccumulator>& acc) {
    const bool call_hook = e0 == 0 && e1 == E;
    const size_t R = static_cast<size_t>(E) * M, r0 = static_cast<size_t>(e0) * M, r1 = static_cast<size_t>(e1) * M;
    const policy::PolicyConfig& pc = policy.config();
    const size_t in = pc.input_size(), obs_step = R * in,
                 per_row_adapted = static_cast<size_t>(M - 1) * model.adapted_size;
    const size_t adapted_step = R * per_row_adapted;
    for (int e = e0; e < e1; ++e) {
      sim::reset_env(model, state, e, sim::episode_world_seed(seed, episodes_done + e));
      actor.reset_env(e - e0, seed, episodes_done + e);
    }
    if (tc.novelty_bonus > 0) {
      std::fill(visited.begin() + static_cast<std::ptrdiff_t>(e0 * cells),
                visited.begin() + static_cast<std::ptrdiff_t>(e1 * cells), 0);
      for (int e = e0; e < e1; ++e) {
        for (int m = 0; m < M; ++m) visited[static_cast<size_t>(e) * cells + cell_of(e, m)] = 1;
      }
    }
    const int q = model.num_targets, qm = model.q_max;
    const bool agent_credit = tc.credit == "agent";
    const bool count_new = config.reward.mode == sim::RewardMode::kNewTargets;
    const double threshold_db = config.sensing.threshold_db;
    for (int t = 0; t < T; ++t) {
      for (size_t r = r0; r < r1; ++r) {
        policy::write_input_row(pc, &state.obs[r * model.obs_size],
                                t > 0 ? static_cast<int>(move_buf[(t - 1) * R + r]) : -1,
                                &obs_buf[t * obs_step + r * in]);
      }
      actor.act(state, actions, e0);
      std::memcpy(&adapted_buf[t * adapted_step + r0 * per_row_adapted], actor.last_adapted().data(),
                  sizeof(float) * (r1 - r0) * per_row_adapted);
      for (size_t r = r0; r < r1; ++r) {
        move_buf[t * R + r] = actions.move[r];
        power_buf[t * R + r] = actions.power[r];
      }
      if (agent_credit && count_new) {
        std::copy(state.covered.begin() + static_cast<std::ptrdiff_t>(e0) * q,
                  state.covered.begin() + static_cast<std::ptrdiff_t>(e1) * q,
                  covered_before.begin() + static_cast<std::ptrdiff_t>(e0) * q);
      }
      for (int e = e0; e < e1; ++e) sim::step_env(model, state, actions, e);
      for (int e = e0; e < e1; ++e) {
        acc[e].add(state.metrics[e]);
        float* row = &step_rewards[static_cast<size_t>(e) * M];
        if (!agent_credit) {
          std::fill(row, row + M, static_cast<float>(state.metrics[e].reward));
        } else if (!count_new) {
          for (int m = 0; m < M; ++m) {
            const size_t um = static_cast<size_t>(e) * M + m;
            row[m] = static_cast<float>(sim::reward_of(config.reward.mode, &state.sensed_snr_db[um * qm],
                                                       state.sensed_count[um], threshold_db));
          }
        } else {
          // A new target is shared among the UAVs that sensed it in this step.
          const uint8_t* before = &covered_before[static_cast<size_t>(e) * q];
          std::fill(new_by.begin(), new_by.end(), 0);
          for (int m = 0; m < M; ++m) {
            const size_t um = static_cast<size_t>(e) * M + m;
            for (int k = 0; k < state.sensed_count[um]; ++k) {
              const int target = state.sensed_link[um * qm + k] % q;
              if (before[target] == 0) ++new_by[target];
            }
          }
          for (int m = 0; m < M; ++m) {
            const size_t um = static_cast<size_t>(e) * M + m;
            double r = 0;
            for (int k = 0; k < state.sensed_count[um]; ++k) {
              const int target = state.sensed_link[um * qm + k] % q;
              if (before[target] == 0) r += 1.0 / new_by[target];
            }
            row[m] = static_cast<float>(r);
          }
        }
      }
      if (tc.novelty_bonus > 0) {
        for (int e = e0; e < e1; ++e) {
          float* row = &step_rewards[static_cast<size_t>(e) * M];
          float team_bonus = 0;
          for (int m = 0; m < M; ++m) {
            uint8_t& v = visited[static_cast<size_t>(e) * cells + cell_of(e, m)];
            const float b = v ? 0.0f : static_cast<float>(tc.novelty_bonus);
            v = 1;
            if (agent_credit) row[m] += b;
            team_bonus += b;
          }
          if (!agent_credit) {
            for (int m = 0; m < M; ++m) row[m] += team_bonus;
          }
        }
      }
      const double comm_bonus = comm_bonus_now();
      const bool split_comm = comm_bonus > 0 && tc.comm_bonus_power_only;
      if (comm_bonus > 0) {
        for (int e = e0; e < e1; ++e) {
          float* row =
              split_comm ? &comm_buf[t * R + static_cast<size_t>(e) * M] : &step_rewards[static_cast<size_t>(e) * M];
          if (split_comm) std::fill(row, row + M, 0.0f);
          const sim::LinkStatus* status = &state.link_status[static_cast<size_t>(e) * M * M];
          float team_bonus = 0;
          for (int m = 0; m < M; ++m) {
            int decoded = 0;
            for (int j = 0; j < M; ++j) decoded += j != m && status[m * M + j] == sim::LinkStatus::kDecoded;
            const float b = static_cast<float>(comm_bonus * decoded / (M - 1));
            if (agent_credit && !tc.comm_bonus_team) row[m] += b;
            team_bonus += b;
          }
          if (!agent_credit || tc.comm_bonus_team) {
            for (int m = 0; m < M; ++m) row[m] += team_bonus;
          }
        }
      }
      if (call_hook && reward_override) reward_override(t, state, actions, step_rewards);
      for (size_t r = r0; r < r1; ++r) reward_buf[t * R + r] = static_cast<float>(step_rewards[r] * tc.reward_scale);
    }
  }

  // One batch: rollout without autograd, then one batched forward + backward + step.
  EpochStats update() {
    EpochStats st;
    const auto t0 = Clock::now();
    const size_t R = static_cast<size_t>(E) * M;
    std::vector<sim::EpisodeAccumulator> acc(E, sim::EpisodeAccumulator(config.reward.discount));
    // The comm curriculum depends only on the epoch counter, so a resumed run hears the same.
    const policy::CommMode hears =
        epoch < tc.comm_perfect_epochs ? policy::CommMode::kPerfect : policy::parse_comm_mode(tc.comm);
    for (auto& a : actors) a->set_comm(hears);
    // The reward hook sees the whole batch at each step, so it keeps the rollout in one part.
    if (parts == 1 || reward_override) {
      if (parts > 1 && !whole_actor) {
        whole_actor = std::make_unique<policy::BatchActor>(policy, model, E, policy::parse_comm_mode(tc.comm));
      }
      policy::BatchActor& actor = parts == 1 ? *actors[0] : *whole_actor;
      actor.set_comm(hears);
      roll(0, E, actor, new_by_parts[0], acc);
    } else {
      // Part 0 on this thread, the others on their own; the first failure is rethrown here.
      std::exception_ptr failure;
      std::mutex failure_mu;
      const auto roll_part = [&](int p) {
        try {
          roll(part_begin(p), part_begin(p + 1), *actors[p], new_by_parts[p], acc);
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
    episodes_done += E;
    // Discounted returns G_t = r_t + gamma G_{t+1}, G_T = 0 (every episode ends in the batch).
    const double gamma = config.reward.discount;
    for (size_t r = 0; r < R; ++r) {
      double g = 0;
      for (int t = T - 1; t >= 0; --t)
        return_buf[t * R + r] = static_cast<float>(g = reward_buf[t * R + r] + gamma * g);
    }
    const bool split_comm = comm_bonus_now() > 0 && tc.comm_bonus_power_only;
    if (split_comm) {  // returns of the (scaled) communication bonus, in place
      for (size_t r = 0; r < R; ++r) {
        double g = 0;
        for (int t = T - 1; t >= 0; --t)
          comm_buf[t * R + r] = static_cast<float>(g = comm_buf[t * R + r] * tc.reward_scale + gamma * g);
      }
    }
    const auto t1 = Clock::now();
    st.rollout_seconds = std::chrono::duration<double>(t1 - t0).count();

    // The update: one recomputation of the whole rollout with autograd.
    const size_t in = policy.config().input_size();
    const int64_t rows = static_cast<int64_t>(R), P = model.num_powers;
    const torch::Tensor obs = torch::from_blob(obs_buf.data(), {T, rows, static_cast<int64_t>(in)});
    const torch::Tensor adapted = torch::from_blob(adapted_buf.data(), {T, rows, M - 1, model.adapted_size});
    const torch::Tensor moves = torch::from_blob(move_buf.data(), {T * rows, 1}, torch::kLong);
    const torch::Tensor powers = torch::from_blob(power_buf.data(), {T * rows, 1}, torch::kLong);
    torch::Tensor returns = torch::from_blob(return_buf.data(), {T * rows});
    const policy::NetOutput out = net->sequence(obs, adapted);
    const torch::Tensor logp_mov = torch::log_softmax(out.logits.narrow(1, 0, kMoves), 1);
    const torch::Tensor logp_pow = torch::log_softmax(out.logits.narrow(1, kMoves, P), 1);
    const torch::Tensor value = out.logits.select(1, kMoves + P);
    const torch::Tensor logp_mov_a = logp_mov.gather(1, moves).squeeze(1),
                        logp_pow_a = logp_pow.gather(1, powers).squeeze(1);
    torch::Tensor gae;
    if (tc.gae_lambda < 1.0) {
      // GAE over the detached values; the value target becomes A_t + V_t.
      const torch::Tensor v = value.detach().contiguous();
      const float* vp = v.data_ptr<float>();
      gae = torch::empty({T * rows});
      float* ap = gae.data_ptr<float>();
      const double gl = gamma * tc.gae_lambda;
      for (size_t r = 0; r < R; ++r) {
        double a = 0;
        for (int t = T - 1; t >= 0; --t) {
          const double v_next = t + 1 < T ? vp[(t + 1) * R + r] : 0.0;
          const double delta = reward_buf[t * R + r] + gamma * v_next - vp[t * R + r];
          ap[t * R + r] = static_cast<float>(a = delta + gl * a);
        }
      }
      returns = gae + v;
    }
    const torch::Tensor advantage = returns - value;
    // (1/T') sum over agents and steps: a mean over rows times M.
    const double agents = M;
    torch::Tensor weight = gae.defined() ? gae : advantage.detach();
    if (tc.normalize_advantage) weight = (weight - weight.mean()) / (weight.std() + 1e-8);
    torch::Tensor policy_loss;
    if (split_comm) {
      torch::Tensor w_pow = torch::from_blob(comm_buf.data(), {T * rows}).clone();
      w_pow = w_pow - w_pow.mean();
      if (tc.normalize_advantage) w_pow = w_pow / (w_pow.std() + 1e-8);
      policy_loss = -(logp_mov_a * weight + logp_pow_a * w_pow * tc.comm_bonus_power_weight).mean() * agents;
    } else {
      policy_loss = -((logp_mov_a + logp_pow_a) * weight).mean() * agents;
    }
    const torch::Tensor value_loss = advantage.pow(2).mean() * agents;
    const torch::Tensor entropy = -((logp_mov.exp() * logp_mov).sum(1) + (logp_pow.exp() * logp_pow).sum(1)).mean();
    torch::Tensor loss = policy_loss + tc.value_coef * value_loss;
    if (tc.entropy_coef != 0) loss = loss - tc.entropy_coef * agents * entropy;
    optimizer->zero_grad();
    loss.backward();
    if (tc.grad_clip_norm > 0) {
      st.grad_norm = torch::nn::utils::clip_grad_norm_(net->parameters(), tc.grad_clip_norm);
    }
    optimizer->step();
    st.update_seconds = seconds_since(t1);

    st.episodes = E;
    st.updates = 1;
    st.env_steps = static_cast<long>(E) * T;
    st.policy_loss = policy_loss.item<double>();
    st.value_loss = value_loss.item<double>();
    st.entropy = entropy.item<double>();
    st.total_loss = loss.item<double>();
    for (const auto& a : acc) {
      const sim::EpisodeResult r = a.result();
      st.coverage += r.coverage / E;
      st.instant_coverage += r.instant_coverage_mean / E;
      st.discounted_reward += r.discounted_reward / E;
      st.efficiency += r.efficiency / E;
    }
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
  int E, M, T;
  sim::BatchState state;
  sim::BatchActions actions;
  // Rollout parts (threads), their actors and scratch; a whole-batch actor for the reward hook.
  int parts;
  std::vector<std::unique_ptr<policy::BatchActor>> actors;
  std::vector<std::vector<int>> new_by_parts;
  std::unique_ptr<policy::BatchActor> whole_actor;
  // Per (step, env, uav) scaled rewards and returns; the unscaled rewards of one step.
  std::vector<float> obs_buf, adapted_buf, reward_buf, return_buf, step_rewards;
  // Communication bonus per (step, env, uav), then its returns (comm_bonus_power_only).
  std::vector<float> comm_buf;
  // Coverage before the step (agent credit; new_by_parts count the UAVs per new target).
  std::vector<uint8_t> covered_before;
  RewardOverride reward_override;
  // Novelty grid: size and the cells visited in each environment this episode.
  int cells_x = 1, cells_y = 1;
  size_t cells = 1;
  std::vector<uint8_t> visited;
  std::vector<int64_t> move_buf, power_buf;
};

Trainer::Trainer(const sim::Config& config, uint64_t seed) : impl_(std::make_unique<Impl>(config, seed)) {}
Trainer::Trainer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Trainer::~Trainer() = default;

std::unique_ptr<Trainer> Trainer::resume(const std::string& path) {
  const policy::CheckpointReader reader(path);
  const nlohmann::json& meta = reader.meta();
  if (!meta.contains("seed") || !meta.contains("epoch") || !meta.contains("episodes_done")) {
    throw std::runtime_error("checkpoint \"" + path + "\": holds no training state");
  }
  auto impl = std::make_unique<Impl>(sim::parse_config(meta.at("config")), meta.at("seed").get<uint64_t>());
  {
    torch::NoGradGuard no_grad;
    const policy::Network loaded = reader.load_network();
    const auto src = loaded->parameters();
    auto dst = impl->net->parameters();
    for (size_t i = 0; i < dst.size(); ++i) dst[i].copy_(src[i]);
  }
  reader.load_optimizer(*impl->optimizer);
  reader.load_init_generator(impl->init_generator);
  impl->epoch = meta.at("epoch").get<int>();
  impl->episodes_done = meta.at("episodes_done").get<uint64_t>();
  impl->target_epochs = meta.value("target_epochs", impl->tc.epochs);
  return std::unique_ptr<Trainer>(new Trainer(std::move(impl)));
}

EpochStats Trainer::run_update() { return impl_->update(); }

EpochStats Trainer::run_epoch() {
  Impl& im = *impl_;
  const int updates = im.tc.episodes_per_epoch / im.tc.batch_episodes;
  EpochStats sum;
  const auto t0 = Clock::now();
  for (int u = 0; u < updates; ++u) {
    const EpochStats s = im.update();
    sum.episodes += s.episodes;
    sum.updates += 1;
    sum.env_steps += s.env_steps;
    sum.rollout_seconds += s.rollout_seconds;
    sum.update_seconds += s.update_seconds;
    sum.coverage += s.coverage / updates;
    sum.instant_coverage += s.instant_coverage / updates;
    sum.discounted_reward += s.discounted_reward / updates;
    sum.efficiency += s.efficiency / updates;
    sum.policy_loss += s.policy_loss / updates;
    sum.value_loss += s.value_loss / updates;
    sum.entropy += s.entropy / updates;
    sum.total_loss += s.total_loss / updates;
    sum.grad_norm += s.grad_norm / updates;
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
  policy::UavActor uav(trainer.policy(), model.num_uavs);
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
