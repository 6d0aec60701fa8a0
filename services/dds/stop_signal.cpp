#include "services/dds/stop_signal.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

namespace isac::dds {

namespace {

sigset_t stop_set() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

}  // namespace

StopSignal::StopSignal(std::function<void(int)> on_stop) : on_stop_(std::move(on_stop)) {
  sigset_t set = stop_set();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  thread_ = std::thread([this] {
    sigset_t waited = stop_set();
    while (true) {
      int sig = 0;
      if (sigwait(&waited, &sig) != 0) continue;
      if (closing_) return;
      if (stopped_.exchange(true)) _exit(128 + sig);
      signal_ = sig;
      if (on_stop_) on_stop_(sig);
    }
  });
}

StopSignal::~StopSignal() {
  closing_ = true;
  pthread_kill(thread_.native_handle(), SIGTERM);
  thread_.join();
}

}  // namespace isac::dds
