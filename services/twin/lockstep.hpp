// Lockstep: the rules of the twin's lockstep, with no DDS, no thread and no clock of its own.
// It holds the step state machine of one run: the mode (paused, steps to take while paused,
// stop, reset, end after the episode), the open step with its deadline, the answer table with
// each answer's verdict and the lockstep counters, and the episode and run seed. The caller
// (Twin) holds one mutex around every call, publishes, waits on its condition variable until
// the times this gives, and logs what the results say; every call that needs the time takes
// it, so tests drive deadlines deterministically (tests/twin/lockstep_test.cpp).
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "isac_idl/isac.h"
#include "services/sim/world.hpp"
#include "services/twin/answers.hpp"
#include "services/twin/histogram.hpp"
#include "services/twin/validate.hpp"

namespace isac::twin {

// The clock of the lockstep (steady: deadlines survive wall-clock changes).
using LockstepClock = std::chrono::steady_clock;

// A command for the loop, applied between steps (the HTTP API's POST /api/v1/control).
struct TwinCommand {
  // start = resume; step advances `steps` steps while paused; reset abandons the episode
  // (not counted) and plays the next one with run seed `seed` (the run's seed when none).
  enum class Kind { kStart, kPause, kResume, kStop, kStep, kReset };
  Kind kind = Kind::kPause;
  uint64_t steps = 1;
  std::optional<uint64_t> seed;
};

// The timing rules of a run.
struct LockstepRules {
  // Longest wait for a step's answers (ms, >= 1).
  int deadline_ms = 200;
  // Longest wait for every UAV's first answer of the run (ms); 0 = the plain deadline.
  int join_timeout_ms = 10000;
  // Real time: one step per `step_s` of wall clock; the deadline is capped by the next tick.
  bool realtime = false;
  double step_s = 1.0;
  // Start paused (the first step waits for a start, resume or step command).
  bool start_paused = false;
  // The run seed until a reset names another.
  uint64_t seed = 1;
};

// What the loop may do next (Lockstep::gate).
enum class Gate {
  // A step may open now.
  kOpen,
  // Paused with no step to take: wait for a command.
  kWait,
  // A stop was asked for.
  kStopped,
  // A reset was asked for: the episode is abandoned.
  kReset
};

// What taking one answer did, for the caller to log and publish.
struct Taken {
  // The verdict (kAccepted also for an answer that was a duplicate: see `duplicate`).
  Check check;
  // A duplicate of an answer already taken this step (or from a dropped agent): counted stale.
  bool duplicate = false;
  // With it every UAV's answer is complete.
  bool completed_all = false;
  // An agent dropped for this UAV now (answering a UAV another agent serves), and the first.
  std::optional<AgentId> dropped;
  AgentId first{};
};

// How the step closed (Lockstep::close).
struct Closed {
  // Who fell short.
  AnswerGaps gaps;
  // Observations published -> last answer in (ms); -1 when the deadline came first.
  double latency_ms = -1;
};

class Lockstep {
 public:
  // The lockstep of run `run_id` over `model` (kept by reference: it must outlive this).
  Lockstep(const sim::Model& model, uint64_t run_id, const LockstepRules& rules);

  // ---- commands (any thread, under the caller's mutex) ----
  // Applies `command`; returns why it cannot apply (empty when accepted).
  std::string command(const TwinCommand& command);
  // Pauses or resumes (isac/control), keeping the paused steps as the command path does not.
  void set_paused(bool paused) { paused_ = paused; }
  // Asks the loop to stop after the current step.
  void request_stop() { stop_requested_ = true; }
  // Asks the loop to end the run when the current episode ends (a new run is queued: a
  // reset command then ends this run at once, so that the new one starts).
  void end_after_episode() { end_requested_ = true; }

  // ---- the loop ----
  // Whether a step may open now (kOpen), or what holds it.
  Gate gate() const;
  // Opens step `step` of `episode` for answers (a step taken while paused uses one of the
  // paused steps); its observations are then published.
  void open(uint32_t episode, uint32_t step);
  // Starts the open step's clock at `published_at` (its observations are out); returns when
  // it stops waiting: deadline_ms after `published_at` (join_timeout_ms for the run's first
  // step), in real time no later than the next tick, which it advances by one step_s.
  LockstepClock::time_point start_clock(LockstepClock::time_point published_at, bool first_of_run);
  // Whether every UAV answered the open step, or a stop was asked for (what a wait ends on).
  bool answered_or_stopped() const { return stop_requested_ || answers_.all_complete(); }
  // The UAVs without an action in the open step (their observations are written again).
  std::vector<int> silent() const;
  // Whether the open step is done waiting at `now`: every answer in, past the deadline, or
  // a stop asked for.
  bool due(LockstepClock::time_point now) const;
  // Closes the open step: turns the answers into environment 0 of `actions` and `answered`,
  // counts the step and who fell short; nullopt when a stop came before every UAV answered.
  std::optional<Closed> close(sim::BatchActions& actions, std::vector<uint8_t>& answered);
  // The real-time tick the loop waits for after a step.
  LockstepClock::time_point next_tick() const { return next_tick_; }
  // An episode starts (the episode snapshot() names).
  void begin_episode(uint32_t episode) { episode_ = episode; }
  // The reset asked for is done: the next episode plays the seed it named; returns it.
  uint64_t finish_reset();
  // The state of the episode just published (its step).
  void published(uint32_t step) { published_step_ = step; }

  // ---- answers (DDS threads) ----
  // Takes an action or a message of `agent` for the open step: checks it, claims its UAV
  // for the agent, records it, and counts the verdict.
  Taken take(const isac::msg::Action& action, const AgentId& agent, LockstepClock::time_point now);
  Taken take(const isac::msg::Message& message, const AgentId& agent, LockstepClock::time_point now);

  // ---- what it knows ----
  bool paused() const { return paused_; }
  bool stop_requested() const { return stop_requested_; }
  bool end_requested() const { return end_requested_; }
  bool reset_requested() const { return reset_requested_; }
  // The run seed episodes are played with now.
  uint64_t run_seed() const { return run_seed_; }
  // The episode being played, and the step of the last published state.
  uint32_t episode() const { return episode_; }
  uint32_t published_step() const { return published_step_; }
  // The open step (valid while is_open()).
  const StepKey& key() const { return key_; }
  bool is_open() const { return open_; }
  // The lockstep counters (the caller adds the DDS ones it keeps: foreign twins, ...).
  isac::msg::TwinCounters& counters() { return counters_; }
  const isac::msg::TwinCounters& counters() const { return counters_; }
  // Observations published -> last answer in, per step all UAVs answered in time.
  const DurationHistogram& step_latency_ms() const { return step_latency_ms_; }

 private:
  template <class Sample>
  Taken take_sample(const Sample& sample, const AgentId& agent, LockstepClock::time_point now);

  const sim::Model& model_;
  const LockstepRules rules_;
  StepKey key_;
  bool open_ = false;
  bool paused_ = false, stop_requested_ = false, end_requested_ = false, reset_requested_ = false;
  // Steps still to take while paused (step commands), the seed a reset names.
  uint64_t paused_steps_ = 0;
  std::optional<uint64_t> reset_seed_;
  uint64_t run_seed_ = 1;
  uint32_t episode_ = 0, published_step_ = 0;
  AnswerTable answers_;
  // When the open step's observations went out, when it stops waiting, when its last answer
  // came, and the next real-time tick (the epoch before the first step).
  LockstepClock::time_point published_at_{}, deadline_{}, all_answered_at_{}, next_tick_{};
  isac::msg::TwinCounters counters_;
  DurationHistogram step_latency_ms_;
};

}  // namespace isac::twin
