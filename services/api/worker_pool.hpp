// WorkerPool: the HTTP API's worker threads, a fixed number of them, each running below the
// twin's lockstep loop. cpp-httplib hands every accepted connection to its task queue; this
// one serves them on `threads` threads that lower their own scheduling priority when they
// start (Linux: a per-thread nice value through setpriority on the thread's id, and
// optionally the SCHED_BATCH or SCHED_IDLE policy), so that an HTTP client that reads hard
// takes the CPU the loop, its DDS threads and the agents leave, not theirs. The loop is the
// product; the API is best-effort (docs/api.md has the measurements).
#pragma once

#include <httplib.h>

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace isac::api {

// Linux scheduling policy of the API's threads.
enum class WorkerPolicy {
  // SCHED_OTHER (the default time sharing), at the nice value.
  kOther,
  // SCHED_BATCH: time sharing at the nice value, never preempting on wake-up.
  kBatch,
  // SCHED_IDLE: runs only on CPU time no other thread wants (the nice value is ignored).
  kIdle,
};

// Name of a policy as options take it ("other", "batch", "idle").
const char* worker_policy_name(WorkerPolicy policy);
// The policy named `name`; throws std::invalid_argument listing the names.
WorkerPolicy parse_worker_policy(const std::string& name);

// How the API's threads run next to the loop.
struct WorkerPriority {
  // Nice value each thread sets for itself, 0..19 (0 = the process's own priority).
  int nice = 0;
  WorkerPolicy policy = WorkerPolicy::kOther;
  // CPUs the threads are pinned to (empty: wherever the process runs; --api-cpus).
  std::vector<int> cpus;
};

// Lowers the calling thread's priority to `priority` and pins it to its CPUs; "" when done, else
// why not (the thread then keeps running at its old priority, or where it was).
std::string lower_this_thread(const WorkerPriority& priority);

class WorkerPool : public httplib::TaskQueue {
 public:
  // Starts `threads` (>= 1) threads, each lowering its priority to `priority` first.
  WorkerPool(size_t threads, const WorkerPriority& priority);
  ~WorkerPool() override;
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Queues one connection's work for the next free thread.
  void enqueue(std::function<void()> fn) override;
  // Lets the threads finish the queued work, then joins them.
  void shutdown() override;

  // Work queued and not yet taken by a thread (connections waiting for one).
  size_t waiting() const;
  // Threads whose priority could not be lowered (0 when every one was).
  size_t unlowered() const { return unlowered_.load(); }

 private:
  // One thread's loop: take work, run it, until shutdown with nothing queued.
  void serve(const WorkerPriority& priority);

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool shutdown_ = false;
  std::atomic<size_t> unlowered_{0};
  std::vector<std::thread> threads_;
};

}  // namespace isac::api
