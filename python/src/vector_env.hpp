// VectorEnv: the batched world model as the Python package steps it (EnvPool/VMAS style). It
// owns one sim::BatchState of N environments and steps them with sim::step_env, on the calling
// thread or spread over a small pool of threads (step_env on distinct environments touches
// disjoint state). An environment whose episode ends is reset at once with the next episode
// seed of `isac eval` (environment e plays episodes e, e + N, e + 2N, ..., world seed
// sim::episode_world_seed(seed, episode)), so the observations returned with done = 1 are the
// new episode's first ones while reward, done and the metrics are those of the step taken.
// Every output is a flat buffer that the bindings expose as a NumPy view, valid until the next
// call. No Python in here: the bindings release the GIL around step().
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <thread>
#include <vector>

#include "services/sim/config.hpp"
#include "services/sim/world.hpp"

namespace isac::python {

// A fixed set of threads that run one function over a range of environments. Each thread owns
// a contiguous block, the same block every run (the calling thread takes the first), and takes
// its environments from the front one at a time; a thread whose block is done takes the
// environments still untouched from the back of the others' blocks. So a thread slowed down (a
// busy neighbour on the host, a preemption) costs the step only what it has started, and
// otherwise each environment stays with its own core's caches. 1 thread runs everything inline.
// Waits spin for a few tens of microseconds before sleeping, so that back-to-back steps pass no
// futex wake-up. Each environment is stepped by one thread, whichever: results do not depend on
// the split.
class StepPool {
 public:
  explicit StepPool(int num_threads);
  ~StepPool();
  StepPool(const StepPool&) = delete;
  StepPool& operator=(const StepPool&) = delete;
  // Threads that share the work (the caller included).
  int num_threads() const { return num_threads_; }
  // Most environments a run on several threads may split (the width of a block's bounds).
  static constexpr int kMaxCount = 1 << 20;
  // Calls task(e, e + 1) for every e in [0, count) (one thread: task(0, count) once) and
  // returns when all are done; rethrows the exception of the lowest environment that threw.
  // Throws std::invalid_argument for a negative count, or one above kMaxCount on several threads.
  void run(int count, const std::function<void(int, int)>& task);

 private:
  // The first exception one thread met in a run, and its environment.
  struct ThreadError {
    std::exception_ptr what;
    int env = 0;
  };
  // One thread's block: the run's generation and the untouched environments [next, end), in
  // one word so that the owner (front) and a thief (back) claim with one compare-and-swap, and
  // a claim meant for an earlier run fails. On a cache line of its own.
  struct alignas(64) Block {
    std::atomic<uint64_t> word{0};
  };
  // What worker `index` does: wait for a generation, take environments, report.
  void work(int index);
  // Runs thread `index`'s share of generation `generation`: its own block, then others'.
  void take_blocks(int index, uint64_t generation);
  // Claims one environment of block `b` for generation `generation`, from the front (owner) or
  // the back; -1 when it has none left (or another run started).
  int claim(int b, uint64_t generation, bool front);
  // Runs the task on environment `env` for thread `index` (its exception kept).
  void run_one(int index, int env);

  // Threads sharing the work, and the workers (num_threads_ - 1 of them).
  int num_threads_;
  std::vector<std::thread> workers_;
  // The run in progress: its task, read only after a claim of its generation succeeded.
  const std::function<void(int, int)>* task_ = nullptr;
  // Bumped once per run; workers wait on it. `remaining_` counts environments not yet done.
  std::atomic<uint64_t> generation_{0};
  std::atomic<int> remaining_{0};
  // Set by the destructor; the workers leave at the next generation.
  std::atomic<bool> stop_{false};
  // Each thread's block, and what each thread threw in the last run.
  std::vector<Block> blocks_;
  std::vector<ThreadError> errors_;
};

// Per-environment results of the last step, one array per sim::StepMetrics field.
struct StepInfo {
  // The double and the integer fields of sim::StepMetrics, [env].
  std::vector<double> reward, reward_db_sum, instant_coverage, episode_coverage;
  std::vector<int32_t> transmitted, decoded, detected, lost, sensed_links, new_targets;
  // Episode index each environment played in that step, and the step's number in it (1-based).
  std::vector<int64_t> episode;
  std::vector<int32_t> step;
  // 1 where that step ended the episode (the environment has been reset since).
  std::vector<uint8_t> done;
  // The metrics as the world gave them (what episode statistics accumulate).
  std::vector<sim::StepMetrics> metrics;
};

// N environments of one scenario, stepped together.
class VectorEnv {
 public:
  // With `autoreset` false, an environment whose episode ended stays done (its observations
  // the episode's last ones, further steps skipped) until the next reset().
  VectorEnv(const sim::Config& config, int num_envs, uint64_t seed, int num_threads, bool autoreset = true);
  // The derived scenario.
  const sim::Model& model() const { return model_; }
  // Environments, the run's seed, and the threads that step them.
  int num_envs() const { return state_.num_envs; }
  uint64_t seed() const { return seed_; }
  int num_threads() const { return pool_.num_threads(); }
  // Starts episode first_episode + e in environment e (world seed
  // episode_world_seed(seed, first_episode + e)), the run's seed set to `new_seed` first.
  void reset(uint64_t new_seed, int64_t first_episode = 0);
  // The same with the run's seed kept.
  void reset(int64_t first_episode = 0) { reset(seed_, first_episode); }
  // Checks a whole action set (moves in [0, 8], 8 = hover; power indices in [-1, P - 1],
  // -1 = silent); throws std::invalid_argument naming the env, UAV and range before anything
  // is changed. `message` (N x M x s floats) may be null: zero messages.
  void check_actions(const int32_t* move, const int32_t* power) const;
  // Checks the actions, then steps every environment with them (each thread copies its own
  // environments' rows in, so that no batch buffer line moves between cores), records
  // StepInfo and resets those whose episode ended. Safe to call without the GIL; the arrays
  // must stay valid until it returns.
  void step(const int32_t* move, const int32_t* power, const float* message);
  // Buffers the bindings expose.
  const sim::BatchState& state() const { return state_; }
  const StepInfo& info() const { return info_; }
  // Episode index each environment plays now (after the auto-resets).
  const std::vector<int64_t>& episodes() const { return episodes_; }

 private:
  // Copies environments [first, last)'s actions in and steps them (one block of the pool).
  void step_range(int first, int last, const int32_t* move, const int32_t* power, const float* message);

  // The scenario, the batch, and the actions of the next step.
  sim::Model model_;
  sim::BatchState state_;
  sim::BatchActions actions_;
  // The run's seed, whether finished episodes restart, and each environment's episode index.
  uint64_t seed_;
  bool autoreset_;
  std::vector<int64_t> episodes_;
  // What the last step gave.
  StepInfo info_;
  // The threads (declared last: it is made after, and joined before, what it steps).
  StepPool pool_;
};

}  // namespace isac::python
