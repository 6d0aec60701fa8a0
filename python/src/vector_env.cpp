#include "python/src/vector_env.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace isac::python {

StepPool::StepPool(int num_threads) : num_threads_(num_threads) {
  if (num_threads < 1 || num_threads > 256) {
    throw std::invalid_argument("num_threads = " + std::to_string(num_threads) + ": expected an integer in [1, 256]");
  }
  errors_.resize(num_threads);
  blocks_ = std::vector<Block>(num_threads);
  for (int i = 1; i < num_threads; ++i) workers_.emplace_back([this, i] { work(i); });
}

StepPool::~StepPool() {
  stop_.store(true);
  generation_.fetch_add(1);
  generation_.notify_all();
  for (auto& t : workers_) t.join();
}

namespace {

// How many times a thread polls an atomic before it sleeps on it: about 20-50 us, longer than
// the caller's usual gap between two steps (the Python side), so that a worker catches the
// next step without a futex wake-up, and short enough not to burn a core when nobody steps.
constexpr int kSpinPolls = 4000;

// Waits until `value` differs from `old`: polls kSpinPolls times, then sleeps on it.
template <typename T>
T wait_for_change(const std::atomic<T>& value, T old) {
  for (int i = 0; i < kSpinPolls; ++i) {
    const T now = value.load(std::memory_order_acquire);
    if (now != old) return now;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
  value.wait(old, std::memory_order_acquire);
  return value.load(std::memory_order_acquire);
}

// A block's word: the generation's low 24 bits, then next and end (20 bits each).
constexpr int kBoundBits = 20;
constexpr uint64_t kBoundMask = (uint64_t{1} << kBoundBits) - 1;
constexpr uint64_t kGenerationMask = (uint64_t{1} << (64 - 2 * kBoundBits)) - 1;

uint64_t block_word(uint64_t generation, uint64_t next, uint64_t end) {
  return ((generation & kGenerationMask) << (2 * kBoundBits)) | (next << kBoundBits) | end;
}

}  // namespace

void StepPool::work(int index) {
  uint64_t seen = 0;
  while (true) {
    seen = wait_for_change(generation_, seen);
    if (stop_.load()) return;
    take_blocks(index, seen);
  }
}

int StepPool::claim(int b, uint64_t generation, bool front) {
  std::atomic<uint64_t>& word = blocks_[b].word;
  uint64_t now = word.load(std::memory_order_acquire);
  for (;;) {
    const uint64_t next = (now >> kBoundBits) & kBoundMask, end = now & kBoundMask;
    if ((now >> (2 * kBoundBits)) != (generation & kGenerationMask) || next >= end) return -1;
    const uint64_t after = front ? block_word(generation, next + 1, end) : block_word(generation, next, end - 1);
    if (word.compare_exchange_weak(now, after, std::memory_order_acq_rel, std::memory_order_acquire)) {
      return static_cast<int>(front ? next : end - 1);
    }
  }
}

void StepPool::run_one(int index, int env) {
  try {
    (*task_)(env, env + 1);
  } catch (...) {
    if (!errors_[index].what || env < errors_[index].env) errors_[index] = {std::current_exception(), env};
  }
}

void StepPool::take_blocks(int index, uint64_t generation) {
  // Its own block first, from the front: the same environments as last run (its caches).
  int done = 0;
  for (int env; (env = claim(index, generation, true)) >= 0; ++done) run_one(index, env);
  // Then what the others have not started, from the back of their blocks.
  for (int k = 1; k < num_threads_; ++k) {
    const int victim = (index + k) % num_threads_;
    for (int env; (env = claim(victim, generation, false)) >= 0; ++done) run_one(index, env);
  }
  if (done > 0 && remaining_.fetch_sub(done, std::memory_order_acq_rel) == done) remaining_.notify_one();
}

void StepPool::run(int count, const std::function<void(int, int)>& task) {
  if (count < 0 || (num_threads_ > 1 && count > kMaxCount)) {
    throw std::invalid_argument("StepPool: " + std::to_string(count) + " environments on " +
                                std::to_string(num_threads_) + " threads: expected [0, " +
                                std::to_string(num_threads_ > 1 ? kMaxCount : std::numeric_limits<int>::max()) + "]");
  }
  if (num_threads_ == 1) {
    task(0, count);
    return;
  }
  task_ = &task;
  std::fill(errors_.begin(), errors_.end(), ThreadError{});
  remaining_.store(count, std::memory_order_relaxed);
  // Every block is set for this run's generation before the workers see it (release).
  const uint64_t generation = generation_.load(std::memory_order_relaxed) + 1;
  for (int b = 0; b < num_threads_; ++b) {
    const uint64_t first = static_cast<uint64_t>(static_cast<long>(count) * b / num_threads_);
    const uint64_t last = static_cast<uint64_t>(static_cast<long>(count) * (b + 1) / num_threads_);
    blocks_[b].word.store(block_word(generation, first, last), std::memory_order_relaxed);
  }
  generation_.store(generation, std::memory_order_release);
  generation_.notify_all();
  take_blocks(0, generation);
  for (int left = remaining_.load(std::memory_order_acquire); left != 0;) left = wait_for_change(remaining_, left);
  const ThreadError* first_error = nullptr;
  for (const auto& e : errors_)
    if (e.what && (first_error == nullptr || e.env < first_error->env)) first_error = &e;
  if (first_error != nullptr) std::rethrow_exception(first_error->what);
}

namespace {

// Sizes every StepInfo array for `n` environments, all zero (sized once: same size, same buffers).
void size_info(StepInfo& info, int n) {
  for (auto* v : {&info.reward, &info.reward_db_sum, &info.instant_coverage, &info.episode_coverage}) v->assign(n, 0);
  for (auto* v : {&info.transmitted, &info.decoded, &info.detected, &info.lost, &info.sensed_links, &info.new_targets,
                  &info.step})
    v->assign(n, 0);
  info.episode.assign(n, 0);
  info.done.assign(n, 0);
  info.metrics.assign(n, sim::StepMetrics{});
}

}  // namespace

VectorEnv::VectorEnv(const sim::Config& config, int num_envs, uint64_t seed, int num_threads, bool autoreset)
    : model_(sim::make_model(config)),
      state_(sim::make_batch_state(model_, num_envs)),
      actions_(sim::make_batch_actions(model_, num_envs)),
      seed_(seed),
      autoreset_(autoreset),
      episodes_(num_envs, 0),
      pool_(num_threads) {
  size_info(info_, num_envs);
  reset();
}

void VectorEnv::reset(uint64_t new_seed, int64_t first_episode) {
  if (first_episode < 0) throw std::invalid_argument("reset: first_episode must be >= 0");
  seed_ = new_seed;
  const int n = state_.num_envs;
  for (int e = 0; e < n; ++e) episodes_[e] = first_episode + e;
  pool_.run(n, [this](int first, int last) {
    for (int e = first; e < last; ++e) {
      sim::reset_env(model_, state_, e, sim::episode_world_seed(seed_, static_cast<uint64_t>(episodes_[e])));
    }
  });
  size_info(info_, n);
}

void VectorEnv::check_actions(const int32_t* move, const int32_t* power) const {
  const int n = state_.num_envs, M = model_.num_uavs, P = model_.num_powers;
  for (int e = 0; e < n; ++e) {
    for (int m = 0; m < M; ++m) {
      const size_t row = static_cast<size_t>(e) * M + m;
      if (move[row] >= 0 && move[row] <= sim::kHoverMove && power[row] >= sim::kSilentPower && power[row] < P) continue;
      const std::string where = "env " + std::to_string(e) + " uav " + std::to_string(m);
      if (move[row] < 0 || move[row] > sim::kHoverMove) {
        throw std::invalid_argument("step: " + where + ": move " + std::to_string(move[row]) +
                                    " is out of range [0, 8]");
      }
      if (power[row] < sim::kSilentPower || power[row] >= P) {
        throw std::invalid_argument("step: " + where + ": power index " + std::to_string(power[row]) +
                                    " is out of range [-1, " + std::to_string(P - 1) + "]");
      }
    }
  }
}

void VectorEnv::step_range(int first, int last, const int32_t* move, const int32_t* power, const float* message) {
  const size_t M = model_.num_uavs, s = model_.message_size;
  std::copy(move + first * M, move + last * M, actions_.move.begin() + first * M);
  std::copy(power + first * M, power + last * M, actions_.power.begin() + first * M);
  if (message != nullptr) {
    std::copy(message + first * M * s, message + last * M * s, actions_.message.begin() + first * M * s);
  } else {
    std::fill(actions_.message.begin() + first * M * s, actions_.message.begin() + last * M * s, 0.0f);
  }
  for (int e = first; e < last; ++e) {
    if (state_.done[e]) continue;  // only without autoreset: stays done until reset()
    sim::step_env(model_, state_, actions_, e);
    const sim::StepMetrics& m = state_.metrics[e];
    info_.metrics[e] = m;
    info_.reward[e] = m.reward;
    info_.reward_db_sum[e] = m.reward_db_sum;
    info_.instant_coverage[e] = m.instant_coverage;
    info_.episode_coverage[e] = m.episode_coverage;
    info_.transmitted[e] = m.transmitted;
    info_.decoded[e] = m.decoded;
    info_.detected[e] = m.detected;
    info_.lost[e] = m.lost;
    info_.sensed_links[e] = m.sensed_links;
    info_.new_targets[e] = m.new_targets;
    info_.episode[e] = episodes_[e];
    info_.step[e] = state_.step[e];
    // Written when it changes only (64 environments' flags share a cache line: see step_env).
    if (info_.done[e] != state_.done[e]) info_.done[e] = state_.done[e];
    if (state_.done[e] && autoreset_) {
      episodes_[e] += state_.num_envs;
      sim::reset_env(model_, state_, e, sim::episode_world_seed(seed_, static_cast<uint64_t>(episodes_[e])));
    }
  }
}

void VectorEnv::step(const int32_t* move, const int32_t* power, const float* message) {
  check_actions(move, power);
  pool_.run(state_.num_envs, [&](int first, int last) { step_range(first, last, move, power, message); });
}

}  // namespace isac::python
