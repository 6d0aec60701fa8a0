// The API's worker threads run below the twin's loop: WorkerPool's threads take the nice value
// and the policy they are given (read back with getpriority and sched_getscheduler on the
// thread itself), every queued connection is served, and waiting() counts what waits for a
// thread; an ApiServer answers its requests on such threads (ApiOptions::worker_priority,
// nice 19 by default) and accepts connections and reads request heads on such threads too;
// with a CPU list (ApiOptions::worker_priority.cpus, --api-cpus) all of them run there.
#include "services/api/worker_pool.hpp"

#include <httplib.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/syscall.h>

#include "services/api/run_history.hpp"
#include "services/api/server.hpp"
#include "services/process/cpu_set.hpp"

namespace {

using namespace std::chrono_literals;
using isac::api::WorkerPolicy;
using isac::api::WorkerPool;
using isac::api::WorkerPriority;

// The calling thread's nice value and scheduling policy.
struct ThreadPriority {
  int nice = 0;
  int policy = -1;
  isac::process::CpuList cpus;
};

ThreadPriority this_thread_priority() {
  ThreadPriority p;
  p.nice = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
  p.policy = sched_getscheduler(0);
  p.cpus = isac::process::thread_cpus();
  return p;
}

// The priority of this process's thread named `name` (pthread_setname_np), read from /proc;
// nullopt when there is none.
std::optional<ThreadPriority> named_thread_priority(const std::string& name) {
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string line;
    if (!std::getline(comm, line) || line != name) continue;
    const pid_t tid = std::stoi(task.path().filename().string());
    ThreadPriority p;
    p.nice = getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
    p.policy = sched_getscheduler(tid);
    p.cpus = isac::process::thread_cpus(tid);
    return p;
  }
  return std::nullopt;
}

// Runs one job on a pool of two threads with `priority`; the priority the job ran at.
ThreadPriority priority_in_pool(const WorkerPriority& priority) {
  WorkerPool pool(2, priority);
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  ThreadPriority seen;
  pool.enqueue([&] {
    const ThreadPriority p = this_thread_priority();
    std::lock_guard<std::mutex> lock(mu);
    seen = p;
    done = true;
    cv.notify_all();
  });
  std::unique_lock<std::mutex> lock(mu);
  EXPECT_TRUE(cv.wait_for(lock, 30s, [&] { return done; }));
  EXPECT_EQ(pool.unlowered(), 0u);
  return seen;
}

TEST(WorkerPoolTest, ThreadsTakeTheNiceValueAndPolicyGiven) {
  const ThreadPriority mine = this_thread_priority();
  const ThreadPriority niced = priority_in_pool({19, WorkerPolicy::kOther, {}});
  EXPECT_EQ(niced.nice, 19);
  EXPECT_EQ(niced.policy, SCHED_OTHER);
  const ThreadPriority batch = priority_in_pool({7, WorkerPolicy::kBatch, {}});
  // A thread already nicer than asked stays so (a nice value is only ever raised).
  EXPECT_EQ(batch.nice, std::max(7, mine.nice));
  EXPECT_EQ(batch.policy, SCHED_BATCH);
  EXPECT_EQ(priority_in_pool({0, WorkerPolicy::kIdle, {}}).policy, SCHED_IDLE);
  // The creating thread keeps its own priority.
  EXPECT_EQ(this_thread_priority().policy, mine.policy);
  EXPECT_EQ(this_thread_priority().nice, mine.nice);
}

TEST(WorkerPoolTest, ThreadsRunOnTheCpusGiven) {
  const isac::process::CpuList mine = isac::process::thread_cpus();
  ASSERT_FALSE(mine.empty());
  const isac::process::CpuList last{mine.back()};
  EXPECT_EQ(priority_in_pool({19, WorkerPolicy::kOther, last}).cpus, last);
  EXPECT_EQ(priority_in_pool({19, WorkerPolicy::kOther, {}}).cpus, mine) << "no list: where the process runs";
  EXPECT_EQ(isac::process::thread_cpus(), mine) << "the creating thread stays where it was";
}

TEST(WorkerPoolTest, ServesEveryJobAndCountsThoseWaitingForAThread) {
  WorkerPool pool(2, {19, WorkerPolicy::kOther, {}});
  std::mutex mu;
  std::condition_variable cv;
  bool release = false;
  std::atomic<int> started{0}, finished{0};
  const auto job = [&] {
    ++started;
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return release; });
    ++finished;
  };
  for (int i = 0; i < 5; ++i) pool.enqueue(job);
  // Two threads hold two jobs; three wait for a thread.
  for (int i = 0; i < 3000 && started < 2; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(started.load(), 2);
  EXPECT_EQ(pool.waiting(), 3u);
  {
    std::lock_guard<std::mutex> lock(mu);
    release = true;
  }
  cv.notify_all();
  pool.shutdown();
  EXPECT_EQ(finished.load(), 5);
  EXPECT_EQ(pool.waiting(), 0u);
}

TEST(WorkerPoolTest, PolicyNamesRoundTrip) {
  for (WorkerPolicy p : {WorkerPolicy::kOther, WorkerPolicy::kBatch, WorkerPolicy::kIdle}) {
    EXPECT_EQ(isac::api::parse_worker_policy(isac::api::worker_policy_name(p)), p);
  }
  EXPECT_THROW(isac::api::parse_worker_policy("fifo"), std::invalid_argument);
}

// A twin that notes the priority of the thread asking for its status.
class PriorityTwin : public isac::api::TwinControl {
 public:
  isac::api::TwinStatus status() const override {
    std::lock_guard<std::mutex> lock(mu_);
    seen_ = this_thread_priority();
    return {};
  }
  nlohmann::json scenario() const override { return nlohmann::json::object(); }
  std::optional<nlohmann::json> pending_scenario() const override { return std::nullopt; }
  std::optional<isac::api::Refusal> put_scenario(const nlohmann::json&) override { return std::nullopt; }
  nlohmann::json state_json() const override { return nullptr; }
  isac::api::TwinMetrics metrics() const override { return {}; }
  std::optional<isac::api::Refusal> submit(const isac::api::Command&) override { return std::nullopt; }
  // The priority of the last status() call's thread.
  ThreadPriority seen() const {
    std::lock_guard<std::mutex> lock(mu_);
    return seen_;
  }

 private:
  mutable std::mutex mu_;
  mutable ThreadPriority seen_;
};

TEST(WorkerPoolTest, TheServerAnswersOnThreadsBelowTheLoop) {
  PriorityTwin twin;
  isac::api::MemoryRunHistory history;
  const isac::api::ApiOptions defaults;
  EXPECT_EQ(defaults.worker_priority.nice, 19) << "below the loop by default";
  const isac::process::CpuList mine = isac::process::thread_cpus();
  const isac::process::CpuList last{mine.back()};
  for (const WorkerPriority& priority : {defaults.worker_priority, WorkerPriority{0, WorkerPolicy::kIdle, {}},
                                         WorkerPriority{19, WorkerPolicy::kOther, last}}) {
    isac::api::ApiOptions o;
    o.worker_priority = priority;
    o.threads = 4;
    o.stream_clients = 2;
    isac::api::ApiServer server(twin, history, o);
    httplib::Client client("127.0.0.1", server.port());
    const auto r = client.Get("/api/v1/status");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    if (priority.policy == WorkerPolicy::kIdle) {
      EXPECT_EQ(twin.seen().policy, SCHED_IDLE);
    } else {
      EXPECT_EQ(twin.seen().policy, SCHED_OTHER);
      EXPECT_EQ(twin.seen().nice, 19);
    }
    const isac::process::CpuList expected_cpus = priority.cpus.empty() ? mine : priority.cpus;
    EXPECT_EQ(twin.seen().cpus, expected_cpus);
    // The threads that accept connections and read request heads run there too.
    for (const char* name : {"api-gate", "api-accept"}) {
      const std::optional<ThreadPriority> other = named_thread_priority(name);
      ASSERT_TRUE(other) << name;
      EXPECT_EQ(other->policy, priority.policy == WorkerPolicy::kIdle ? SCHED_IDLE : SCHED_OTHER) << name;
      if (priority.policy != WorkerPolicy::kIdle) {
        EXPECT_EQ(other->nice, 19) << name;
      }
      EXPECT_EQ(other->cpus, expected_cpus) << name;
    }
  }
}

}  // namespace
