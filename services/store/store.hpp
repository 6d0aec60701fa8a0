// The store: isac-twin's embedded SQLite database DIR/isac.sqlite (`--data DIR`, default
// runs/twin). Keeps runs, episodes with their results, training jobs with their curves,
// evaluation jobs with their results and the API's scenario changes. WAL journal, synchronous=FULL, foreign keys on, a
// busy timeout; the schema version is PRAGMA user_version: an older known version is migrated in one transaction at
// open, a newer or unknown one refused. Every mutating call is one committed transaction before it returns; every call
// is thread-safe (one connection behind a mutex). SQL appears only in services/store. docs/store.md describes the
// schema and the durability.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/store/records.hpp"

struct sqlite3;

namespace isac::store {

// The schema version this build writes (PRAGMA user_version).
inline constexpr int kSchemaVersion = 4;
// The file's PRAGMA application_id ("ISAC"): tells an isac-twin store from another database.
inline constexpr int kApplicationId = 0x49534143;
// The database file's name inside the data folder.
inline constexpr const char* kStoreFileName = "isac.sqlite";

// A failure of the store, naming the file and the operation ("runs/twin/isac.sqlite:
// add_episode: disk I/O error").
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Whether `e` is a write refused because the disk (or the database's size limit) is full
// (SQLite's SQLITE_FULL, "database or disk is full").
bool is_disk_full(const StoreError& e);

// A record asked for does not exist (an HTTP API answers 404).
class StoreNotFound : public StoreError {
 public:
  using StoreError::StoreError;
};

// A write that contradicts what is stored: a run id or an episode index already there, a job
// state change that is not allowed (an HTTP API answers 409).
class StoreConflict : public StoreError {
 public:
  using StoreError::StoreError;
};

// Which episodes list_episodes returns: those of one run or of all, newest run first and in
// episode order within a run, `limit` of them (0 = all) after skipping `offset`.
struct EpisodeQuery {
  // Only this run's episodes (all runs when unset).
  std::optional<uint64_t> run_id;
  // At most this many (0 = no limit), after skipping `offset`.
  int64_t limit = 0, offset = 0;
};

// One page of episodes and how many match the query in all.
struct EpisodePage {
  // The page.
  std::vector<Episode> episodes;
  // Episodes matching the query, over all pages.
  int64_t total = 0;
};

// The store of one data folder.
class Store {
 public:
  // Opens (creating when absent) DIR and DIR/isac.sqlite, migrating an older schema. Throws
  // StoreError naming the file when it is not an SQLite database, not an isac-twin store, or of
  // a newer or unknown schema version, or when the folder cannot be created.
  static std::unique_ptr<Store> open(const std::filesystem::path& dir);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // The database file.
  const std::filesystem::path& file() const { return file_; }

  // Starts run `id` (started_at now); throws StoreConflict when the id is stored already.
  Run begin_run(uint64_t id, uint64_t seed, const std::string& label, const nlohmann::json& config);
  // Ends run `id` (ended_at now); throws StoreNotFound for an unknown run.
  Run end_run(uint64_t id);
  // Closes every run without an end (its twin was killed): aborted, ended at its last episode's
  // finish (its start when it has none). Returns them as closed. Only a twin that holds the data
  // folder alone may call it (isac-twin: the folder's lock).
  std::vector<Run> close_abandoned_runs();
  // Run `id` with its episode count, if stored.
  std::optional<Run> get_run(uint64_t id);
  // Runs, newest first, `limit` of them (0 = all) after skipping `offset`.
  std::vector<Run> list_runs(int64_t limit = 0, int64_t offset = 0);

  // Stores a finished episode (finished_at now) and returns it as stored; throws StoreNotFound
  // for an unknown run, StoreConflict when the run has that episode index already.
  Episode add_episode(const Episode& episode);
  // One page of episodes and the total count (see EpisodeQuery).
  EpisodePage list_episodes(const EpisodeQuery& query);
  // The episodes of one run (or all) as CSV: a header line, then one line per episode in
  // list_episodes' order, every column of Episode; doubles in shortest round-trip form.
  std::string episodes_csv(std::optional<uint64_t> run_id = std::nullopt);

  // Creates a queued job (id assigned, created_at now).
  TrainingJob create_job(const NewJob& job);
  // Moves job `id` to update.state, setting the given fields (started_at when it starts
  // running, ended_at when it reaches a terminal state). Allowed: queued -> running, failed,
  // cancelled; running -> running (new pid or checkpoint), finished, failed, cancelled.
  // Throws StoreNotFound for an unknown job, StoreConflict for any other change.
  TrainingJob update_job_state(int64_t id, const JobUpdate& update);
  // Job `id`, if stored.
  std::optional<TrainingJob> get_job(int64_t id);
  // Every job, newest first.
  std::vector<TrainingJob> list_jobs();

  // Stores one epoch of job point.job_id's curve; throws StoreNotFound for an unknown job,
  // StoreConflict when that epoch is stored already.
  void add_curve_point(const TrainingCurvePoint& point);
  // Job `job_id`'s curve in epoch order.
  std::vector<TrainingCurvePoint> curve(int64_t job_id);

  // Creates a queued evaluation (id assigned, created_at now).
  Evaluation create_evaluation(const NewEvaluation& evaluation);
  // Moves evaluation `id` to update.state, setting the given fields, with the transitions of
  // update_job_state; throws StoreNotFound for an unknown one, StoreConflict for another change.
  Evaluation update_evaluation(int64_t id, const EvaluationUpdate& update);
  // Evaluation `id`, if stored.
  std::optional<Evaluation> get_evaluation(int64_t id);
  // Every evaluation, newest first.
  std::vector<Evaluation> list_evaluations();

  // Records the scenario config after a change (id assigned, at now).
  ScenarioChange record_scenario_change(const nlohmann::json& config, const std::string& source);
  // The newest change, if any.
  std::optional<ScenarioChange> latest_scenario();
  // Changes, newest first, `limit` of them (0 = all).
  std::vector<ScenarioChange> list_changes(int64_t limit = 0);

  // Records a policy activation (id assigned, at now).
  PolicyActivation record_policy_activation(const PolicyActivation& activation);
  // The newest activation, if any (what a restarted twin offers again).
  std::optional<PolicyActivation> latest_policy_activation();

 private:
  Store(std::filesystem::path file, sqlite3* db);

  std::filesystem::path file_;
  sqlite3* db_;
  std::mutex mutex_;
};

}  // namespace isac::store
