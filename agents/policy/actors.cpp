// The actors: rows of agents with LSTM states advanced by one no-autograd forward per step
// (BatchActor for N environments, UavActor for one UAV), sampling from the network's heads.
#include <algorithm>
#include <stdexcept>

#include "agents/policy/network.hpp"
#include "agents/policy/policy.hpp"
#include "agents/policy/policy_impl.hpp"

namespace isac::policy {

// Rows of agents with their LSTM states, advanced by one no-autograd forward per step.
struct RowCore {
  RowCore(Network net, int64_t rows, int64_t slots) : net(std::move(net)), rows(rows), slots(slots) {
    torch::InferenceMode guard;
    states = this->net->zero_states(rows, slots);
    previous_move.assign(rows, -1);
    step.assign(rows, 0);
    uav.assign(rows, 0);
    input.assign(static_cast<size_t>(rows) * this->net->config().input_size(), 0.0f);
  }
  // Zeroes rows [first, first + count) (states, no previous move, step 0).
  void reset_rows(int64_t first, int64_t count) {
    torch::InferenceMode guard;
    std::fill(previous_move.begin() + first, previous_move.begin() + first + count, -1);
    std::fill(step.begin() + first, step.begin() + first + count, 0);
    states.obs_h.narrow(0, first, count).zero_();
    states.obs_c.narrow(0, first, count).zero_();
    if (slots > 0) {
      states.msg_h.narrow(0, first * slots, count * slots).zero_();
      states.msg_c.narrow(0, first * slots, count * slots).zero_();
    }
  }
  // obs [rows][obs_size], adapted [rows][slots][adapted_size_of(s)] -> logits [rows][head_width(P)],
  // message [rows][s]; every row's step advances by one.
  void forward(const float* obs, const float* adapted, float* logits, float* message) {
    torch::InferenceMode guard;
    const PolicyConfig& c = net->config();
    const int in = c.input_size();
    for (int64_t r = 0; r < rows; ++r) {
      write_input_row(c, obs + r * c.obs_size, InputContext{previous_move[r], step[r], uav[r]},
                      &input[static_cast<size_t>(r) * in]);
      ++step[r];
    }
    net->step_raw(input.data(), adapted, static_cast<int>(rows), static_cast<int>(slots),
                  states.obs_h.data_ptr<float>(), states.obs_c.data_ptr<float>(),
                  slots > 0 ? states.msg_h.data_ptr<float>() : nullptr,
                  slots > 0 ? states.msg_c.data_ptr<float>() : nullptr, logits, message, scratch);
  }
  Network net;
  int64_t rows, slots;
  LstmStates states;
  // Each row's previous move (-1 at the episode start), episode step, UAV index, and the
  // encoder input of the last step.
  std::vector<int> previous_move, step, uav;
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
struct UavGroupActor::Core : RowCore {
  using RowCore::RowCore;
};

BatchActor::BatchActor(const Policy& policy, const sim::Model& model, int num_envs, CommMode comm, PowerMode power)
    : num_envs_(num_envs),
      num_uavs_(model.num_uavs),
      slots_(model.num_message_slots),
      message_size_(model.message_size),
      num_powers_(model.num_powers),
      obs_size_(model.obs_size),
      comm_(comm),
      power_(power) {
  policy.check_compatible(model);
  const int rows = num_envs * num_uavs_;
  core_ = std::make_unique<Core>(policy.impl()->network, rows, slots_);
  for (int r = 0; r < rows; ++r) core_->uav[r] = r % num_uavs_;
  rngs_.resize(rows);
  has_previous_.assign(num_envs, 0);
  adapted_.assign(static_cast<size_t>(rows) * slots_ * model.adapted_size, 0.0f);
  logits_.assign(static_cast<size_t>(rows) * head_width(num_powers_), 0.0f);
  messages_.assign(static_cast<size_t>(rows) * message_size_, 0.0f);
  previous_messages_ = messages_;
  values_.assign(rows, 0.0f);
  move_probs_.assign(static_cast<size_t>(rows) * sim::kNumMoves, 0.0);
  power_probs_.assign(static_cast<size_t>(rows) * num_powers_, 0.0);
}

BatchActor::~BatchActor() = default;

void BatchActor::reset_env(int env, uint64_t seed, uint64_t episode) {
  core_->reset_rows(static_cast<int64_t>(env) * num_uavs_, num_uavs_);
  for (int m = 0; m < num_uavs_; ++m) rngs_[env * num_uavs_ + m].reseed(sim::agent_seed(seed, episode, m));
  has_previous_[env] = 0;
}

void BatchActor::act(const sim::BatchState& state, sim::BatchActions& actions, int first_env) {
  const int M = num_uavs_, s = message_size_, P = num_powers_, width = head_width(P);
  if (first_env < 0 || first_env + num_envs_ > state.num_envs) {
    throw std::invalid_argument("BatchActor::act: environments " + std::to_string(first_env) + ".." +
                                std::to_string(first_env + num_envs_ - 1) + " are not in a batch of " +
                                std::to_string(state.num_envs));
  }
  const size_t row0 = static_cast<size_t>(first_env) * M;
  const auto adapted_in = state.adapted.begin() + static_cast<std::ptrdiff_t>(row0 * slots_ * sim::adapted_size_of(s));
  std::copy(adapted_in, adapted_in + static_cast<std::ptrdiff_t>(adapted_.size()), adapted_.begin());
  if (comm_ != CommMode::kChannel) {
    const size_t per_rx = static_cast<size_t>(slots_) * sim::adapted_size_of(s);
    for (int e = 0; e < num_envs_; ++e) {
      const float* prev = has_previous_[e] ? &previous_messages_[static_cast<size_t>(e) * M * s] : nullptr;
      for (int m = 0; m < M; ++m) apply_comm_mode(comm_, slots_, s, prev, &adapted_[(e * M + m) * per_rx]);
    }
  }
  core_->forward(&state.obs[row0 * obs_size_], adapted_.data(), logits_.data(), messages_.data());
  int* move_out = &actions.move[row0];
  int* power_out = &actions.power[row0];
  for (int r = 0; r < num_envs_ * M; ++r) {
    const float* lg = &logits_[static_cast<size_t>(r) * width];
    double* pm = &move_probs_[static_cast<size_t>(r) * sim::kNumMoves];
    double* pp = &power_probs_[static_cast<size_t>(r) * P];
    softmax(lg, sim::kNumMoves, pm);
    softmax(lg + kHeadPowerOffset, P, pp);
    values_[r] = lg[head_value_offset(P)];
    move_out[r] = choose_action(pm, sim::kNumMoves, rngs_[r], actions_);
    core_->previous_move[r] = move_out[r];
    const int pw = choose_action(pp, P, rngs_[r], actions_);
    power_out[r] = power_ == PowerMode::kMax ? P - 1 : pw;
  }
  std::copy(messages_.begin(), messages_.end(), actions.message.begin() + static_cast<std::ptrdiff_t>(row0 * s));
  previous_messages_ = messages_;
  std::fill(has_previous_.begin(), has_previous_.end(), 1);
}

void BatchActor::set_previous_move(int row, int move) { core_->previous_move.at(row) = move; }

void BatchActor::copy_lstm_states(float* obs_h, float* obs_c, float* msg_h, float* msg_c) const {
  const LstmStates& st = core_->states;
  const auto copy = [](const torch::Tensor& from, float* to) {
    const float* p = from.data_ptr<float>();
    std::copy(p, p + from.numel(), to);
  };
  copy(st.obs_h, obs_h);
  copy(st.obs_c, obs_c);
  if (slots_ > 0) {
    copy(st.msg_h, msg_h);
    copy(st.msg_c, msg_c);
  }
}

UavActor::UavActor(const Policy& policy, int num_uavs, PowerMode power, int num_slots)
    : num_powers_(policy.config().num_powers), message_size_(policy.config().message_size), power_(power) {
  core_ = std::make_unique<Core>(policy.impl()->network, 1, num_slots >= 0 ? num_slots : num_uavs - 1);
  logits_.assign(head_width(num_powers_), 0.0f);
  message_.assign(message_size_, 0.0f);
}

UavActor::~UavActor() = default;

void UavActor::reset(uint64_t seed, uint64_t episode, int uav) {
  core_->reset_rows(0, 1);
  core_->uav[0] = uav;
  rng_.reseed(sim::agent_seed(seed, episode, uav));
}

UavDecision UavActor::act(const float* obs, const float* adapted) {
  core_->forward(obs, adapted, logits_.data(), message_.data());
  UavDecision d;
  d.move_probs.assign(sim::kNumMoves, 0.0);
  d.power_probs.assign(num_powers_, 0.0);
  softmax(logits_.data(), sim::kNumMoves, d.move_probs.data());
  softmax(logits_.data() + kHeadPowerOffset, num_powers_, d.power_probs.data());
  d.value = logits_[head_value_offset(num_powers_)];
  d.move = choose_action(d.move_probs.data(), sim::kNumMoves, rng_, actions_);
  core_->previous_move[0] = d.move;
  const int pw = choose_action(d.power_probs.data(), num_powers_, rng_, actions_);
  d.power = power_ == PowerMode::kMax ? num_powers_ - 1 : pw;
  d.message = message_;
  return d;
}

UavGroupActor::UavGroupActor(const Policy& policy, int num_uavs, PowerMode power, int num_slots)
    : num_powers_(policy.config().num_powers),
      message_size_(policy.config().message_size),
      obs_size_(policy.config().obs_size),
      slots_(num_slots >= 0 ? num_slots : num_uavs - 1),
      adapted_size_(sim::adapted_size_of(policy.config().message_size)),
      power_(power) {
  core_ = std::make_unique<Core>(policy.impl()->network, 0, slots_);
}

UavGroupActor::~UavGroupActor() = default;

void UavGroupActor::reset(uint64_t seed, uint64_t episode, int uav) {
  auto [it, added] = row_of_.try_emplace(uav, static_cast<int>(row_uav_.size()));
  if (added) {
    // One more row: the others keep their states.
    torch::InferenceMode guard;
    const int64_t old_rows = core_->rows;
    auto grown = std::make_unique<Core>(core_->net, old_rows + 1, slots_);
    grown->states.obs_h.narrow(0, 0, old_rows).copy_(core_->states.obs_h);
    grown->states.obs_c.narrow(0, 0, old_rows).copy_(core_->states.obs_c);
    if (slots_ > 0) {
      grown->states.msg_h.narrow(0, 0, old_rows * slots_).copy_(core_->states.msg_h);
      grown->states.msg_c.narrow(0, 0, old_rows * slots_).copy_(core_->states.msg_c);
    }
    std::copy(core_->previous_move.begin(), core_->previous_move.end(), grown->previous_move.begin());
    std::copy(core_->step.begin(), core_->step.end(), grown->step.begin());
    std::copy(core_->uav.begin(), core_->uav.end(), grown->uav.begin());
    grown->uav[old_rows] = uav;
    core_ = std::move(grown);
    row_uav_.push_back(uav);
    rngs_.emplace_back();
    logits_.assign(row_uav_.size() * head_width(num_powers_), 0.0f);
    messages_.assign(row_uav_.size() * message_size_, 0.0f);
  }
  core_->reset_rows(it->second, 1);
  rngs_[it->second].reseed(sim::agent_seed(seed, episode, uav));
}

void UavGroupActor::act(std::span<const int> uavs, const float* obs, const float* adapted,
                        std::vector<UavDecision>& decisions) {
  const int rows = static_cast<int>(row_uav_.size()), width = head_width(num_powers_);
  const size_t per_uav = static_cast<size_t>(slots_) * adapted_size_;
  std::vector<int> row(uavs.size());
  for (size_t i = 0; i < uavs.size(); ++i) {
    auto it = row_of_.find(uavs[i]);
    if (it == row_of_.end())
      throw std::logic_error("UavGroupActor::act before reset for UAV " + std::to_string(uavs[i]));
    row[i] = it->second;
  }
  const bool in_row_order = std::equal(uavs.begin(), uavs.end(), row_uav_.begin(), row_uav_.end());
  if (in_row_order) {
    core_->forward(obs, adapted, logits_.data(), messages_.data());
  } else {
    // Some rows absent or reordered: inputs go to their rows, the absent rows' states are
    // restored after the forward (rare: a UAV whose observation did not come this step).
    torch::InferenceMode guard;
    obs_rows_.assign(static_cast<size_t>(rows) * obs_size_, 0.0f);
    adapted_rows_.assign(static_cast<size_t>(rows) * per_uav, 0.0f);
    std::vector<uint8_t> present(rows, 0);
    for (size_t i = 0; i < uavs.size(); ++i) {
      if (present[row[i]])
        throw std::invalid_argument("UavGroupActor::act: UAV " + std::to_string(uavs[i]) + " given twice");
      present[row[i]] = 1;
      std::copy(obs + i * obs_size_, obs + (i + 1) * obs_size_, &obs_rows_[static_cast<size_t>(row[i]) * obs_size_]);
      std::copy(adapted + i * per_uav, adapted + (i + 1) * per_uav, &adapted_rows_[row[i] * per_uav]);
    }
    const LstmStates saved{core_->states.obs_h.clone(), core_->states.obs_c.clone(),
                           slots_ > 0 ? core_->states.msg_h.clone() : torch::Tensor(),
                           slots_ > 0 ? core_->states.msg_c.clone() : torch::Tensor()};
    core_->forward(obs_rows_.data(), adapted_rows_.data(), logits_.data(), messages_.data());
    for (int r = 0; r < rows; ++r) {
      if (present[r]) continue;
      --core_->step[r];
      core_->states.obs_h.narrow(0, r, 1).copy_(saved.obs_h.narrow(0, r, 1));
      core_->states.obs_c.narrow(0, r, 1).copy_(saved.obs_c.narrow(0, r, 1));
      if (slots_ > 0) {
        core_->states.msg_h.narrow(0, r * slots_, slots_).copy_(saved.msg_h.narrow(0, r * slots_, slots_));
        core_->states.msg_c.narrow(0, r * slots_, slots_).copy_(saved.msg_c.narrow(0, r * slots_, slots_));
      }
    }
  }
  decisions.resize(uavs.size());
  for (size_t i = 0; i < uavs.size(); ++i) {
    const int r = row[i];
    const float* lg = &logits_[static_cast<size_t>(r) * width];
    UavDecision& d = decisions[i];
    d.move_probs.assign(sim::kNumMoves, 0.0);
    d.power_probs.assign(num_powers_, 0.0);
    softmax(lg, sim::kNumMoves, d.move_probs.data());
    softmax(lg + kHeadPowerOffset, num_powers_, d.power_probs.data());
    d.value = lg[head_value_offset(num_powers_)];
    d.move = choose_action(d.move_probs.data(), sim::kNumMoves, rngs_[r], actions_);
    core_->previous_move[r] = d.move;
    const int pw = choose_action(d.power_probs.data(), num_powers_, rngs_[r], actions_);
    d.power = power_ == PowerMode::kMax ? num_powers_ - 1 : pw;
    const float* msg = &messages_[static_cast<size_t>(r) * message_size_];
    d.message.assign(msg, msg + message_size_);
  }
}

}  // namespace isac::policy
