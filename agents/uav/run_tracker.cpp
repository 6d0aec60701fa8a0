#include "agents/uav/run_tracker.hpp"

namespace isac::uav {

RunTracker::RunTracker(Clock::duration silence) : silence_(silence) {}

bool RunTracker::may_serve(uint64_t run_id, Clock::time_point now) {
  if (current_ == 0) return true;
  if (run_id == current_) {
    current_heard_ = now;
    return true;
  }
  return current_over(now);
}

void RunTracker::enter(uint64_t run_id, Clock::time_point now) {
  if (run_id == current_) return;
  current_ = run_id;
  current_finished_ = false;
  current_heard_ = now;
}

void RunTracker::finished(uint64_t run_id) {
  if (run_id == current_) current_finished_ = true;
}

void RunTracker::set_mode(uint64_t run_id, RunMode mode) {
  auto [it, inserted] = modes_.try_emplace(run_id, mode);
  if (!inserted) {
    it->second = mode;
    return;
  }
  mode_order_.push_back(run_id);
  while (mode_order_.size() > kKeptRuns) {
    // The served run's mode is kept whatever its age.
    const uint64_t oldest = mode_order_.front();
    mode_order_.pop_front();
    if (oldest == current_) {
      mode_order_.push_back(oldest);
      continue;
    }
    modes_.erase(oldest);
  }
}

RunMode RunTracker::mode(uint64_t run_id) const {
  auto it = modes_.find(run_id);
  return it == modes_.end() ? RunMode::kUnknown : it->second;
}

bool RunTracker::current_over(Clock::time_point now) const {
  if (current_ == 0 || current_finished_) return true;
  switch (mode(current_)) {
    case RunMode::kStopping:
    case RunMode::kGone:
      return true;
    case RunMode::kPaused:
      return false;
    case RunMode::kRunning:
    case RunMode::kUnknown:
      break;
  }
  return now - current_heard_ >= silence_;
}

const char* run_mode_name(RunMode mode) {
  switch (mode) {
    case RunMode::kRunning:
      return "running";
    case RunMode::kPaused:
      return "paused";
    case RunMode::kStopping:
      return "stopping";
    case RunMode::kGone:
      return "gone";
    case RunMode::kUnknown:
      break;
  }
  return "unknown";
}

}  // namespace isac::uav
