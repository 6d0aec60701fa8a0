#include "services/api/nice_pool.hpp"

#include <unistd.h>

#include <algorithm>

#include <sys/resource.h>
#include <sys/syscall.h>

namespace isac::api {

NicePool::NicePool(size_t threads, int nice) {
  for (size_t i = 0; i < std::max<size_t>(1, threads); ++i) threads_.emplace_back([this, nice] { work(nice); });
}

NicePool::~NicePool() { shutdown(); }

void NicePool::enqueue(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    jobs_.push_back(std::move(fn));
  }
  cv_.notify_one();
}

void NicePool::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    shutdown_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
}

void NicePool::work(int nice) {
  // Linux: a thread's nice value is its own (PRIO_PROCESS with the thread id); raising it
  // needs no privilege. A refusal leaves the thread at the process's priority.
  if (nice > 0) (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), std::min(nice, 19));
  for (;;) {
    std::function<void()> fn;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return shutdown_ || !jobs_.empty(); });
      if (jobs_.empty()) return;
      fn = std::move(jobs_.front());
      jobs_.pop_front();
    }
    fn();
  }
}

}  // namespace isac::api
