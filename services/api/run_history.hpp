// RunHistory: the runs of a twin and their finished episodes, what GET /api/v1/runs and
// GET /api/v1/episodes list. The twin records into it; the API reads it. MemoryRunHistory
// keeps them in memory (lost at exit); the SQLite store (services/store) implements the same
// interface to keep them across restarts.
#pragma once

#include <cstdint>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/jobs/job_control.hpp"

namespace isac::api {

// One finished episode and its results.
struct EpisodeRecord {
  uint64_t run_id = 0;
  // Episode index within the run, the run seed and the world seed it was reset with.
  uint64_t episode = 0;
  uint64_t seed = 0, world_seed = 0;
  uint64_t steps = 0;
  double coverage = 0, instant_coverage_mean = 0, discounted_reward = 0, total_reward = 0, efficiency = 0;
  // UAV-steps whose agent missed the deadline.
  uint64_t missed_actions = 0;
  // When it finished (UTC, RFC 3339).
  std::string finished_at;
};

// One run of the twin.
struct RunRecord {
  uint64_t run_id = 0;
  uint64_t seed = 0;
  // The run's label (policy) and its scenario at the start.
  std::string label;
  nlohmann::json config;
  // Start and end (UTC, RFC 3339; end empty while it runs).
  std::string started_at, ended_at;
  // Whether the end was set at a later start because its twin never ended it (killed).
  bool aborted = false;
  // Episodes finished.
  uint64_t episodes = 0;
};

// Which episodes a listing takes.
struct EpisodeQuery {
  // Only this run's; none = every run's.
  std::optional<uint64_t> run_id;
  // At most this many, after skipping `offset`, oldest first.
  uint64_t limit = 100;
  uint64_t offset = 0;
};

// A page of episodes and how many matched in all.
struct EpisodePage {
  std::vector<EpisodeRecord> episodes;
  uint64_t total = 0;
};

// A write the store cannot take now because its disk is full: the API answers 507. One type
// with the jobs' refusal (services/jobs/job_control.hpp), which the job runner throws too.
using StorageFull = jobs::StorageFull;

// How the history's store is doing (GET /readyz, the metrics).
struct StoreHealth {
  // Whether the last write failed because the disk is full, and its message.
  bool disk_full = false;
  std::string last_error;
  // Writes that failed since the start, and writes waiting to be retried (episodes, run
  // starts and ends, in order) and those given up because the wait queue was full.
  uint64_t failed_writes = 0, queued_writes = 0, dropped_writes = 0;
};

// The history of runs and episodes. Every method may be called from any thread.
class RunHistory {
 public:
  virtual ~RunHistory() = default;
  // The store's state (a history in memory is always well).
  virtual StoreHealth store_health() const { return {}; }
  // Records a run that starts.
  virtual void begin_run(const RunRecord& run) = 0;
  // Records a finished episode (its run's episode count goes up by one).
  virtual void add_episode(const EpisodeRecord& episode) = 0;
  // Marks run `run_id` ended at `ended_at`.
  virtual void end_run(uint64_t run_id, const std::string& ended_at) = 0;
  // Every run, oldest first.
  virtual std::vector<RunRecord> runs() const = 0;
  // The episodes `query` selects.
  virtual EpisodePage episodes(const EpisodeQuery& query) const = 0;
};

// RunHistory in memory.
class MemoryRunHistory : public RunHistory {
 public:
  void begin_run(const RunRecord& run) override;
  void add_episode(const EpisodeRecord& episode) override;
  void end_run(uint64_t run_id, const std::string& ended_at) override;
  std::vector<RunRecord> runs() const override;
  EpisodePage episodes(const EpisodeQuery& query) const override;

 private:
  mutable std::mutex mu_;
  std::vector<RunRecord> runs_;
  std::vector<EpisodeRecord> episodes_;
};

// The time now, UTC, RFC 3339 with milliseconds ("2026-12-14T23:40:00.123Z").
std::string utc_now_rfc3339();

// An episode as JSON (the field names of EpisodeRecord).
nlohmann::json to_json(const EpisodeRecord& episode);
// The store's state as the metrics JSON's `store` object.
nlohmann::json to_json(const StoreHealth& health);
// The store's state as Prometheus text: isac_store_disk_full, isac_store_failed_writes_total,
// isac_store_queued_writes, isac_store_dropped_writes_total.
std::string to_prometheus(const StoreHealth& health);
// A run as JSON.
nlohmann::json to_json(const RunRecord& run);
// Episodes as CSV: a header line, then one line per episode.
std::string episodes_csv(const std::vector<EpisodeRecord>& episodes);

}  // namespace isac::api
