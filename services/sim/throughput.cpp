#include "services/sim/throughput.hpp"

#include <time.h>

#include <chrono>

namespace isac::sim {

namespace {

// CPU seconds the calling thread has used.
double thread_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

void randomize_actions(const Model& model, BatchActions& actions, Rng& rng) {
  // One 64-bit draw gives a UAV's move and power (32 bits each, scaled as Rng::below), or two
  // message values (24 bits each: uniform on a grid of 2^-23 in [-1, 1), exact in a float).
  const auto scaled = [](uint64_t bits32, uint32_t n) { return static_cast<int>((bits32 * n) >> 32); };
  for (size_t i = 0; i < actions.move.size(); ++i) {
    const uint64_t bits = rng.next_u64();
    actions.move[i] = scaled(bits >> 32, kNumMoves);
    actions.power[i] = scaled(bits & 0xffffffffu, static_cast<uint32_t>(model.num_powers));
  }
  const auto to_message = [](uint64_t bits24) { return static_cast<float>(bits24) * 0x1.0p-23f - 1.0f; };
  float* x = actions.message.data();
  const size_t n = actions.message.size();
  size_t i = 0;
  for (; i + 2 <= n; i += 2) {
    const uint64_t bits = rng.next_u64();
    x[i] = to_message(bits >> 40);
    x[i + 1] = to_message(bits & 0xffffffu);
  }
  if (i < n) x[i] = to_message(rng.next_u64() >> 40);
}

ThroughputResult measure_step_throughput(const Model& model, int num_envs, int steps, uint64_t seed,
                                         StepProfile* profile) {
  using Clock = std::chrono::steady_clock;
  BatchState state = make_batch_state(model, num_envs);
  BatchActions actions = make_batch_actions(model, num_envs);
  Rng rng(seed);
  reset_all(model, state, seed);
  long episode = num_envs;
  ThroughputResult r;
  const double cpu0 = thread_cpu_s();
  const auto t0 = Clock::now();
  for (int t = 0; t < steps; ++t) {
    if (profile == nullptr) {
      randomize_actions(model, actions, rng);
      step(model, state, actions);
      for (int e = 0; e < num_envs; ++e) {
        if (state.done[e]) reset_env(model, state, e, episode_world_seed(seed, episode++));
      }
      continue;
    }
    const auto before_actions = Clock::now();
    randomize_actions(model, actions, rng);
    r.actions_s += std::chrono::duration<double>(Clock::now() - before_actions).count();
    for (int e = 0; e < num_envs; ++e) step_env_profiled(model, state, actions, e, *profile);
    const auto before_resets = Clock::now();
    for (int e = 0; e < num_envs; ++e) {
      if (state.done[e]) reset_env(model, state, e, episode_world_seed(seed, episode++));
    }
    r.resets_s += std::chrono::duration<double>(Clock::now() - before_resets).count();
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  r.cpu_seconds = thread_cpu_s() - cpu0;
  r.env_steps = static_cast<long>(num_envs) * steps;
  r.seconds = seconds;
  r.env_steps_per_s = seconds > 0 ? r.env_steps / seconds : 0;
  return r;
}

}  // namespace isac::sim
