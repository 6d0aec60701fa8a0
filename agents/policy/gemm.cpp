#include "agents/policy/gemm.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#define GEMM_NS baseline
#include "agents/policy/gemm_kernels.inc"

namespace isac::policy {

namespace avx2 {
void abt(const float* a, const float* b, const float* bias, float* c, int m, int n, int k);
void abt_add(const float* a, const float* b, float* c, int m, int n, int k);
void ab(const float* a, const float* b, float* c, int m, int n, int k);
void atb(const float* a, int lda, const float* b, float* c, int m, int n, int k);
}  // namespace avx2

namespace {
const bool kAvx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");

// Products with at least this many multiply-adds are split over the pool's threads.
constexpr double kSplitMultiplyAdds = 1 << 22;

// Helper threads for large products: the caller computes part 0, helper i part i + 1. One
// product uses the pool at a time; a product that finds it busy (another thread's) runs
// serially, so concurrent callers (rollout threads) stay correct.
class Pool {
 public:
  ~Pool() { set_threads(1); }

  void set_threads(int threads) {
    std::lock_guard<std::mutex> use(use_mu_);
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    start_.notify_all();
    for (auto& w : workers_) w.join();
    workers_.clear();
    stop_ = false;
    parts_ = std::max(1, threads);
    // New helpers wait for the next product, not the ones already done.
    for (int i = 1; i < parts_; ++i) workers_.emplace_back([this, i, now = generation_] { work(i, now); });
  }

  int threads() const { return parts_; }

  // Runs part(i, parts) for every i in [0, parts) and returns true, or returns false (and runs
  // nothing) when the pool has one thread or is in use.
  bool run(const std::function<void(int, int)>& part) {
    std::unique_lock<std::mutex> use(use_mu_, std::try_to_lock);
    if (!use.owns_lock() || parts_ == 1) return false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      job_ = &part;
      pending_ = parts_ - 1;
      ++generation_;
    }
    start_.notify_all();
    part(0, parts_);
    std::unique_lock<std::mutex> lock(mu_);
    done_.wait(lock, [&] { return pending_ == 0; });
    return true;
  }

 private:
  void work(int index, uint64_t seen) {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      start_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      const auto* job = job_;
      lock.unlock();
      (*job)(index, parts_);
      lock.lock();
      if (--pending_ == 0) done_.notify_one();
    }
  }

  std::mutex use_mu_, mu_;
  std::condition_variable start_, done_;
  std::vector<std::thread> workers_;
  const std::function<void(int, int)>* job_ = nullptr;
  uint64_t generation_ = 0;
  int pending_ = 0;
  // Read without the locks by threads(); written only while use_mu_ is held.
  std::atomic<int> parts_{1};
  bool stop_ = false;
};

Pool& pool() {
  static Pool p;
  return p;
}

// Rows [first, last) of part `i` of `parts` over m rows.
int part_row(int m, int i, int parts) { return static_cast<int>(static_cast<int64_t>(m) * i / parts); }

// Runs rows(first, count) over the pool when the product is large, else at once.
template <typename Rows>
void split_rows(int m, int n, int k, const Rows& rows) {
  if (pool().threads() > 1 && m >= 2 * pool().threads() && static_cast<double>(m) * n * k >= kSplitMultiplyAdds) {
    const std::function<void(int, int)> part = [&](int i, int parts) {
      const int first = part_row(m, i, parts);
      rows(first, part_row(m, i + 1, parts) - first);
    };
    if (pool().run(part)) return;
  }
  rows(0, m);
}

}  // namespace

bool gemm_uses_avx2() { return kAvx2; }

void set_gemm_threads(int threads) { pool().set_threads(threads); }

int gemm_threads() { return pool().threads(); }

void gemm_abt(const float* a, const float* b, const float* bias, float* c, int m, int n, int k) {
  split_rows(m, n, k, [&](int r, int rows) {
    kAvx2 ? avx2::abt(a + static_cast<size_t>(r) * k, b, bias, c + static_cast<size_t>(r) * n, rows, n, k)
          : baseline::abt(a + static_cast<size_t>(r) * k, b, bias, c + static_cast<size_t>(r) * n, rows, n, k);
  });
}

void gemm_abt_add(const float* a, const float* b, float* c, int m, int n, int k) {
  split_rows(m, n, k, [&](int r, int rows) {
    kAvx2 ? avx2::abt_add(a + static_cast<size_t>(r) * k, b, c + static_cast<size_t>(r) * n, rows, n, k)
          : baseline::abt_add(a + static_cast<size_t>(r) * k, b, c + static_cast<size_t>(r) * n, rows, n, k);
  });
}

void gemm_ab(const float* a, const float* b, float* c, int m, int n, int k) {
  split_rows(m, n, k, [&](int r, int rows) {
    kAvx2 ? avx2::ab(a + static_cast<size_t>(r) * k, b, c + static_cast<size_t>(r) * n, rows, n, k)
          : baseline::ab(a + static_cast<size_t>(r) * k, b, c + static_cast<size_t>(r) * n, rows, n, k);
  });
}

void gemm_atb(const float* a, const float* b, float* c, int m, int n, int k) {
  // C's rows are A's columns: each part takes a block of them (every part sums over all k).
  split_rows(m, n, k, [&](int r, int rows) {
    kAvx2 ? avx2::atb(a + r, m, b, c + static_cast<size_t>(r) * n, rows, n, k)
          : baseline::atb(a + r, m, b, c + static_cast<size_t>(r) * n, rows, n, k);
  });
}

}  // namespace isac::policy
