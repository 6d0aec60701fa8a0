#include "services/twin/twin_api.hpp"

#include <cmath>
#include <limits>
#include <vector>

#include "services/api/metrics_format.hpp"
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

// The metrics of consecutive steps of one episode, by column (a `steps` event).
struct StepRows {
  uint64_t run_id = 0;
  uint32_t episode = 0;
  std::vector<uint32_t> step;
  // Efficiency is NaN (null) for a step without transmissions, as the page draws it.
  std::vector<double> coverage, instant_coverage, efficiency, reward;

  // The `steps` event's JSON: {"run_id", "episode", "step": [...], "coverage": [...], ...}.
  std::string json_text() const {
    nlohmann::json j = {{"run_id", run_id}, {"episode", episode}, {"step", step}};
    const auto column = [](const std::vector<double>& v) {
      nlohmann::json out = nlohmann::json::array();
      for (double x : v) out.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
      return out;
    };
    j["coverage"] = column(coverage);
    j["instant_coverage"] = column(instant_coverage);
    j["efficiency"] = column(efficiency);
    j["reward"] = column(reward);
    return j.dump();
  }
};

}  // namespace

struct TwinApi::LoopMetrics {
  isac::msg::TwinCounters counters;
  std::optional<api::StepMetrics> last_step;
  std::shared_ptr<const api::EpisodeRecord> last_episode;
  // Step latencies of the published states (those with step_latency_ms >= 0: every UAV
  // answered in time), the same values the twin's own histogram takes.
  DurationHistogram latency;
  // The steps not yet sent in a `steps` event, of one run's episode, and when the last went.
  StepRows rows;
  std::chrono::steady_clock::time_point rows_sent_at = std::chrono::steady_clock::now();
};

struct TwinApi::Published {
  explicit Published(const LoopMetrics& loop)
      : counters(loop.counters),
        last_step(loop.last_step),
        last_episode(loop.last_episode),
        latency(loop.latency),
        text([this] { return api::twin_metrics_prometheus(metrics()); },
             [this] { return api::twin_metrics_object(metrics()).dump(); }) {}

  // The metrics as the API reports them (made on a reader's thread).
  api::TwinMetrics metrics() const {
    api::TwinMetrics m;
    if (last_episode) m.last_episode = *last_episode;
    m.last_step = last_step;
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

  const isac::msg::TwinCounters counters;
  const std::optional<api::StepMetrics> last_step;
  const std::shared_ptr<const api::EpisodeRecord> last_episode;
  const DurationHistogram latency;
  // Their text, made by the first reader that needs it.
  const api::TwinMetricsText text;
};

TwinApi::TwinApi(api::RunHistory& history, std::string label)
    : history_(history), label_(std::move(label)), loop_(std::make_unique<LoopMetrics>()) {
  published_.store(std::make_shared<const Published>(*loop_));
}

TwinApi::~TwinApi() = default;

void TwinApi::publish_metrics(const LoopMetrics& loop) { published_.store(std::make_shared<const Published>(loop)); }

void TwinApi::attach(Twin* twin, const nlohmann::json& config, uint64_t seed) {
  std::lock_guard<std::mutex> lock(mu_);
  twin_ = twin;
  config_ = config;
  num_uavs_ = config.at("uav").value("count", 0);
  if (twin) {
    // A new twin counts from zero; the last finished episode stays the last one.
    std::lock_guard<std::mutex> loop_lock(loop_mu_);
    auto fresh = std::make_unique<LoopMetrics>();
    fresh->last_episode = loop_->last_episode;
    loop_ = std::move(fresh);
    publish_metrics(*loop_);
  }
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
  {
    std::lock_guard<std::mutex> loop_lock(loop_mu_);
    loop_->last_episode = std::make_shared<const api::EpisodeRecord>(r);
    publish_metrics(*loop_);
  }
}

void TwinApi::set_events(api::EventHub* events) { events_ = events; }

void TwinApi::publish_state(const std::shared_ptr<const isac::msg::ScenarioState>& state) {
  if (!state) return;
  if (events_) events_->publish_lazy(api::EventHub::kStateType, [state] { return state_json_text(*state); });
  std::lock_guard<std::mutex> loop_lock(loop_mu_);
  LoopMetrics& loop = *loop_;
  const auto& sm = state->metrics();
  loop.counters = state->counters();
  loop.last_step.reset();
  if (state->step() > 0) {
    const double efficiency =
        sm.transmitted() > 0 ? static_cast<double>(sm.decoded()) / static_cast<double>(sm.transmitted()) : 1.0;
    loop.last_step = api::StepMetrics{sm.episode_coverage(), sm.instant_coverage(), sm.reward(), efficiency};
  }
  if (sm.step_latency_ms() >= 0) loop.latency.add(sm.step_latency_ms());
  publish_metrics(loop);
  if (events_) add_step_row(loop, *state);
}

void TwinApi::add_step_row(LoopMetrics& loop, const isac::msg::ScenarioState& state) {
  StepRows& rows = loop.rows;
  if (!rows.step.empty() && (rows.run_id != state.run_id() || rows.episode != state.episode())) flush_step_rows(loop);
  rows.run_id = state.run_id();
  rows.episode = state.episode();
  const auto& sm = state.metrics();
  rows.step.push_back(state.step());
  rows.coverage.push_back(sm.episode_coverage());
  rows.instant_coverage.push_back(sm.instant_coverage());
  rows.efficiency.push_back(sm.transmitted() > 0
                                ? static_cast<double>(sm.decoded()) / static_cast<double>(sm.transmitted())
                                : std::numeric_limits<double>::quiet_NaN());
  rows.reward.push_back(sm.reward());
  if (state.done() || rows_each_step_ || std::chrono::steady_clock::now() - loop.rows_sent_at >= kStepsEventInterval) {
    flush_step_rows(loop);
  }
}

void TwinApi::flush_step_rows(LoopMetrics& loop) {
  loop.rows_sent_at = std::chrono::steady_clock::now();
  if (loop.rows.step.empty()) return;
  auto rows = std::make_shared<const StepRows>(std::move(loop.rows));
  loop.rows = StepRows{};
  // Serialized by the first stream client that sends it, not by the loop.
  const uint64_t id = events_->publish_lazy("steps", [rows] { return rows->json_text(); });
  // A client that joins during this episode gets its steps from the first.
  if (rows->step.front() == 0) events_->set_replay_from(id);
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

void TwinApi::note_run_failure(std::string message) {
  std::lock_guard<std::mutex> lock(mu_);
  last_run_error_ = std::move(message);
}

api::TwinStatus TwinApi::status() const {
  std::lock_guard<std::mutex> lock(mu_);
  api::TwinStatus st;
  st.num_uavs = static_cast<int>(num_uavs_);
  st.policy = label_;
  st.last_run_error = last_run_error_;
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

api::TwinMetrics TwinApi::metrics() const { return published_.load()->metrics(); }

std::shared_ptr<const api::TwinMetricsText> TwinApi::metrics_text() const {
  std::shared_ptr<const Published> published = published_.load();
  // Shares the Published's ownership: its text lives as long as a reader holds it.
  return std::shared_ptr<const api::TwinMetricsText>(published, &published->text);
}

std::optional<api::Refusal> TwinApi::submit(const api::Command& c) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!twin_) return api::Refusal{"no run is live (between runs or stopping)"};
  if (c.kind == api::Command::Kind::kStop) stop_ = true;
  // A reset with a scenario queued starts the new run at once (Lockstep::command), with its seed.
  if (c.kind == api::Command::Kind::kReset && pending_) reset_seed_ = c.seed;
  const std::string refusal = twin_->command({twin_kind(c.kind), c.steps, c.seed});
  if (!refusal.empty()) return api::Refusal{refusal};
  if (c.kind == api::Command::Kind::kPause || c.kind == api::Command::Kind::kStep) {
    rows_each_step_ = true;
    // The steps of the last interval before the pause go out now: the only time an HTTP
    // thread takes the loop's lock (a few rows, once per pause).
    std::lock_guard<std::mutex> loop_lock(loop_mu_);
    if (events_) flush_step_rows(*loop_);
  } else if (c.kind == api::Command::Kind::kStart || c.kind == api::Command::Kind::kResume) {
    rows_each_step_ = false;
  }
  return std::nullopt;
}

}  // namespace isac::twin
