// JobControl: the interface of the twin's training and evaluation jobs, which the HTTP API
// serves (routes /api/v1/training... and /api/v1/evaluations..., docs/api.md). Plain requests in
// (the routes have parsed and range-checked the body), JSON-able views out. Refusals are
// exceptions the routes map to problem+json: sim::ConfigError (400, naming the dotted field
// and what it may be), JobNotFound (404), JobConflict (409), JobQueueFull (429), StorageFull
// (507). JobRunner (job_runner.hpp: `isac train` / `isac eval` child processes) implements it;
// the API's tests implement fakes. The jobs know no HTTP: no httplib, no Torch, no DDS here.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace isac::jobs {

// Most epochs one training job may ask for (isac train --epochs' limit).
inline constexpr uint64_t kMaxTrainingEpochs = 1000000;
// Most episodes one evaluation may ask for (isac eval --episodes' limit).
inline constexpr uint64_t kMaxEvaluationEpisodes = 1000000;
// Largest seed a job takes (the command line's limit, 2^63 - 1).
inline constexpr uint64_t kMaxJobSeed = 9223372036854775807ULL;

// A write the store cannot take now because its disk is full (507); the twin's run history
// throws it too (api::StorageFull names this type).
class StorageFull : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A job or evaluation id that is not stored (404).
class JobNotFound : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A job or evaluation refused because the queue holds its limit of queued ones (429).
class JobQueueFull : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A change the job's state does not allow, e.g. cancelling a finished job (409).
class JobConflict : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// POST /api/v1/training: what to train.
struct TrainingRequest {
  // JSON merge patch of the twin's current scenario config document (validated by the runner).
  nlohmann::json config_overrides = nlohmann::json::object();
  // Epochs to train, in [1, kMaxTrainingEpochs], and the trainer's seed, in [0, kMaxJobSeed].
  uint64_t epochs = 1;
  uint64_t seed = 1;
};

// One point of a training curve: one finished epoch's means.
struct CurvePoint {
  // The 1-based epoch and its mean coverage, discounted reward and efficiency.
  int64_t epoch = 0;
  double coverage = 0, discounted_reward = 0, efficiency = 0;
};

// GET /api/v1/training/{id}: one training job.
struct TrainingView {
  // The job's id (its URL is training_url(id)).
  int64_t id = 0;
  // queued, running, finished, failed, cancelled.
  std::string state;
  // Epochs finished so far and asked for, and the trainer's seed.
  int64_t epoch = 0, epochs = 0;
  uint64_t seed = 0;
  // Seconds left while running: the mean epoch time so far x the epochs left (none before the
  // first epoch and once the job stopped).
  std::optional<double> eta_s;
  // The config overrides it was asked with.
  nlohmann::json config_overrides = nlohmann::json::object();
  // The curve so far, in epoch order.
  std::vector<CurvePoint> curve;
  // The checkpoint it wrote, once there is one; why it failed, when it did.
  std::optional<std::string> checkpoint, error;
  // ISO-8601 UTC times (the store's stamps).
  std::string created_at;
  std::optional<std::string> started_at, ended_at;
};

// POST /api/v1/evaluations: the options of `isac eval`.
struct EvaluationRequest {
  // random, greedy, lawnmower, lanes, cluster_hunter, or a checkpoint path inside models/ or the store's folder.
  std::string policy;
  // Episodes in [1, kMaxEvaluationEpisodes], and the seed, in [0, kMaxJobSeed].
  uint64_t episodes = 5;
  uint64_t seed = 1;
  // channel | none | perfect, and learned | max (a checkpoint's options only).
  std::string comm = "channel", power = "learned";
};

// GET /api/v1/evaluations/{id}: one evaluation.
struct EvaluationView {
  // The evaluation's id (its URL is evaluation_url(id)).
  int64_t id = 0;
  // queued, running, finished, failed.
  std::string state;
  // What it was asked.
  EvaluationRequest request;
  // What `isac eval --json` printed, once finished; why it failed, when it did.
  std::optional<nlohmann::json> result;
  std::optional<std::string> error;
  // ISO-8601 UTC times (the store's stamps).
  std::string created_at;
  std::optional<std::string> started_at, ended_at;
};

// What /metrics reports about jobs: training jobs by state, the running job's progress.
struct JobMetrics {
  // (state, jobs) for every state, in the order queued, running, finished, failed, cancelled.
  std::vector<std::pair<std::string, uint64_t>> training_by_state;
  // The running training job's finished epochs and its last epoch's mean coverage.
  std::optional<int64_t> running_epoch;
  std::optional<double> running_coverage;
};

// The API's paths of the training jobs and of the evaluations (their lists).
inline constexpr const char* kTrainingPath = "/api/v1/training";
inline constexpr const char* kEvaluationsPath = "/api/v1/evaluations";

// The URL paths of a job and an evaluation ("/api/v1/training/3").
std::string training_url(int64_t id);
std::string evaluation_url(int64_t id);

// JSON of the views as the API answers them (with "url"); `with_curve` false leaves the curve
// out (the list).
nlohmann::json to_json(const TrainingView& view, bool with_curve = true);
nlohmann::json to_json(const EvaluationView& view);

// The jobs as the API sees them. Every method is called from HTTP threads, concurrently.
class JobControl {
 public:
  virtual ~JobControl() = default;
  // Validates and stores a training job (queued; it runs when the jobs before it ended).
  // Throws sim::ConfigError naming the bad field ("config.train.learning_rate"), JobQueueFull
  // when the queue is full.
  virtual TrainingView create_training(const TrainingRequest& request) = 0;
  // Every training job, newest first.
  virtual std::vector<TrainingView> list_training() = 0;
  // Job `id`; throws JobNotFound.
  virtual TrainingView training(int64_t id) = 0;
  // Cancels job `id` (a running child gets SIGTERM, then SIGKILL after a grace period); the
  // state is cancelled when this returns. Throws JobNotFound, or JobConflict when it has ended.
  virtual TrainingView cancel_training(int64_t id) = 0;
  // Validates and stores an evaluation (queued); throws sim::ConfigError naming the field,
  // JobQueueFull when the queue is full.
  virtual EvaluationView create_evaluation(const EvaluationRequest& request) = 0;
  // Evaluation `id`; throws JobNotFound.
  virtual EvaluationView evaluation(int64_t id) = 0;
  // Training jobs by state and the running one's progress.
  virtual JobMetrics job_metrics() = 0;
};

}  // namespace isac::jobs
