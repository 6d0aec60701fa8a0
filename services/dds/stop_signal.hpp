// StopSignal: turns SIGINT and SIGTERM into a call on a dedicated thread, so that the DDS
// programs stop cleanly (entities deleted, summary printed) instead of dying in a handler.
// Construct it first in main(), before any other thread exists: it blocks both signals in
// the calling thread, and every thread started later inherits the mask. StopForwarder hands
// the signal on to whatever object is running at the time (a twin, an agent).
#pragma once

#include <atomic>
#include <functional>
#include <mutex>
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

// Forwards a stop to the T (anything with stop()) live at the time, or to the next one made
// live once a stop came. Declare it before the StopSignal whose on_stop calls stop(), so that
// it outlives the signal thread.
template <class T>
class StopForwarder {
 public:
  // Makes `target` the live one for this object's lifetime; stops it at once when a stop
  // has already come.
  class Live {
   public:
    Live(StopForwarder& forwarder, T& target) : forwarder_(forwarder) {
      std::lock_guard<std::mutex> lock(forwarder_.mu_);
      forwarder_.live_ = &target;
      if (forwarder_.stopped_) target.stop();
    }
    ~Live() {
      std::lock_guard<std::mutex> lock(forwarder_.mu_);
      forwarder_.live_ = nullptr;
    }
    Live(const Live&) = delete;
    Live& operator=(const Live&) = delete;

   private:
    StopForwarder& forwarder_;
  };

  // Stops the live target, if any, and every later one (callable from any thread).
  void stop() {
    std::lock_guard<std::mutex> lock(mu_);
    stopped_ = true;
    if (live_) live_->stop();
  }

 private:
  std::mutex mu_;
  T* live_ = nullptr;
  bool stopped_ = false;
};

}  // namespace isac::dds
