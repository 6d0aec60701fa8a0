// The twin's loop and public API (twin_impl.hpp): publish a step's observations, wait for
// the answers (Lockstep's rules), step the world model, publish the state.
#include "services/twin/twin.hpp"

#include <unistd.h>

#include <algorithm>
#include <random>
#include <stdexcept>

#include "services/dds/wire.hpp"
#include "services/twin/twin_impl.hpp"

namespace isac::twin {

namespace fdds = eprosima::fastdds::dds;

namespace {

uint64_t random_run_id() {
  std::random_device rd;
  uint64_t id = 0;
  while (id == 0) id = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  return id;
}

// The twin's shared-memory segment (with TwinOptions::shared_memory): room for four steps'
// samples (M observations and the state with its M(M-1) links; CDR sizes, rounded up), at
// least Fast DDS's 512 KiB. A sample that does not fit is dropped there and repaired only by
// the next heartbeat (100 ms).
uint32_t shm_segment_bytes(const sim::Model& model) {
  const uint64_t M = static_cast<uint64_t>(model.num_uavs);
  const uint64_t message_bytes = 24 + 4 * static_cast<uint64_t>(model.message_size);
  const uint64_t observation_bytes =
      64 + 4 * static_cast<uint64_t>(model.obs_size) + static_cast<uint64_t>(model.num_message_slots) * message_bytes;
  const uint64_t state_bytes = 512 + M * 72 + static_cast<uint64_t>(model.num_targets) * 64 +
                               static_cast<uint64_t>(model.num_bs) * 32 + M * (M - 1) * 24;
  const uint64_t bytes = 4 * (M * observation_bytes + state_bytes);
  return static_cast<uint32_t>(std::clamp<uint64_t>(bytes, 512 * 1024, uint64_t{1} << 30));
}

// The lockstep's rules from the twin's options.
LockstepRules rules_of(const sim::Model& model, const TwinOptions& o) {
  LockstepRules r;
  r.deadline_ms = o.deadline_ms;
  r.join_timeout_ms = o.join_timeout_ms;
  r.realtime = o.realtime;
  r.step_s = model.config.episode.step_s;
  r.start_paused = o.start_paused;
  r.seed = o.seed;
  return r;
}

}  // namespace

Twin::Impl::Impl(const sim::Model& m, const TwinOptions& o)
    : model(m),
      options(o),
      run_id(random_run_id()),
      state(sim::make_batch_state(model, 1)),
      actions(sim::make_batch_actions(model, 1)),
      answered(model.num_uavs, 0),
      constructed_at(Clock::now()),
      lockstep(model, run_id, rules_of(model, o)),
      scenario_listener(health, "isac/scenario writer"),
      state_listener(health, "isac/state writer"),
      episode_listener(health, "isac/episode writer"),
      policy_listener(health, "isac/policy writer"),
      mode_listener(health, "isac/twin_mode writer"),
      scenario_reader_listener(health, "isac/scenario reader", [this](fdds::DataReader* r) { on_scenario(r); }),
      control_listener(health, "isac/control reader", [this](fdds::DataReader* r) { on_control(r); }),
      agent_status_listener(health, "isac/agent_status reader", [this](fdds::DataReader* r) { on_agent_status(r); }),
      mode_reader_listener(health, "isac/twin_mode reader", [this](fdds::DataReader* r) { on_twin_mode(r); }) {
  // The host's claim first: a twin refused here never joins the domain.
  if (!options.lock_dir.empty() && options.discovery_ms > 0) {
    domain_lock = std::make_unique<DomainLock>(
        options.lock_dir, options.domain,
        "run " + std::to_string(run_id) + " (label " + (options.label.empty() ? "?" : options.label) + ", seed " +
            std::to_string(options.seed) + "), isac-twin pid " + std::to_string(::getpid()));
  }
  dds::ParticipantOptions po;
  po.domain = options.domain;
  po.name = options.name;
  po.statistics = options.statistics;
  po.shared_memory = options.shared_memory;
  if (options.shared_memory) po.shm_segment_bytes = shm_segment_bytes(model);
  po.settings = options.dds;
  participant = std::make_unique<dds::Participant>(po);
  // First the readers of other twins' claims and scenarios: those of a twin already on the
  // domain (durable) arrive during run()'s discovery window.
  participant->reader(dds::Channel::kTwinMode, &mode_reader_listener);
  participant->reader(dds::Channel::kScenario, &scenario_reader_listener);
  mode_writer = participant->writer(dds::Channel::kTwinMode, &mode_listener);
  scenario_writer = participant->writer(dds::Channel::kScenario, &scenario_listener);
  state_writer = participant->writer(dds::Channel::kState, &state_listener);
  transport = make_transport(options.batched_samples, *participant, model, *this, health);
  episode_writer = participant->writer(dds::Channel::kEpisode, &episode_listener);
  participant->reader(dds::Channel::kControl, &control_listener);
  participant->reader(dds::Channel::kAgentStatus, &agent_status_listener);
  policy_writer = participant->writer(dds::Channel::kPolicy, &policy_listener);
  frame.run_id(run_id);
  frame.links().reserve(static_cast<size_t>(model.num_uavs) * (model.num_uavs - 1));
}

Twin::Impl::~Impl() {
  // Listeners must not run while members go away: delete the entities first.
  participant.reset();
}

// ---- publishing ----

// Before episode `episode`: when it plays an offered checkpoint not yet confirmed, waits
// (options.policy_wait_ms at most) until the agents confirm it for every UAV.
void Twin::Impl::wait_for_policy(uint32_t episode) {
  std::unique_lock<std::mutex> lock(mu);
  if (!policy || policy_confirmed || episode < policy_from_episode) return;
  const std::string sha = policy->sha256;
  const auto ready = [&] {
    return lockstep.stop_requested() || confirmations.confirmed(run_id, sha, episode, model.num_uavs);
  };
  if (!cv.wait_for(lock, std::chrono::milliseconds(options.policy_wait_ms), ready)) {
    dds::log_line("warning: episode " + std::to_string(episode) + " starts without every agent on policy " +
                  policy->name + ": " + confirmations.unconfirmed(run_id, sha, episode, model.num_uavs));
  } else if (!lockstep.stop_requested()) {
    dds::log_line("every agent plays policy " + policy->name + " from episode " + std::to_string(episode));
  }
  policy_confirmed = true;
}

void Twin::Impl::publish_episode_event(isac::msg::EpisodeEventKind kind, uint32_t episode, const sim::EpisodeResult* r,
                                       uint32_t missed) {
  isac::msg::EpisodeEvent e;
  e.run_id(run_id);
  e.kind(kind);
  e.episode(episode);
  uint64_t seed = 0;
  {
    std::lock_guard<std::mutex> lock(mu);
    seed = lockstep.run_seed();
  }
  e.seed(seed);
  e.world_seed(sim::episode_world_seed(seed, episode));
  if (r) {
    e.steps(static_cast<uint32_t>(r->steps));
    e.coverage(r->coverage);
    e.instant_coverage_mean(r->instant_coverage_mean);
    e.discounted_reward(r->discounted_reward);
    e.total_reward(r->total_reward);
    e.efficiency(r->efficiency);
    e.missed_actions(missed);
  }
  episode_writer->write(&e);
}

void Twin::Impl::publish_state(uint32_t episode, const isac::msg::TwinCounters& totals, int missed, int missing,
                               double latency_ms) {
  frame.episode(episode);
  dds::fill_state(model, state, actions, answered, frame);
  auto& fm = frame.metrics();
  fm.missed_actions(missed);
  fm.missing_messages(missing);
  fm.step_latency_ms(latency_ms);
  frame.counters(totals);
  state_writer->write(&frame);
  std::shared_ptr<const isac::msg::ScenarioState> copy;
  if (options.keep_state || options.on_state) copy = std::make_shared<const isac::msg::ScenarioState>(frame);
  {
    std::lock_guard<std::mutex> lock(mu);
    lockstep.published(static_cast<uint32_t>(state.step[0]));
    if (options.keep_state) latest_state = copy;
  }
  if (options.on_state) options.on_state(copy);
}

isac::msg::TwinCounters Twin::Impl::snapshot_counters() const {
  isac::msg::TwinCounters c = lockstep.counters();
  c.incompatible_qos(health.incompatible_qos.load());
  c.samples_lost(health.samples_lost.load());
  c.samples_rejected(health.samples_rejected.load());
  return c;
}

// ---- the lockstep ----

void Twin::Impl::wait_for_answers(std::unique_lock<std::mutex>& lock, Clock::time_point deadline) {
  const auto every = std::chrono::milliseconds(options.resend_ms);
  Clock::time_point resend_at = options.resend_ms > 0 ? Clock::now() + every : Clock::time_point::max();
  while (!lockstep.due(Clock::now())) {
    cv.wait_until(lock, std::min(deadline, resend_at), [&] { return lockstep.answered_or_stopped(); });
    if (lockstep.due(Clock::now()) || Clock::now() < resend_at) continue;
    const std::vector<int> silent = lockstep.silent();
    lockstep.counters().resent_observations() += silent.size();
    lock.unlock();
    transport->resend(silent);
    lock.lock();
    resend_at = Clock::now() + every;
  }
}

// One step: observations out, answers in (or deadline), world stepped, state out. Returns
// kStopped / kReset when stopped or reset before the step could be taken.
Twin::Impl::Opened Twin::Impl::run_step(uint32_t episode, bool first_of_run, int& missed_out) {
  const uint32_t step = static_cast<uint32_t>(state.step[0]);
  uint64_t seed = 0;
  {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return lockstep.gate() != Gate::kWait; });
    if (lockstep.gate() == Gate::kStopped) return Opened::kStopped;
    if (lockstep.gate() == Gate::kReset) return Opened::kReset;
    lockstep.open(episode, step);
    seed = lockstep.run_seed();
  }
  const Clock::time_point published_at = Clock::now();
  transport->publish(state, {run_id, episode, step}, seed);
  const double publish_took_ms = std::chrono::duration<double, std::milli>(Clock::now() - published_at).count();
  std::optional<Closed> closed;
  uint64_t missed_so_far = 0;
  {
    std::unique_lock<std::mutex> lock(mu);
    const Clock::time_point deadline = lockstep.start_clock(published_at, first_of_run);
    wait_for_answers(lock, deadline);
    closed = lockstep.close(actions, answered);
    missed_so_far = lockstep.counters().missed_actions();
  }
  if (!closed) return Opened::kStopped;
  const int missed = closed->gaps.missed_actions, missing = closed->gaps.missing_messages;
  if (missed > 0 && (dds::log_verbose() || worth_logging(missed_so_far))) {
    dds::log_line("episode " + std::to_string(episode) + " step " + std::to_string(step) + ": " +
                  std::to_string(missed) + " UAV(s) missed the deadline and hovered silent");
  }
  const Clock::time_point step_started = Clock::now();
  sim::step_env(model, state, actions, 0);
  const double step_took_ms = std::chrono::duration<double, std::milli>(Clock::now() - step_started).count();
  isac::msg::TwinCounters totals;
  {
    std::lock_guard<std::mutex> lock(mu);
    publish_ms.add(publish_took_ms);
    world_step_ms.add(step_took_ms);
    totals = snapshot_counters();
  }
  missed_out = missed;
  publish_state(episode, totals, missed, missing, closed->latency_ms);
  if (options.realtime) {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_until(lock, lockstep.next_tick(), [&] { return lockstep.stop_requested(); });
  }
  return Opened::kOpen;
}

bool Twin::Impl::play_episode(uint32_t episode, bool& first, std::vector<sim::EpisodeResult>& results) {
  uint64_t seed = 0;
  {
    std::lock_guard<std::mutex> lock(mu);
    if (lockstep.stop_requested() || lockstep.end_requested()) return false;
    lockstep.begin_episode(episode);
  }
  wait_for_policy(episode);
  {
    std::lock_guard<std::mutex> lock(mu);
    seed = lockstep.run_seed();
  }
  sim::reset_env(model, state, 0, sim::episode_world_seed(seed, episode));
  std::fill(actions.move.begin(), actions.move.end(), sim::kHoverMove);
  std::fill(actions.power.begin(), actions.power.end(), sim::kSilentPower);
  std::fill(answered.begin(), answered.end(), 0);
  publish_episode_event(isac::msg::EPISODE_STARTED, episode, nullptr, 0);
  {
    isac::msg::TwinCounters totals;
    {
      std::lock_guard<std::mutex> lock(mu);
      totals = snapshot_counters();
    }
    publish_state(episode, totals, 0, 0, -1);
  }
  sim::EpisodeAccumulator acc(model.config.reward.discount);
  uint32_t missed_in_episode = 0;
  while (!state.done[0]) {
    int missed = 0;
    const Opened stepped = run_step(episode, first, missed);
    if (stepped == Opened::kReset) {
      std::lock_guard<std::mutex> lock(mu);
      const uint64_t next = lockstep.finish_reset();
      dds::log_line("episode " + std::to_string(episode) + " reset by command (not counted); the next plays run seed " +
                    std::to_string(next));
      return true;
    }
    if (stepped == Opened::kStopped) {
      dds::log_line("stopped during episode " + std::to_string(episode) + " (not counted)");
      return false;
    }
    first = false;
    missed_in_episode += static_cast<uint32_t>(missed);
    acc.add(state.metrics[0]);
  }
  const sim::EpisodeResult r = acc.result();
  results.push_back(r);
  {
    std::lock_guard<std::mutex> lock(mu);
    ++lockstep.counters().episodes();
  }
  publish_episode_event(isac::msg::EPISODE_FINISHED, episode, &r, missed_in_episode);
  if (options.on_episode) {
    options.on_episode({run_id, episode, seed, sim::episode_world_seed(seed, episode), r, missed_in_episode});
  }
  dds::log_line("episode " + std::to_string(episode) + ": coverage " + std::to_string(r.coverage) +
                ", instant coverage " + std::to_string(r.instant_coverage_mean) + ", discounted reward " +
                std::to_string(r.discounted_reward) + ", missed " + std::to_string(missed_in_episode) + " UAV-steps");
  return true;
}

std::vector<sim::EpisodeResult> Twin::Impl::run() {
  std::vector<sim::EpisodeResult> results;
  refuse_a_shared_domain();
  publish_scenario();
  {
    std::lock_guard<std::mutex> lock(mu);
    announce_mode();
    if (options.policy) publish_policy(options.policy, 0);
  }
  dds::log_line("run " + std::to_string(run_id) + " on domain " + std::to_string(options.domain) + ": " +
                std::to_string(model.num_uavs) + " UAVs, " + std::to_string(model.config.episode.max_steps) +
                " steps per episode, deadline " + std::to_string(options.deadline_ms) + " ms" +
                (options.realtime ? ", real time" : ", as fast as agents answer"));
  bool first = true;
  for (long e = 0; options.episodes == 0 || e < options.episodes; ++e) {
    if (!play_episode(static_cast<uint32_t>(e), first, results)) break;
  }
  {
    std::lock_guard<std::mutex> lock(mu);
    ending = true;
    announce_mode();
  }
  publish_episode_event(isac::msg::RUN_FINISHED, static_cast<uint32_t>(results.size()), nullptr, 0);
  episode_writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 500000000u));
  mode_writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 500000000u));
  {
    std::unique_lock<std::mutex> lock(mu);
    // A second agent found in a short run may not have sent its status yet: give it a moment
    // to be named in the log (bounded; nothing of the run waits on it).
    cv.wait_for(lock, std::chrono::seconds(3),
                [&] { return unnamed_second_writer_agents.empty() || lockstep.stop_requested(); });
    finished = true;
  }
  return results;
}

// ---- the public API ----

Twin::Twin(const sim::Model& model, const TwinOptions& options) {
  if (options.deadline_ms < 1) {
    throw std::invalid_argument("deadline_ms = " + std::to_string(options.deadline_ms) +
                                ": expected at least 1 (ms to wait for a step's answers)");
  }
  impl_ = std::make_unique<Impl>(model, options);
}

Twin::~Twin() = default;

std::vector<sim::EpisodeResult> Twin::run() { return impl_->run(); }

void Twin::stop() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->lockstep.request_stop();
  impl_->announce_mode();
  impl_->cv.notify_all();
}

isac::msg::TwinCounters Twin::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->snapshot_counters();
}

TwinTimings Twin::timings() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  TwinTimings t;
  t.step_latency_ms = impl_->lockstep.step_latency_ms();
  t.publish_ms = impl_->publish_ms;
  t.world_step_ms = impl_->world_step_ms;
  return t;
}

uint64_t Twin::run_id() const { return impl_->run_id; }

void Twin::end_after_episode() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->lockstep.end_after_episode();
}

std::string Twin::command(const TwinCommand& c) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  Impl& i = *impl_;
  if (i.lockstep.stop_requested() || i.finished) return "the twin is stopping";
  const std::string refused = i.lockstep.command(c);
  if (!refused.empty()) return refused;
  switch (c.kind) {
    case TwinCommand::Kind::kStart:
    case TwinCommand::Kind::kResume:
      dds::log_line(std::string(c.kind == TwinCommand::Kind::kStart ? "started" : "resumed") + " by command");
      break;
    case TwinCommand::Kind::kPause:
      dds::log_line("paused by command");
      break;
    case TwinCommand::Kind::kStop:
      dds::log_line("stop requested by command");
      break;
    case TwinCommand::Kind::kStep:
    case TwinCommand::Kind::kReset:
      break;
  }
  i.announce_mode();
  i.cv.notify_all();
  return "";
}

TwinSnapshot Twin::snapshot() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  const Impl& i = *impl_;
  TwinSnapshot s;
  s.run_id = i.run_id;
  s.seed = i.lockstep.run_seed();
  s.paused = i.lockstep.paused();
  s.stopping = i.lockstep.stop_requested();
  s.finished = i.finished;
  s.episode = i.lockstep.episode();
  s.step = i.lockstep.published_step();
  for (size_t m = 0; m < i.answered.size(); ++m) {
    if (i.answered[m]) s.matched_uavs.push_back(static_cast<int>(m));
  }
  s.state = i.latest_state;
  s.policy = i.policy;
  s.policy_from_episode = i.policy_from_episode;
  s.policy_confirmed = i.policy_confirmed;
  return s;
}

uint32_t Twin::offer_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint) {
  if (!checkpoint) throw std::invalid_argument("offer_policy: no checkpoint");
  std::lock_guard<std::mutex> lock(impl_->mu);
  Impl& i = *impl_;
  const uint32_t from = i.lockstep.episode() + 1;
  i.publish_policy(std::move(checkpoint), from);
  i.cv.notify_all();
  return from;
}

}  // namespace isac::twin
