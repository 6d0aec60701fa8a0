#include "services/twin/lockstep.hpp"

#include <algorithm>

namespace isac::twin {

namespace {

// The kind of an answer sample, and its UAV.
AnswerKind kind_of(const isac::msg::Action&) { return AnswerKind::kAction; }
AnswerKind kind_of(const isac::msg::Message&) { return AnswerKind::kMessage; }
int uav_of(const isac::msg::Action& a) { return a.uav_id(); }
int uav_of(const isac::msg::Message& m) { return m.sender(); }

// The counters of one kind of answer.
struct AnswerCounters {
  uint64_t &received, &accepted, &rejected, &stale;
};
AnswerCounters counters_for(isac::msg::TwinCounters& c, const isac::msg::Action&) {
  return {c.received_actions(), c.accepted_actions(), c.rejected_actions(), c.stale_actions()};
}
AnswerCounters counters_for(isac::msg::TwinCounters& c, const isac::msg::Message&) {
  return {c.received_messages(), c.accepted_messages(), c.rejected_messages(), c.stale_messages()};
}

Check check_of(const sim::Model& model, const isac::msg::Action& a, const StepKey& key, bool open) {
  return check_action(model, a, key, open);
}
Check check_of(const sim::Model& model, const isac::msg::Message& m, const StepKey& key, bool open) {
  return check_message(model, m, key, open);
}

}  // namespace

Lockstep::Lockstep(const sim::Model& model, uint64_t run_id, const LockstepRules& rules)
    : model_(model),
      rules_(rules),
      paused_(rules.start_paused),
      run_seed_(rules.seed),
      answers_(model.num_uavs, model.message_size) {
  key_.run_id = run_id;
}

std::string Lockstep::command(const TwinCommand& c) {
  switch (c.kind) {
    case TwinCommand::Kind::kStart:
    case TwinCommand::Kind::kResume:
      paused_ = false;
      paused_steps_ = 0;
      break;
    case TwinCommand::Kind::kPause:
      paused_ = true;
      paused_steps_ = 0;
      break;
    case TwinCommand::Kind::kStop:
      stop_requested_ = true;
      break;
    case TwinCommand::Kind::kStep:
      if (!paused_) return "step needs a paused twin (mode is running): pause first";
      paused_steps_ += c.steps;
      break;
    case TwinCommand::Kind::kReset:
      if (end_requested_) {
        // A new run is queued (a scenario PUT): it starts at once; this episode is not counted.
        stop_requested_ = true;
        break;
      }
      reset_requested_ = true;
      reset_seed_ = c.seed;
      paused_steps_ = 0;
      break;
  }
  return "";
}

Gate Lockstep::gate() const {
  if (stop_requested_) return Gate::kStopped;
  if (reset_requested_) return Gate::kReset;
  if (paused_ && paused_steps_ == 0) return Gate::kWait;
  return Gate::kOpen;
}

uint64_t Lockstep::finish_reset() {
  reset_requested_ = false;
  run_seed_ = reset_seed_.value_or(run_seed_);
  return run_seed_;
}

void Lockstep::open(uint32_t episode, uint32_t step) {
  if (paused_ && paused_steps_ > 0) --paused_steps_;
  key_.episode = episode;
  key_.step = step;
  open_ = true;
  answers_.clear();
}

LockstepClock::time_point Lockstep::start_clock(LockstepClock::time_point published_at, bool first_of_run) {
  published_at_ = published_at;
  deadline_ = published_at + std::chrono::milliseconds(rules_.deadline_ms);
  if (first_of_run && rules_.join_timeout_ms > 0) {
    deadline_ = published_at + std::chrono::milliseconds(rules_.join_timeout_ms);
  }
  if (rules_.realtime) {
    next_tick_ =
        std::max(next_tick_, published_at) + std::chrono::microseconds(static_cast<int64_t>(rules_.step_s * 1e6));
    if (!first_of_run) deadline_ = std::min(deadline_, next_tick_);
  }
  return deadline_;
}

std::vector<int> Lockstep::silent() const {
  std::vector<int> uavs;
  for (int m = 0; m < model_.num_uavs; ++m) {
    if (!answers_.has_action(m)) uavs.push_back(m);
  }
  return uavs;
}

bool Lockstep::due(LockstepClock::time_point now) const {
  return stop_requested_ || answers_.all_complete() || now >= deadline_;
}

std::optional<Closed> Lockstep::close(sim::BatchActions& actions, std::vector<uint8_t>& answered) {
  open_ = false;
  if (stop_requested_ && !answers_.all_complete()) return std::nullopt;
  Closed c;
  if (answers_.all_complete()) {
    c.latency_ms = std::chrono::duration<double, std::milli>(all_answered_at_ - published_at_).count();
    step_latency_ms_.add(c.latency_ms);
  }
  c.gaps = answers_.apply(actions, answered);
  counters_.missed_actions() += c.gaps.missed_actions;
  counters_.missing_messages() += c.gaps.missing_messages;
  ++counters_.steps();
  return c;
}

template <class Sample>
Taken Lockstep::take_sample(const Sample& sample, const AgentId& agent, LockstepClock::time_point now) {
  AnswerCounters n = counters_for(counters_, sample);
  ++n.received;
  Taken t;
  t.check = check_of(model_, sample, key_, open_);
  if (t.check.verdict == Verdict::kRejected) {
    ++n.rejected;
    return t;
  }
  Recorded r = Recorded::kDuplicate;
  if (t.check.verdict != Verdict::kStale) {
    const Claim claim = answers_.claim(uav_of(sample), agent, kind_of(sample));
    t.first = claim.first;
    t.dropped = claim.dropped;
    if (claim.dropped) ++counters_.second_writers();
    if (claim.accept) r = answers_.record(sample, claim.replace);
  }
  if (r == Recorded::kDuplicate) {
    ++n.stale;
    t.duplicate = true;
    return t;
  }
  ++n.accepted;
  if (r == Recorded::kCompletedAll) {
    all_answered_at_ = now;
    t.completed_all = true;
  }
  return t;
}

Taken Lockstep::take(const isac::msg::Action& action, const AgentId& agent, LockstepClock::time_point now) {
  return take_sample(action, agent, now);
}

Taken Lockstep::take(const isac::msg::Message& message, const AgentId& agent, LockstepClock::time_point now) {
  return take_sample(message, agent, now);
}

}  // namespace isac::twin
