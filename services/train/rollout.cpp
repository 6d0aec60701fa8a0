// Rollout of the trainer: one batch of episodes played and recorded, part by part.
#include "services/train/rollout.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>

#include "services/train/global_state.hpp"

namespace isac::train {

Rollout::Rollout(const sim::Config& config, const sim::Model& model, const TrainConfig& tc,
                 const policy::Policy& policy, int envs, int first_episode)
    : model_(model),
      tc_(tc),
      policy_(policy),
      discount_(config.reward.discount),
      envs_(envs),
      first_episode_(first_episode),
      num_uavs_(model.num_uavs),
      steps_(config.episode.max_steps),
      state_(sim::make_batch_state(model, envs)),
      actions_(sim::make_batch_actions(model, envs)),
      parts_(std::clamp(tc.rollout_threads, 1, envs)),
      shaper_(config, model, tc, envs) {
  for (int p = 0; p < parts_; ++p) {
    const int e0 = part_begin(p), n = part_begin(p + 1) - e0;
    actors_.push_back(std::make_unique<policy::BatchActor>(policy, model, n, tc.comm));
    sensed_by_parts_.emplace_back(model.num_targets, 0);
  }
  const size_t R = rows(), T = static_cast<size_t>(steps_);
  buffers_.obs.assign(T * R * policy.config().input_size(), 0.0f);
  buffers_.adapted.assign(T * R * model.num_message_slots * model.adapted_size, 0.0f);
  buffers_.move.assign(T * R, 0);
  buffers_.power.assign(T * R, 0);
  buffers_.reward.assign(T * R, 0.0f);
  buffers_.comm.assign(T * R, 0.0f);
  step_rewards_.assign(R, 0.0f);
  covered_before_.assign(state_.covered.size(), 0);
  if (tc.imitation != Imitation::kNone) teacher_ = std::make_unique<Teacher>(tc, model, envs, steps_);
  mappo_ = tc.algorithm == Algorithm::kMappo;
  if (mappo_) {
    chunks_ = chunk_layout(tc, steps_);
    buffers_.logp_move.assign(T * R, 0.0f);
    buffers_.logp_power.assign(T * R, 0.0f);
    if (tc.critic == CriticInput::kCentralised) {
      global_state_size_ = global_state_size(model, tc.critic_grid);
      buffers_.global_state.assign(T * R * global_state_size_, 0.0f);
    }
    const size_t s = static_cast<size_t>(model.message_size), K = static_cast<size_t>(chunks_.count);
    buffers_.chunk_obs_h.assign(K * R * s, 0.0f);
    buffers_.chunk_obs_c.assign(K * R * s, 0.0f);
    buffers_.chunk_msg_h.assign(K * R * model.num_message_slots * s, 0.0f);
    buffers_.chunk_msg_c.assign(K * R * model.num_message_slots * s, 0.0f);
  }
}

ChunkLayout chunk_layout(const TrainConfig& tc, int steps) {
  ChunkLayout c;
  c.length = tc.data_chunk_length > 0 && tc.data_chunk_length < steps ? tc.data_chunk_length : steps;
  c.count = (steps + c.length - 1) / c.length;
  return c;
}

Rollout::~Rollout() = default;

// Disjoint ranges touch disjoint rows, environments and generators, so they may run
// concurrently. The reward override runs each step only when the range is the whole batch.
void Rollout::roll(const Curriculum& plan, uint64_t episodes_done, uint64_t seed, int e0, int e1,
                   policy::BatchActor& actor, std::vector<int>& sensed_by, std::vector<sim::EpisodeAccumulator>& acc) {
  const bool call_hook = e0 == 0 && e1 == envs_;
  const int M = num_uavs_;
  const bool imitating = plan.imitating(), teacher_flies = plan.teacher_flies();
  for (int e = e0; e < e1; ++e) {
    const uint64_t episode = episodes_done + first_episode_ + e;  // the index in the whole batch
    sim::reset_env(model_, state_, e, sim::episode_world_seed(seed, episode));
    actor.reset_env(e - e0, seed, episode);
    shaper_.reset_env(e, state_);
    if (imitating) teacher_->reset_env(e, seed, episode);
  }
  const double comm_bonus = plan.comm_bonus();
  for (int t = 0; t < steps_; ++t) {
    record_inputs(t, e0, e1);
    const size_t r0 = static_cast<size_t>(e0) * M, r1 = static_cast<size_t>(e1) * M;
    // The teacher's labels on the swarm's state (DAgger's, or behaviour cloning's).
    if (imitating) teacher_->label(t, r0, r1, state_);
    if (mappo_) record_critic_inputs(t, e0, e1, actor);
    actor.act(state_, actions_, e0);
    if (mappo_) record_log_probs(t, e0, e1, actor);
    if (teacher_flies) {
      // Behaviour cloning: the teacher's moves are flown (and recorded as the moves taken).
      teacher_->fly(t, r0, r1, actions_);
      for (size_t r = r0; r < r1; ++r) actor.set_previous_move(static_cast<int>(r - r0), actions_.move[r]);
    }
    record_actions(t, e0, e1, actor);
    if (shaper_.needs_covered_before()) {
      const int q = model_.num_targets;
      std::copy(state_.covered.begin() + static_cast<std::ptrdiff_t>(e0) * q,
                state_.covered.begin() + static_cast<std::ptrdiff_t>(e1) * q,
                covered_before_.begin() + static_cast<std::ptrdiff_t>(e0) * q);
    }
    for (int e = e0; e < e1; ++e) sim::step_env(model_, state_, actions_, e);
    for (int e = e0; e < e1; ++e) {
      acc[e].add(state_.metrics[e]);
      const size_t row = static_cast<size_t>(e) * M;
      float* comm_row = comm_bonus > 0 && tc_.comm_bonus_power_only ? &buffers_.comm[t * rows() + row] : nullptr;
      shaper_.shape(e, state_, &covered_before_[static_cast<size_t>(e) * model_.num_targets], comm_bonus, sensed_by,
                    &step_rewards_[row], comm_row);
    }
    if (call_hook && reward_override_) reward_override_(t, state_, actions_, step_rewards_);
    for (size_t r = r0; r < r1; ++r) {
      buffers_.reward[t * rows() + r] = static_cast<float>(step_rewards_[r] * tc_.reward_scale);
    }
  }
}

void Rollout::record_inputs(int t, int e0, int e1) {
  const policy::PolicyConfig& pc = policy_.config();
  const size_t R = rows(), in = pc.input_size();
  const int M = num_uavs_;
  for (size_t r = static_cast<size_t>(e0) * M; r < static_cast<size_t>(e1) * M; ++r) {
    const policy::InputContext context{t > 0 ? static_cast<int>(buffers_.move[(t - 1) * R + r]) : -1, t,
                                       static_cast<int>(r % M)};
    policy::write_input_row(pc, &state_.obs[r * model_.obs_size], context, &buffers_.obs[(t * R + r) * in]);
  }
}

void Rollout::record_actions(int t, int e0, int e1, const policy::BatchActor& actor) {
  const size_t R = rows(), r0 = static_cast<size_t>(e0) * num_uavs_, r1 = static_cast<size_t>(e1) * num_uavs_;
  const size_t per_row_adapted = static_cast<size_t>(model_.num_message_slots) * model_.adapted_size;
  std::memcpy(&buffers_.adapted[(t * R + r0) * per_row_adapted], actor.last_adapted().data(),
              sizeof(float) * (r1 - r0) * per_row_adapted);
  for (size_t r = r0; r < r1; ++r) {
    buffers_.move[t * R + r] = actions_.move[r];
    buffers_.power[t * R + r] = actions_.power[r];
  }
}

void Rollout::record_critic_inputs(int t, int e0, int e1, const policy::BatchActor& actor) {
  const size_t R = rows(), M = static_cast<size_t>(num_uavs_);
  if (global_state_size_ > 0) {
    for (int e = e0; e < e1; ++e) {
      write_global_state(model_, state_, e, t, steps_, tc_.critic_grid,
                         &buffers_.global_state[(t * R + e * M) * global_state_size_]);
    }
  }
  if (t % chunks_.length != 0) return;
  const size_t k = static_cast<size_t>(t / chunks_.length), s = static_cast<size_t>(model_.message_size);
  const size_t slots = static_cast<size_t>(model_.num_message_slots), r0 = static_cast<size_t>(e0) * M;
  actor.copy_lstm_states(&buffers_.chunk_obs_h[(k * R + r0) * s], &buffers_.chunk_obs_c[(k * R + r0) * s],
                         &buffers_.chunk_msg_h[(k * R + r0) * slots * s],
                         &buffers_.chunk_msg_c[(k * R + r0) * slots * s]);
}

void Rollout::record_log_probs(int t, int e0, int e1, const policy::BatchActor& actor) {
  const size_t R = rows(), r0 = static_cast<size_t>(e0) * num_uavs_, r1 = static_cast<size_t>(e1) * num_uavs_;
  const size_t P = static_cast<size_t>(model_.num_powers);
  const std::vector<double>& move_probs = actor.last_move_probs();
  const std::vector<double>& power_probs = actor.last_power_probs();
  for (size_t r = r0; r < r1; ++r) {
    const size_t local = r - r0;
    buffers_.logp_move[t * R + r] = static_cast<float>(std::log(move_probs[local * sim::kNumMoves + actions_.move[r]]));
    buffers_.logp_power[t * R + r] = static_cast<float>(std::log(power_probs[local * P + actions_.power[r]]));
  }
}

std::vector<sim::EpisodeAccumulator> Rollout::play(int epoch, uint64_t episodes_done, uint64_t seed) {
  const Curriculum plan{tc_, epoch};
  std::vector<sim::EpisodeAccumulator> acc(envs_, sim::EpisodeAccumulator(discount_));
  // The comm curriculum depends only on the epoch counter, so a resumed run hears the same.
  const policy::CommMode hears = plan.hears();
  for (auto& a : actors_) a->set_comm(hears);
  if (parts_ == 1 || reward_override_) {
    if (parts_ > 1 && !whole_actor_) {
      whole_actor_ = std::make_unique<policy::BatchActor>(policy_, model_, envs_, tc_.comm);
    }
    policy::BatchActor& actor = parts_ == 1 ? *actors_[0] : *whole_actor_;
    actor.set_comm(hears);
    roll(plan, episodes_done, seed, 0, envs_, actor, sensed_by_parts_[0], acc);
    return acc;
  }
  // Part 0 on this thread, the others on their own; the first failure is rethrown here.
  std::exception_ptr failure;
  std::mutex failure_mu;
  const auto roll_part = [&](int p) {
    try {
      roll(plan, episodes_done, seed, part_begin(p), part_begin(p + 1), *actors_[p], sensed_by_parts_[p], acc);
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mu);
      if (!failure) failure = std::current_exception();
    }
  };
  std::vector<std::thread> workers;
  for (int p = 1; p < parts_; ++p) workers.emplace_back(roll_part, p);
  roll_part(0);
  for (auto& w : workers) w.join();
  if (failure) std::rethrow_exception(failure);
  return acc;
}

}  // namespace isac::train
