#include "services/twin/twin_api.hpp"

#include "services/dds/counters.hpp"
#include "services/dds/json.hpp"
#include "services/sim/config.hpp"
#include "services/sim/world.hpp"
#include "services/twin/run_budget.hpp"
#include "services/twin/state_json.hpp"

namespace isac::twin {

namespace {

// Upper bounds (ms) of the step-latency buckets /metrics reports.
const std::vector<double> kLatencyBounds_ms = {0.1, 0.25, 0.5, 1, 2.5, 5, 10, 25, 50, 100, 250, 500, 1000, 2500, 10000};

TwinCommand::Kind twin_kind(api::Command::Kind kind) {
  switch (kind) {
    case api::Command::Kind::kStart:
      return TwinCommand::Kind::kStart;
    case api::Command::Kind::kPause:
      return TwinCommand::Kind::kPause;
    case api::Command::Kind::kResume:
      return TwinCommand::Kind::kResume;
    case api::Command::Kind::kStop:
      return TwinCommand::Kind::kStop;
    case api::Command::Kind::kStep:
      return TwinCommand::Kind::kStep;
    case api::Command::Kind::kReset:
      return TwinCommand::Kind::kReset;
  }
  return TwinCommand::Kind::kPause;
}

}  // namespace

TwinApi::TwinApi(api::RunHistory& history, std::string label) : history_(history), label_(std::move(label)) {}

void TwinApi::attach(Twin* twin, const nlohmann::json& config, uint64_t seed) {
  std::lock_guard<std::mutex> lock(mu_);
  twin_ = twin;
  config_ = config;
  num_uavs_ = config.at("uav").value("count", 0);
  if (twin) history_.begin_run({twin->run_id(), seed, label_, config, api::utc_now_rfc3339(), "", 0});
}

void TwinApi::detach() {
  std::lock_guard<std::mutex> lock(mu_);
  if (twin_) history_.end_run(twin_->run_id(), api::utc_now_rfc3339());
  twin_ = nullptr;
}

void TwinApi::record(const FinishedEpisode& e) {
  api::EpisodeRecord r;
  r.run_id = e.run_id;
  r.episode = e.episode;
  r.seed = e.seed;
  r.world_seed = e.world_seed;
  r.steps = static_cast<uint64_t>(e.result.steps);
  r.coverage = e.result.coverage;
  r.instant_coverage_mean = e.result.instant_coverage_mean;
  r.discounted_reward = e.result.discounted_reward;
  r.total_reward = e.result.total_reward;
  r.efficiency = e.result.efficiency;
  r.missed_actions = e.missed_actions;
  r.finished_at = api::utc_now_rfc3339();
  history_.add_episode(r);
  if (events_) events_->publish("episode", api::to_json(r));
  std::lock_guard<std::mutex> lock(mu_);
  last_episode_ = r;
}

void TwinApi::set_events(api::EventHub* events) { events_ = events; }

void TwinApi::publish_state(const std::shared_ptr<const isac::msg::ScenarioState>& state) {
  if (!events_ || !state) return;
  events_->publish_lazy(api::EventHub::kStateType, [state] { return state_json_text(*state); });
}

std::optional<nlohmann::json> TwinApi::take_pending_scenario() {
  std::lock_guard<std::mutex> lock(mu_);
  std::optional<nlohmann::json> pending = std::move(pending_);
  pending_.reset();
  return pending;
}

std::optional<uint64_t> TwinApi::take_reset_seed() {
  std::lock_guard<std::mutex> lock(mu_);
  std::optional<uint64_t> seed = reset_seed_;
  reset_seed_.reset();
  return seed;
}

bool TwinApi::stop_requested() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stop_;
}

void TwinApi::note_stop() {
  std::lock_guard<std::mutex> lock(mu_);
  stop_ = true;
}

api::TwinStatus TwinApi::status() const {
  std::lock_guard<std::mutex> lock(mu_);
  api::TwinStatus st;
  st.num_uavs = static_cast<int>(num_uavs_);
  st.policy = label_;
  if (!twin_) return st;
  const TwinSnapshot s = twin_->snapshot();
  st.run_id = s.run_id;
  st.seed = s.seed;
  st.mode = (s.stopping || s.finished) ? api::Mode::kStopped : s.paused ? api::Mode::kPaused : api::Mode::kRunning;
  st.episode = s.episode;
  st.step = s.step;
  st.matched_uavs = s.matched_uavs;
  st.participant_up = !s.finished;
  if (s.policy) {
    st.policy = s.policy->name;
    st.policy_sha256 = s.policy->sha256;
    st.policy_from_episode = s.policy_from_episode;
    st.policy_confirmed = s.policy_confirmed;
  }
  return st;
}

std::optional<std::pair<uint64_t, uint32_t>> TwinApi::offer_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!twin_) return std::nullopt;
  const uint32_t from = twin_->offer_policy(checkpoint);
  policy_ = std::move(checkpoint);
  return std::make_pair(twin_->run_id(), from);
}

void TwinApi::restore_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint) {
  std::lock_guard<std::mutex> lock(mu_);
  policy_ = std::move(checkpoint);
}

std::shared_ptr<const PolicyCheckpoint> TwinApi::active_policy() const {
  std::lock_guard<std::mutex> lock(mu_);
  return policy_;
}

nlohmann::json TwinApi::scenario() const {
  std::lock_guard<std::mutex> lock(mu_);
  return config_;
}

std::optional<nlohmann::json> TwinApi::pending_scenario() const {
  std::lock_guard<std::mutex> lock(mu_);
  return pending_;
}

void TwinApi::set_scenario_recorder(std::function<void(const nlohmann::json&)> recorder) {
  std::lock_guard<std::mutex> lock(mu_);
  scenario_recorder_ = std::move(recorder);
}

std::optional<api::Refusal> TwinApi::put_scenario(const nlohmann::json& document) {
  std::lock_guard<std::mutex> lock(mu_);
  if (stop_ || !twin_) return api::Refusal{"the twin is stopping"};
  // A run the process cannot hold is refused here, not met as std::bad_alloc at the next run.
  check_twin_run_fits(sim::make_model(sim::parse_config(document)));
  if (scenario_recorder_) scenario_recorder_(document);
  pending_ = document;
  twin_->end_after_episode();
  return std::nullopt;
}

nlohmann::json TwinApi::state_json() const {
  std::lock_guard<std::mutex> lock(mu_);
  if (!twin_) return nullptr;
  const TwinSnapshot s = twin_->snapshot();
  if (!s.state) return nullptr;
  return dds::to_json(*s.state);
}

api::TwinMetrics TwinApi::metrics() const {
  std::lock_guard<std::mutex> lock(mu_);
  api::TwinMetrics m;
  m.last_episode = last_episode_;
  isac::msg::TwinCounters counters;
  DurationHistogram latency;
  if (twin_) {
    counters = twin_->counters();
    latency = twin_->timings().step_latency_ms;
    const TwinSnapshot s = twin_->snapshot();
    if (s.state && s.state->step() > 0) {
      const auto& sm = s.state->metrics();
      const double efficiency =
          sm.transmitted() > 0 ? static_cast<double>(sm.decoded()) / static_cast<double>(sm.transmitted()) : 1.0;
      m.last_step = api::StepMetrics{sm.episode_coverage(), sm.instant_coverage(), sm.reward(), efficiency};
    }
  }
  for (const dds::TwinCounterField& f : dds::kTwinCounterFields)
    m.counters.push_back({f.name, f.help, f.value(counters)});
  m.steps = counters.steps();
  m.episodes = counters.episodes();
  for (double bound_ms : kLatencyBounds_ms) {
    m.step_latency.upper_bounds_s.push_back(bound_ms / 1000);
    m.step_latency.cumulative.push_back(latency.count_below(bound_ms));
  }
  m.step_latency.count = latency.count();
  m.step_latency.sum_s = latency.sum_ms() / 1000;
  m.step_latency.p50_s = latency.quantile_ms(0.5) / 1000;
  m.step_latency.p99_s = latency.quantile_ms(0.99) / 1000;
  return m;
}

std::optional<api::Refusal> TwinApi::submit(const api::Command& c) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!twin_) return api::Refusal{"no run is live (between runs or stopping)"};
  if (c.kind == api::Command::Kind::kStop) stop_ = true;
  // A reset with a scenario queued starts the new run at once.
  if (c.kind == api::Command::Kind::kReset && pending_) {
    reset_seed_ = c.seed;
    twin_->stop();
    return std::nullopt;
  }
  const std::string refusal = twin_->command({twin_kind(c.kind), c.steps, c.seed});
  if (!refusal.empty()) return api::Refusal{refusal};
  return std::nullopt;
}

}  // namespace isac::twin
