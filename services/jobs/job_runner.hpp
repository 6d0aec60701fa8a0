// JobRunner: the twin's training and evaluation jobs (JobControl) as child processes.
// A training job is `isac train --config DATA/jobs/<id>/config.json --out DATA/jobs/<id>/run
// --epochs n --seed s`, the config being the twin's scenario with the job's overrides merged in
// (validated like a config file before the job is accepted); an evaluation is `isac eval ...
// --json --config DATA/evaluations/<id>/config.json`. Children run at a lower CPU priority,
// one training job and one evaluation at a time (the others stay queued, oldest first), their
// output in DATA/jobs/<id>/log.txt (DATA/evaluations/<id>/log.txt, stdout = result.json). A
// worker thread follows the run folder's log.jsonl as epochs finish and adds the curve points
// to the store; the job's epoch and ETA (mean epoch time so far x epochs left) come from them.
// Every state change is committed to the store (services/store) before it is reported. After
// a restart on the same data folder, start() resumes a job the store says was running (`isac
// train --resume`, from its last checkpoint), re-runs a running evaluation and starts queued
// ones. stop() (a clean twin exit) ends the children (SIGTERM, then SIGKILL) and leaves their
// jobs running in the store, so the next start resumes them. No Torch, no DDS.
#pragma once

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/jobs/job_control.hpp"
#include "services/store/store.hpp"

namespace isac::jobs {

// How a JobRunner runs its children.
struct JobRunnerOptions {
  // The data folder (the store's): jobs in DATA/jobs/<id>, evaluations in DATA/evaluations/<id>.
  std::filesystem::path data_dir = "runs/twin";
  // The `isac` program (default_isac_program()).
  std::string isac_program = "isac";
  // The twin's current scenario config document (training overrides merge into it).
  std::function<nlohmann::json()> scenario;
  // Folders a checkpoint policy of an evaluation must lie in (after symlinks are resolved);
  // the data folder is always one of them.
  std::vector<std::filesystem::path> checkpoint_folders = {"models"};
  // Most training jobs, and most evaluations, queued at once; more get 429 (JobQueueFull).
  int max_queued = 32;
  // Nice increment of the children (lower CPU priority than the twin's loop).
  int nice_increment = 10;
  // CPUs the children run on (empty: where the twin runs); the twin's --api-cpus.
  std::vector<int> cpus;
  // SIGTERM -> SIGKILL grace of a cancelled or stopped child.
  std::chrono::milliseconds kill_grace{5000};
  // How often the worker looks at the children and their logs.
  std::chrono::milliseconds poll_interval{100};
};

// The `isac` program isac-twin runs: $ISAC_BIN when set, else tools/isac/isac of the build tree
// the running executable is in (build/services/twin/isac-twin -> build/tools/isac/isac), else
// `isac` beside it, else `isac` on PATH.
std::string default_isac_program();

class JobRunner : public JobControl {
 public:
  // Uses `store` (outlives the runner); starts nothing before start().
  JobRunner(store::Store& store, JobRunnerOptions options);
  // stop().
  ~JobRunner() override;
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  // Recovers the jobs a killed or stopped twin left running (see above) and starts the worker.
  void start();
  // Stops the worker and the children (SIGTERM, SIGKILL after the grace), leaving their jobs
  // running in the store; idempotent.
  void stop();

  // Called (from the worker or an HTTP thread, never under the runner's lock) on every change
  // of a training job with its JSON as GET /api/v1/training/{id} answers it. Set before start().
  void set_progress_listener(std::function<void(const nlohmann::json&)> listener);

  TrainingView create_training(const TrainingRequest& request) override;
  std::vector<TrainingView> list_training() override;
  TrainingView training(int64_t id) override;
  TrainingView cancel_training(int64_t id) override;
  EvaluationView create_evaluation(const EvaluationRequest& request) override;
  EvaluationView evaluation(int64_t id) override;
  JobMetrics job_metrics() override;

  // A job's folder, its run folder (`isac train --out`) and its log; an evaluation's folder.
  std::filesystem::path job_dir(int64_t id) const;
  std::filesystem::path run_dir(int64_t id) const;
  std::filesystem::path job_log(int64_t id) const;
  std::filesystem::path evaluation_dir(int64_t id) const;

 private:
  // Makes the worker tick now (a job was created or cancelled), not at its next poll.
  void wake_worker();
  // The running training child.
  struct RunningJob {
    // The job, its child and the epochs it was asked for.
    int64_t id = 0;
    pid_t pid = 0;
    int64_t epochs = 0;
    // Last epoch stored in the curve and its mean coverage.
    int64_t last_epoch = 0;
    std::optional<double> last_coverage;
    // Whether the store has the job's checkpoint path.
    bool checkpoint_recorded = false;
    // The child's exit status once reaped (kept until the store has the job's end: a store
    // that cannot take it now, a full disk, gets it at a later tick).
    std::optional<int> exit_code;
  };
  // The running evaluation child.
  struct RunningEvaluation {
    // The evaluation and its child.
    int64_t id = 0;
    pid_t pid = 0;
  };
  // A cancelled child being ended: SIGTERM sent at `since`, SIGKILL after the grace.
  struct EndingChild {
    // The child and when it got SIGTERM.
    pid_t pid = 0;
    std::chrono::steady_clock::time_point since;
  };

  // The worker thread's loop: a tick every poll interval until stop().
  void worker();
  // One look at the children; returns the training jobs that changed (under mu_).
  std::vector<int64_t> tick_locked();
  // Follows the running child (progress, exit) and stores what it did.
  void follow_training_locked(std::vector<int64_t>& changed);
  void follow_evaluation_locked();
  // Starts the next job: one to resume first, else the oldest queued.
  void start_next_training_locked(std::vector<int64_t>& changed);
  void start_next_evaluation_locked();
  // Adds the curve points of log.jsonl beyond the last stored one; true when it added any.
  bool read_progress_locked(RunningJob& job);
  // Calls the progress listener (not under mu_) once with each job's JSON, after one event per
  // epoch in `epochs` (job, epoch) that the job's JSON does not carry itself.
  void notify(const std::vector<int64_t>& ids, const std::vector<std::pair<int64_t, int64_t>>& epochs);
  // A stored job or evaluation as the API sees it.
  TrainingView view(const store::TrainingJob& job);
  EvaluationView view(const store::Evaluation& evaluation) const;

  store::Store& store_;
  const JobRunnerOptions options_;
  // Set by set_progress_listener.
  std::function<void(const nlohmann::json&)> listener_;
  // Guards everything below; the worker waits on wake_.
  std::mutex mu_;
  std::condition_variable wake_;
  bool started_ = false, stopping_ = false;
  // Set by wake_worker(): the worker ticks now instead of at the end of its poll interval.
  bool wake_requested_ = false;
  std::thread thread_;
  // The running children, and the cancelled ones being ended.
  std::optional<RunningJob> training_;
  std::optional<RunningEvaluation> evaluation_;
  std::vector<EndingChild> ending_;
  // Jobs and evaluations found running at start(): resumed / re-run first.
  std::set<int64_t> resume_jobs_, rerun_evaluations_;
  // Epochs (job, epoch) stored since the worker last notified.
  std::vector<std::pair<int64_t, int64_t>> new_epochs_;
  // The worker's last error, said once.
  std::string last_error_;
};

}  // namespace isac::jobs
