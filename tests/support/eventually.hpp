// Polling for a condition in tests: waits bound a hang; no test asserts a wall-clock time.
#pragma once

#include <chrono>
#include <thread>

namespace isac::test_support {

// Polls `done` every `period` for up to `limit`; true when it held.
template <class Pred>
bool eventually(Pred done, std::chrono::milliseconds limit, std::chrono::milliseconds period) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(period);
  }
  return done();
}

}  // namespace isac::test_support
