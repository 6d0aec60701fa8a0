// StopSignal: turns SIGINT and SIGTERM into a call on a dedicated thread, so that the DDS
// programs stop cleanly (entities deleted, summary printed) instead of dying in a handler.
// Construct it first in main(), before any other thread exists: it blocks both signals in
// the calling thread, and every thread started later inherits the mask.
#pragma once

#include <atomic>
#include <functional>
#include <thread>

namespace isac::dds {

class StopSignal {
 public:
  // `on_stop(signal)` runs on the signal thread at the first SIGINT/SIGTERM; a second one
  // exits the process at once with 128 + signal.
  explicit StopSignal(std::function<void(int)> on_stop);
  ~StopSignal();
  StopSignal(const StopSignal&) = delete;
  StopSignal& operator=(const StopSignal&) = delete;
  // Whether a stop signal has arrived.
  bool stopped() const { return stopped_.load(); }
  // The signal that arrived (0 when none).
  int signal() const { return signal_.load(); }

 private:
  std::function<void(int)> on_stop_;
  std::atomic<bool> stopped_{false}, closing_{false};
  std::atomic<int> signal_{0};
  std::thread thread_;
};

}  // namespace isac::dds
