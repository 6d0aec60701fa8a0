// NicePool: the HTTP server's task queue (httplib's TaskQueue) with worker threads at a lower
// CPU priority (a higher nice value) than the rest of the process, so that on a busy machine
// the twin's lockstep loop and the agents get the CPU before HTTP clients do: under load the
// clients wait (and stream clients skip states), the twin's pace does not. Internal to
// services/api (it includes httplib.h).
#pragma once

#include <httplib.h>

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace isac::api {

class NicePool : public httplib::TaskQueue {
 public:
  // `threads` workers (at least 1), each at nice `nice` (0..19; 0 = the process's priority).
  NicePool(size_t threads, int nice);
  ~NicePool() override;
  NicePool(const NicePool&) = delete;
  NicePool& operator=(const NicePool&) = delete;

  // Queues `fn` for the next free worker.
  void enqueue(std::function<void()> fn) override;
  // Runs what is queued, then joins the workers.
  void shutdown() override;

 private:
  // One worker: lowers its priority, then runs tasks until shutdown.
  void work(int nice);

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool shutdown_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace isac::api
