// The threads that step a VectorEnv (python/src/vector_env.hpp, StepPool): every environment of
// a run is stepped exactly once, whatever the thread count and the count; a thread whose block
// is held up has its untouched environments taken by the others; the lowest environment's
// exception is rethrown; a bad count is refused. No wall-clock time is asserted: the one wait
// only bounds a hang.
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "python/src/vector_env.hpp"

namespace {

using isac::python::StepPool;

TEST(StepPool, EveryEnvironmentIsSteppedOncePerRun) {
  for (int threads : {1, 2, 3, 8}) {
    StepPool pool(threads);
    EXPECT_EQ(pool.num_threads(), threads);
    for (int count : {0, 1, 2, 7, 64, 1000}) {
      for (int run = 0; run < 20; ++run) {
        std::vector<std::atomic<int>> seen(static_cast<size_t>(count));
        pool.run(count, [&](int first, int last) {
          for (int e = first; e < last; ++e) seen[static_cast<size_t>(e)].fetch_add(1);
        });
        for (int e = 0; e < count; ++e) ASSERT_EQ(seen[static_cast<size_t>(e)].load(), 1) << threads << " " << count;
      }
    }
  }
}

TEST(StepPool, TheUntouchedEnvironmentsOfAHeldUpThreadAreTakenByTheOthers) {
  StepPool pool(2);
  const int count = 16;  // the worker's block: environments 8..15
  std::atomic<int> stolen{0};
  std::vector<std::thread::id> stepped_by(count);
  const std::thread::id caller = std::this_thread::get_id();
  pool.run(count, [&](int first, int last) {
    for (int e = first; e < last; ++e) {
      stepped_by[static_cast<size_t>(e)] = std::this_thread::get_id();
      if (e >= 8 && std::this_thread::get_id() == caller) stolen.fetch_add(1);
      // The worker's first environment waits until the caller has taken some of its block.
      if (e == 8 && std::this_thread::get_id() != caller) {
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        while (stolen.load() == 0 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
      }
    }
  });
  EXPECT_GT(stolen.load(), 0);
  // The caller stepped its own block, and took the worker's from the back.
  for (int e = 0; e < 8; ++e) EXPECT_EQ(stepped_by[static_cast<size_t>(e)], caller) << e;
  EXPECT_EQ(stepped_by[count - 1], caller);
}

TEST(StepPool, TheLowestEnvironmentsExceptionIsRethrown) {
  for (int threads : {1, 2, 4}) {
    StepPool pool(threads);
    try {
      pool.run(40, [](int first, int last) {
        for (int e = first; e < last; ++e)
          if (e == 5 || e == 30) throw std::runtime_error("env " + std::to_string(e));
      });
      ADD_FAILURE() << "nothing thrown";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "env 5") << threads;
    }
    // The pool steps on after it.
    std::atomic<int> steps{0};
    pool.run(40, [&](int first, int last) { steps.fetch_add(last - first); });
    EXPECT_EQ(steps.load(), 40);
  }
}

TEST(StepPool, BadThreadCountsAndCountsAreRefused) {
  EXPECT_THROW(StepPool(0), std::invalid_argument);
  EXPECT_THROW(StepPool(257), std::invalid_argument);
  StepPool pool(2);
  EXPECT_THROW(pool.run(-1, [](int, int) {}), std::invalid_argument);
  EXPECT_THROW(pool.run(StepPool::kMaxCount + 1, [](int, int) {}), std::invalid_argument);
  // One thread splits nothing: any count, in one call.
  StepPool one(1);
  int calls = 0, last = 0;
  one.run(StepPool::kMaxCount + 1, [&](int, int end) {
    ++calls;
    last = end;
  });
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(last, StepPool::kMaxCount + 1);
}

}  // namespace
