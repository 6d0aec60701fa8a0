#include "services/api/worker_pool.hpp"

#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <sys/resource.h>
#include <sys/syscall.h>

#include "services/process/cpu_set.hpp"

namespace isac::api {

const char* worker_policy_name(WorkerPolicy policy) {
  switch (policy) {
    case WorkerPolicy::kOther:
      return "other";
    case WorkerPolicy::kBatch:
      return "batch";
    case WorkerPolicy::kIdle:
      return "idle";
  }
  return "other";
}

WorkerPolicy parse_worker_policy(const std::string& name) {
  for (WorkerPolicy p : {WorkerPolicy::kOther, WorkerPolicy::kBatch, WorkerPolicy::kIdle}) {
    if (name == worker_policy_name(p)) return p;
  }
  throw std::invalid_argument("\"" + name + "\": expected one of other, batch, idle");
}

std::string lower_this_thread(const WorkerPriority& priority) {
  if (std::string why = process::pin_this_thread(priority.cpus); !why.empty()) return why;
  if (priority.policy != WorkerPolicy::kOther) {
    sched_param param{};
    param.sched_priority = 0;
    const int policy = priority.policy == WorkerPolicy::kIdle ? SCHED_IDLE : SCHED_BATCH;
    // pid 0 = the calling thread (Linux schedules threads, not processes).
    if (sched_setscheduler(0, policy, &param) != 0) {
      return std::string("sched_setscheduler(") + worker_policy_name(priority.policy) + "): " + std::strerror(errno);
    }
  }
  if (priority.nice > 0 && priority.policy != WorkerPolicy::kIdle) {
    // On Linux PRIO_PROCESS with a thread id sets that thread's nice value alone.
    const auto tid = static_cast<id_t>(syscall(SYS_gettid));
    errno = 0;
    const int now = getpriority(PRIO_PROCESS, tid);
    if (errno == 0 && now < priority.nice && setpriority(PRIO_PROCESS, tid, priority.nice) != 0) {
      return "setpriority(nice " + std::to_string(priority.nice) + "): " + std::strerror(errno);
    }
  }
  return "";
}

WorkerPool::WorkerPool(size_t threads, const WorkerPriority& priority) {
  if (threads == 0) throw std::invalid_argument("WorkerPool: at least one thread");
  threads_.reserve(threads);
  for (size_t i = 0; i < threads; ++i) threads_.emplace_back([this, priority] { serve(priority); });
}

WorkerPool::~WorkerPool() { shutdown(); }

void WorkerPool::enqueue(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    jobs_.push_back(std::move(fn));
  }
  cv_.notify_one();
}

void WorkerPool::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (shutdown_ && threads_.empty()) return;
    shutdown_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

size_t WorkerPool::waiting() const {
  std::lock_guard<std::mutex> lock(mu_);
  return jobs_.size();
}

void WorkerPool::serve(const WorkerPriority& priority) {
  pthread_setname_np(pthread_self(), "api-worker");  // as top -H and /proc name it
  if (!lower_this_thread(priority).empty()) ++unlowered_;
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return shutdown_ || !jobs_.empty(); });
      if (jobs_.empty()) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    job();
  }
}

}  // namespace isac::api
