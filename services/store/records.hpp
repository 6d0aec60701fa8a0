// Store records: the plain structs that services/store keeps (runs, episodes, training jobs,
// training curve points, evaluations, scenario changes) and their JSON form. uint64 ids and seeds are
// written to JSON as decimal strings (exact in every JSON reader, JavaScript included) and read
// back from a string or a number. Times are ISO-8601 UTC text with milliseconds, set by the
// store at the write ("2026-12-14T23:17:23.123Z").
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "services/sim/episode_stats.hpp"

namespace isac::store {

// One run of one isac-twin process.
struct Run {
  // The twin's random run id (any uint64, also above 2^63).
  uint64_t id = 0;
  // The run's seed.
  uint64_t seed = 0;
  // A free label ("paper_tuned", "manual test").
  std::string label;
  // The validated config the run started with.
  nlohmann::json config = nlohmann::json::object();
  // When begin_run / end_run were called (ended_at empty while the run goes on).
  std::string started_at;
  std::optional<std::string> ended_at;
  // Episodes stored for the run (filled by list_runs / get_run; ignored by begin_run).
  int64_t episodes = 0;
  // Whether its end was set by close_abandoned_runs (the twin never ended it: killed).
  bool aborted = false;
};

// One finished episode of a run, with its results.
struct Episode {
  // The run and the episode's index in it (0-based, unique per run).
  uint64_t run_id = 0;
  int64_t episode = 0;
  // The seed the episode was played with: the run seed (a reset may change it mid-run); its world
  // seed is sim::episode_world_seed(seed, episode).
  uint64_t seed = 0;
  // The world model's results (every field of sim::EpisodeResult is stored).
  sim::EpisodeResult result;
  // Agent actions that missed their deadline during the episode (twin only).
  int64_t missed_actions = 0;
  // When add_episode stored it (set by the store).
  std::string finished_at;
};

// The life of a training job.
enum class JobState { kQueued, kRunning, kFinished, kFailed, kCancelled };

// The job state's name ("queued", "running", "finished", "failed", "cancelled").
std::string job_state_name(JobState state);
// The state named `name`; throws std::invalid_argument "job state = X: expected ..." otherwise.
JobState job_state_from_name(const std::string& name);
// Finished, failed and cancelled jobs change no more.
bool job_state_is_terminal(JobState state);

// What a training job is asked to do (create_job's argument).
struct NewJob {
  // Overrides of the config's train section (a JSON object).
  nlohmann::json config_overrides = nlohmann::json::object();
  // Epochs to train and the trainer's seed.
  int64_t epochs = 0;
  uint64_t seed = 0;
  // The job's run folder (`isac train --out`).
  std::string out_dir;
};

// One training job (an `isac train` child process of the twin).
struct TrainingJob {
  // Assigned by create_job, increasing from 1.
  int64_t id = 0;
  // Where the job is.
  JobState state = JobState::kQueued;
  // What it was asked to do.
  nlohmann::json config_overrides = nlohmann::json::object();
  int64_t epochs = 0;
  uint64_t seed = 0;
  std::string out_dir;
  // The child's pid once known.
  std::optional<int64_t> pid;
  // When it was created, started running and reached a terminal state.
  std::string created_at;
  std::optional<std::string> started_at, ended_at;
  // Why it failed, and the checkpoint it wrote.
  std::optional<std::string> error;
  std::optional<std::string> checkpoint;
};

// A state change of a job (update_job_state's argument); unset fields keep their value.
struct JobUpdate {
  // The new state.
  JobState state = JobState::kRunning;
  // The child's pid, the failure, the checkpoint written.
  std::optional<int64_t> pid;
  std::optional<std::string> error;
  std::optional<std::string> checkpoint;
};

// One point of a job's training curve: one finished epoch.
struct TrainingCurvePoint {
  // The job and the 1-based epoch.
  int64_t job_id = 0;
  int64_t epoch = 0;
  // The epoch's mean coverage, discounted reward and efficiency (the curve's plotted values).
  double coverage = 0, discounted_reward = 0, efficiency = 0;
  // Everything the epoch's stats give (train::epoch_stats_json), kept whole.
  nlohmann::json stats = nlohmann::json::object();
};

// What an evaluation job is asked to do (create_evaluation's argument).
struct NewEvaluation {
  // The request as the API took it: policy, episodes, seed, comm, power (a JSON object).
  nlohmann::json request = nlohmann::json::object();
  // The scenario config it evaluates on (the twin's when it was asked).
  nlohmann::json config = nlohmann::json::object();
};

// One evaluation job (an `isac eval --json` child process of the twin). Its states are a
// training job's (JobState) and move the same way.
struct Evaluation {
  // Assigned by create_evaluation, increasing from 1.
  int64_t id = 0;
  JobState state = JobState::kQueued;
  // What it was asked and the scenario it runs on.
  nlohmann::json request = nlohmann::json::object();
  nlohmann::json config = nlohmann::json::object();
  // The child's pid once known.
  std::optional<int64_t> pid;
  // When it was created, started running and reached a terminal state.
  std::string created_at;
  std::optional<std::string> started_at, ended_at;
  // Why it failed, and what `isac eval --json` printed when it finished (a JSON object).
  std::optional<std::string> error;
  std::optional<nlohmann::json> result;
};

// A state change of an evaluation (update_evaluation's argument); unset fields keep their value.
struct EvaluationUpdate {
  // The new state.
  JobState state = JobState::kRunning;
  // The child's pid, the failure, the result.
  std::optional<int64_t> pid;
  std::optional<std::string> error;
  std::optional<nlohmann::json> result;
};

// One change of the scenario made through the API.
struct ScenarioChange {
  // Assigned by the store, increasing from 1.
  int64_t id = 0;
  // When it was recorded.
  std::string at;
  // The scenario config after the change.
  nlohmann::json config = nlohmann::json::object();
  // Who made it ("api", "startup", a client's name).
  std::string source;
};

// One checkpoint activated for the live swarm through the API (POST /api/v1/policy).
struct PolicyActivation {
  // Assigned by the store, increasing from 1.
  int64_t id = 0;
  // When it was recorded.
  std::string at;
  // The checkpoint's id ("models/paper.pt", "jobs/3"), its file and SHA-256.
  std::string checkpoint, path, sha256;
  // The run and the first episode it was offered for.
  uint64_t run_id = 0;
  int64_t from_episode = 0;
};

// JSON form of the records (ids and seeds of uint64 as decimal strings; unset optionals null).
void to_json(nlohmann::json& j, const Run& r);
void from_json(const nlohmann::json& j, Run& r);
void to_json(nlohmann::json& j, const Episode& e);
void from_json(const nlohmann::json& j, Episode& e);
void to_json(nlohmann::json& j, const TrainingJob& t);
void from_json(const nlohmann::json& j, TrainingJob& t);
void to_json(nlohmann::json& j, const TrainingCurvePoint& p);
void from_json(const nlohmann::json& j, TrainingCurvePoint& p);
void to_json(nlohmann::json& j, const Evaluation& e);
void from_json(const nlohmann::json& j, Evaluation& e);
void to_json(nlohmann::json& j, const ScenarioChange& c);
void from_json(const nlohmann::json& j, ScenarioChange& c);

// A uint64 as decimal text, and back: throws std::invalid_argument "NAME = TEXT: expected a
// decimal integer in [0, 2^64)" for anything else.
std::string u64_text(uint64_t value);
uint64_t u64_from_text(const std::string& text, const std::string& name);

}  // namespace isac::store
