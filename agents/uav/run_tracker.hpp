// RunTracker: which twin run an agent serves, without DDS. An agent serves one run at a time
// (docs/twin.md, "Runs"): the run of the first observation it can serve, until that run is
// over. A run is over when its twin says so (RUN_FINISHED, or its isac/twin_mode says
// stopping), when its twin is gone (the mode's instance is no longer alive: a killed twin's
// participant lease ended), or when it has been silent for `silence` while not paused (a twin
// that never announced a mode). A paused run is never over by silence, however long the
// pause. Observations of another run while the served one is live are foreign: counted,
// not served. The clock is passed in, so tests drive it.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>

namespace isac::uav {

// What a twin said of its run (isac/twin_mode), or that it is gone.
enum class RunMode { kUnknown, kRunning, kPaused, kStopping, kGone };

class RunTracker {
 public:
  using Clock = std::chrono::steady_clock;

  // `silence`: how long a served run that is not paused may send nothing before another
  // run's observations are served.
  explicit RunTracker(Clock::duration silence);

  // The served run (0: none yet).
  uint64_t current() const { return current_; }
  // Whether an observation of `run_id` arriving at `now` may be served: it is of the served
  // run (which is then heard at `now`), no run is served yet, or the served run is over.
  bool may_serve(uint64_t run_id, Clock::time_point now);
  // Makes `run_id` the served run from `now` on.
  void enter(uint64_t run_id, Clock::time_point now);
  // The twin of `run_id` finished it (RUN_FINISHED).
  void finished(uint64_t run_id);
  // The twin of `run_id` announced `mode` (kGone: its mode's writer is gone).
  void set_mode(uint64_t run_id, RunMode mode);
  // The last mode known of `run_id`.
  RunMode mode(uint64_t run_id) const;
  // Whether the served run is over at `now` (see the header comment).
  bool current_over(Clock::time_point now) const;

 private:
  // Runs whose mode is kept: the newest few.
  static constexpr size_t kKeptRuns = 16;
  Clock::duration silence_;
  uint64_t current_ = 0;
  bool current_finished_ = false;
  Clock::time_point current_heard_{};
  std::map<uint64_t, RunMode> modes_;
  // Run ids of modes_, oldest first.
  std::deque<uint64_t> mode_order_;
};

// The name of a mode for logs: "running", "paused", "stopping", "gone", "unknown".
const char* run_mode_name(RunMode mode);

}  // namespace isac::uav
