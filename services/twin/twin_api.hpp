// TwinApi: the live twin behind the HTTP API (services/api's TwinControl). It reads what the
// twin's loop publishes (Twin::snapshot, counters, timings), hands commands to the loop
// (Twin::command) and records every finished episode in a RunHistory. A scenario PUT is
// validated by the API and kept here; isac-twin starts a new run with it at the next episode
// boundary (or at once on a reset), so agents pick it up as they pick up any new run.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "services/api/event_hub.hpp"
#include "services/api/run_history.hpp"
#include "services/api/twin_control.hpp"
#include "services/twin/twin.hpp"

namespace isac::twin {

class TwinApi : public api::TwinControl {
 public:
  // The longest a step's metrics wait for their `steps` event (the stream's default interval).
  static constexpr std::chrono::milliseconds kStepsEventInterval{20};

  // `history` outlives this object; `label` names the runs' policy.
  TwinApi(api::RunHistory& history, std::string label);
  ~TwinApi() override;

  // Makes `twin` (playing `config`) the live one and records its run (seed `seed`); a null
  // twin = none (between runs, or after the last).
  void attach(Twin* twin, const nlohmann::json& config, uint64_t seed);
  // Marks the live run ended in the history and detaches it.
  void detach();
  // Makes `events` (or none) receive the live events: a state per published state, an
  // episode per recorded one. Set before any twin is attached; `events` outlives this object.
  void set_events(api::EventHub* events);
  // The options' on_episode for a twin attached here: records the episode (and publishes it).
  void record(const FinishedEpisode& episode);
  // The options' on_state for a twin attached here: hands the state to the events, whose
  // JSON is made by the first stream reader that needs it (the loop does not serialize), and
  // publishes the metrics of that step (a copy of the counters and the latency histogram;
  // their text too is made by the first reader that needs it, once per step). Each step's
  // metrics also go to the events as `steps` events (every step of the episode, in batches
  // of at most kStepsEventInterval, and at the episode's end), since the stream thins states.
  void publish_state(const std::shared_ptr<const isac::msg::ScenarioState>& state);
  // Takes the scenario queued by a PUT, if any.
  std::optional<nlohmann::json> take_pending_scenario();
  // The seed of a reset that ended the run for a queued scenario, if any (taken once).
  std::optional<uint64_t> take_reset_seed();
  // True once a stop command or signal came (the program ends instead of starting a new run).
  bool stop_requested() const;
  // Notes a stop from outside (a signal).
  void note_stop();
  // Notes why a run could not start (status's last_run_error, until the next such failure).
  void note_run_failure(std::string message);
  // Offers `checkpoint` to the live run's agents from its next episode (Twin::offer_policy)
  // and keeps it for later runs; the run and that episode, or none when no run is live.
  std::optional<std::pair<uint64_t, uint32_t>> offer_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint);
  // The checkpoint offered last (null: none), which a new run offers from its first episode.
  std::shared_ptr<const PolicyCheckpoint> active_policy() const;
  // Makes `checkpoint` the active one without offering it now (a restarted twin's stored
  // activation: the next run offers it from its first episode).
  void restore_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint);
  // Called with every scenario a PUT has validated, before the PUT is accepted (a store keeps
  // it); a throw refuses nothing but fails the PUT, so no 2xx names an unrecorded change.
  void set_scenario_recorder(std::function<void(const nlohmann::json&)> recorder);

  api::TwinStatus status() const override;
  nlohmann::json scenario() const override;
  std::optional<nlohmann::json> pending_scenario() const override;
  std::optional<api::Refusal> put_scenario(const nlohmann::json& document) override;
  nlohmann::json state_json() const override;
  api::TwinMetrics metrics() const override;
  std::shared_ptr<const api::TwinMetricsText> metrics_text() const override;
  std::optional<api::Refusal> submit(const api::Command& command) override;

 private:
  // The metrics of one published step (immutable once published).
  struct Published;
  // What the loop's thread keeps between steps to make the next Published.
  struct LoopMetrics;
  // Makes and publishes the metrics of `loop` (loop_mu_ held).
  void publish_metrics(const LoopMetrics& loop);
  // Adds the step of `state` to the pending `steps` rows, publishing them when due (loop_mu_ held).
  void add_step_row(LoopMetrics& loop, const isac::msg::ScenarioState& state);
  // Publishes the pending `steps` rows as one event (loop_mu_ held).
  void flush_step_rows(LoopMetrics& loop);

  api::RunHistory& history_;
  const std::string label_;
  mutable std::mutex mu_;
  Twin* twin_ = nullptr;
  nlohmann::json config_;
  std::optional<nlohmann::json> pending_;
  uint64_t num_uavs_ = 0;
  std::optional<uint64_t> reset_seed_;
  bool stop_ = false;
  // Why the last run could not start ("" none).
  std::string last_run_error_;
  std::function<void(const nlohmann::json&)> scenario_recorder_;
  std::shared_ptr<const PolicyCheckpoint> policy_;
  // Where live events go (none: nowhere); set before the loop runs, read without the lock.
  api::EventHub* events_ = nullptr;
  // Taken by the loop's thread (and attach) only, never by an HTTP thread: a reader can
  // never make a step wait.
  std::mutex loop_mu_;
  std::unique_ptr<LoopMetrics> loop_;
  // The newest step's metrics, for every reader.
  std::atomic<std::shared_ptr<const Published>> published_;
  // Set by a pause or step command, cleared by start and resume: each step's `steps` row then
  // goes out at once (a paused twin may take no other step to carry it).
  std::atomic<bool> rows_each_step_{false};
};

}  // namespace isac::twin
