#include "services/jobs/job_runner.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "agents/scripted/scripted.hpp"
#include "services/jobs/checkpoint_reference.hpp"
#include "services/jobs/child_process.hpp"
#include "services/jobs/job_files.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::jobs {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A validator message about the merged config named as the request's field: "config: train.x
// = 1: ..." -> "config.train.x = 1: ...".
std::string config_field_message(const std::string& message) {
  std::string rest = message.rfind("config: ", 0) == 0 ? message.substr(8) : message;
  const size_t end = rest.find_first_of(" :");
  const std::string head = rest.substr(0, end);
  const bool key = !head.empty() && head.find_first_not_of(
                                        "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                                        "_.[]") == std::string::npos;
  return key ? "config." + rest : "config: " + rest;
}

// Runs `write` on the store; a full disk becomes StorageFull (the API answers 507).
template <class Write>
auto store_write(Write&& write) {
  try {
    return write();
  } catch (const store::StoreError& e) {
    if (store::is_disk_full(e)) throw StorageFull(e.what());
    throw;
  }
}

// Why a job was refused with `queued` of its kind waiting.
std::string queue_full_message(const std::string& kind, int64_t queued) {
  return std::to_string(queued) + " " + kind +
         " are queued, the limit (isac-twin --max-queued-jobs): wait for one to " + "start or cancel one";
}

// A double of a log line's field (0 when missing or not a number).
double number_or_zero(const json& line, const char* key) {
  const auto it = line.find(key);
  return it != line.end() && it->is_number() ? it->get<double>() : 0.0;
}

}  // namespace

std::string default_isac_program() {
  if (const char* env = std::getenv("ISAC_BIN"); env != nullptr && *env != '\0') return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path dir = exe.parent_path();
    for (const fs::path& candidate : {dir / ".." / ".." / "tools" / "isac" / "isac", dir / "isac"}) {
      if (fs::is_regular_file(candidate, ec)) return fs::weakly_canonical(candidate, ec).string();
    }
  }
  return "isac";
}

JobRunner::JobRunner(store::Store& store, JobRunnerOptions options) : store_(store), options_(std::move(options)) {}

JobRunner::~JobRunner() { stop(); }

fs::path JobRunner::job_dir(int64_t id) const { return options_.data_dir / "jobs" / std::to_string(id); }
fs::path JobRunner::run_dir(int64_t id) const { return job_dir(id) / "run"; }
fs::path JobRunner::job_log(int64_t id) const { return job_dir(id) / "log.txt"; }
fs::path JobRunner::evaluation_dir(int64_t id) const { return options_.data_dir / "evaluations" / std::to_string(id); }

void JobRunner::set_progress_listener(std::function<void(const json&)> listener) {
  std::lock_guard lock(mu_);
  listener_ = std::move(listener);
}

void JobRunner::start() {
  {
    std::lock_guard lock(mu_);
    if (started_) return;
    started_ = true;
    for (const store::TrainingJob& job : store_.list_jobs()) {
      if (job.state != store::JobState::kRunning) continue;
      if (job.pid && process_runs_with(*job.pid, run_dir(job.id).string())) end_orphan(*job.pid, options_.kill_grace);
      resume_jobs_.insert(job.id);
    }
    for (const store::Evaluation& e : store_.list_evaluations()) {
      if (e.state != store::JobState::kRunning) continue;
      if (e.pid && process_runs_with(*e.pid, evaluation_dir(e.id).string())) end_orphan(*e.pid, options_.kill_grace);
      rerun_evaluations_.insert(e.id);
    }
  }
  thread_ = std::thread([this] { worker(); });
}

void JobRunner::stop() {
  {
    std::lock_guard lock(mu_);
    if (stopping_) return;
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mu_);
  if (training_) stop_child(training_->pid, options_.kill_grace);
  if (evaluation_) stop_child(evaluation_->pid, options_.kill_grace);
  training_.reset();
  evaluation_.reset();
  for (const EndingChild& child : ending_) stop_child(child.pid, options_.kill_grace);
  ending_.clear();
}

void JobRunner::worker() {
  std::unique_lock lock(mu_);
  while (!stopping_) {
    std::vector<int64_t> changed;
    std::vector<std::pair<int64_t, int64_t>> epochs;
    try {
      changed = tick_locked();
      epochs = std::exchange(new_epochs_, {});
    } catch (const std::exception& e) {
      // A store or file error: said once (not every tick); the next tick tries again.
      if (e.what() != last_error_) std::cerr << "isac-twin: jobs: " << e.what() << std::endl;
      last_error_ = e.what();
    }
    if (!changed.empty()) {
      lock.unlock();
      notify(changed, epochs);
      lock.lock();
    }
    wake_.wait_for(lock, options_.poll_interval, [this] { return stopping_ || wake_requested_; });
    wake_requested_ = false;
  }
}

void JobRunner::wake_worker() {
  {
    std::lock_guard lock(mu_);
    wake_requested_ = true;
  }
  wake_.notify_all();
}

std::vector<int64_t> JobRunner::tick_locked() {
  std::vector<int64_t> changed;
  // Cancelled children: SIGKILL after the grace, reaped when they exit.
  const auto now = std::chrono::steady_clock::now();
  std::erase_if(ending_, [&](const EndingChild& child) {
    if (poll_child(child.pid)) return true;
    if (now - child.since > options_.kill_grace) signal_child(child.pid, SIGKILL);
    return false;
  });
  follow_training_locked(changed);
  if (!training_) start_next_training_locked(changed);
  follow_evaluation_locked();
  if (!evaluation_) start_next_evaluation_locked();
  return changed;
}

bool JobRunner::read_progress_locked(RunningJob& job) {
  const std::string text = read_text(run_dir(job.id) / "log.jsonl");
  bool added = false;
  size_t start = 0;
  for (size_t end = text.find('\n'); end != std::string::npos; start = end + 1, end = text.find('\n', start)) {
    json line;
    try {
      line = sim::parse_json_text(text.substr(start, end - start), "log.jsonl");
    } catch (const std::exception&) {
      continue;
    }
    if (!line.is_object() || !line.contains("epoch") || !line.at("epoch").is_number_integer()) continue;
    const int64_t epoch = line.at("epoch").get<int64_t>();
    if (epoch <= job.last_epoch) continue;  // stored already (a resumed run logs its replayed epochs again)
    store::TrainingCurvePoint point{job.id,
                                    epoch,
                                    number_or_zero(line, "coverage"),
                                    number_or_zero(line, "discounted_reward"),
                                    number_or_zero(line, "efficiency"),
                                    line};
    try {
      store_.add_curve_point(point);
    } catch (const store::StoreConflict&) {
      // Stored by an earlier life of the job.
    }
    job.last_epoch = epoch;
    job.last_coverage = point.coverage;
    new_epochs_.emplace_back(job.id, epoch);
    added = true;
  }
  const fs::path checkpoint = run_dir(job.id) / "checkpoint.pt";
  std::error_code ec;
  if (!job.checkpoint_recorded && job.last_epoch > 0 && fs::is_regular_file(checkpoint, ec)) {
    store_.update_job_state(job.id, {store::JobState::kRunning, std::nullopt, std::nullopt, checkpoint.string()});
    job.checkpoint_recorded = true;
    added = true;
  }
  return added;
}

void JobRunner::follow_training_locked(std::vector<int64_t>& changed) {
  if (!training_) return;
  RunningJob& job = *training_;
  if (!job.exit_code) job.exit_code = poll_child(job.pid);
  const std::optional<int> code = job.exit_code;
  if (read_progress_locked(job)) changed.push_back(job.id);
  if (!code) return;
  const int64_t id = job.id;
  if (*code == 0) {
    const fs::path checkpoint = run_dir(id) / "checkpoint.pt";
    std::error_code ec;
    store_.update_job_state(id,
                            {store::JobState::kFinished, std::nullopt, std::nullopt,
                             fs::is_regular_file(checkpoint, ec) ? std::optional(checkpoint.string()) : std::nullopt});
  } else {
    const std::string tail = log_tail(job_log(id));
    store_.update_job_state(
        id, {store::JobState::kFailed, std::nullopt,
             "isac train exited with status " + std::to_string(*code) + (tail.empty() ? std::string() : ":\n" + tail),
             std::nullopt});
  }
  // Only once the store has the end (a throw above leaves the job here for the next tick).
  training_.reset();
  changed.push_back(id);
}

void JobRunner::start_next_training_locked(std::vector<int64_t>& changed) {
  std::optional<store::TrainingJob> next;
  while (!resume_jobs_.empty() && !next) {
    const int64_t id = *resume_jobs_.begin();
    resume_jobs_.erase(resume_jobs_.begin());
    next = store_.get_job(id);
    if (next && next->state != store::JobState::kRunning) next.reset();
  }
  if (!next) {
    for (const store::TrainingJob& job : store_.list_jobs()) {  // newest first: the last queued is the oldest
      if (job.state == store::JobState::kQueued) next = job;
    }
  }
  if (!next) return;
  const int64_t id = next->id;
  const fs::path config = job_dir(id) / "config.json", checkpoint = run_dir(id) / "checkpoint.pt";
  std::error_code ec;
  const bool resume = fs::is_regular_file(checkpoint, ec);
  ChildSpec spec;
  spec.program = options_.isac_program;
  spec.stdout_path = spec.stderr_path = job_log(id).string();
  spec.nice_increment = options_.nice_increment;
  spec.cpus = options_.cpus;
  if (resume) {
    spec.args = {"train", "--resume", run_dir(id).string(), "--epochs", std::to_string(next->epochs)};
  } else {
    spec.args = {"train",
                 "--config",
                 config.string(),
                 "--out",
                 run_dir(id).string(),
                 "--epochs",
                 std::to_string(next->epochs),
                 "--seed",
                 std::to_string(next->seed)};
  }
  if (!resume && !fs::is_regular_file(config, ec)) {
    store_.update_job_state(id, {store::JobState::kFailed, std::nullopt,
                                 config.string() + ": missing (the twin stopped before writing it)", std::nullopt});
    changed.push_back(id);
    return;
  }
  append_line(job_log(id), std::string("isac-twin: ") + (resume ? "resuming" : "starting") + " job " +
                               std::to_string(id) + ": " + command_line(spec));
  pid_t pid = 0;
  try {
    pid = start_child(spec);
  } catch (const std::runtime_error& e) {
    store_.update_job_state(id, {store::JobState::kFailed, std::nullopt, e.what(), std::nullopt});
    changed.push_back(id);
    return;
  }
  store_.update_job_state(id, {store::JobState::kRunning, pid, std::nullopt, std::nullopt});
  RunningJob running;
  running.id = id;
  running.pid = pid;
  running.epochs = next->epochs;
  const std::vector<store::TrainingCurvePoint> curve = store_.curve(id);
  if (!curve.empty()) {
    running.last_epoch = curve.back().epoch;
    running.last_coverage = curve.back().coverage;
  }
  running.checkpoint_recorded = next->checkpoint.has_value();
  training_ = running;
  changed.push_back(id);
}

void JobRunner::follow_evaluation_locked() {
  if (!evaluation_) return;
  const std::optional<int> code = poll_child(evaluation_->pid);
  if (!code) return;
  const int64_t id = evaluation_->id;
  evaluation_.reset();
  const fs::path dir = evaluation_dir(id);
  if (*code == 0) {
    try {
      const json result = sim::parse_json_text(read_text(dir / "result.json"), "result.json");
      if (!result.is_object()) throw std::runtime_error("not a JSON object");
      store_.update_evaluation(id, {store::JobState::kFinished, std::nullopt, std::nullopt, result});
      return;
    } catch (const std::exception& e) {
      store_.update_evaluation(
          id,
          {store::JobState::kFailed, std::nullopt,
           (dir / "result.json").string() + ": not the JSON summary of isac eval (" + e.what() + ")", std::nullopt});
      return;
    }
  }
  const std::string tail = log_tail(dir / "log.txt");
  store_.update_evaluation(
      id, {store::JobState::kFailed, std::nullopt,
           "isac eval exited with status " + std::to_string(*code) + (tail.empty() ? std::string() : ":\n" + tail),
           std::nullopt});
}

void JobRunner::start_next_evaluation_locked() {
  std::optional<store::Evaluation> next;
  while (!rerun_evaluations_.empty() && !next) {
    const int64_t id = *rerun_evaluations_.begin();
    rerun_evaluations_.erase(rerun_evaluations_.begin());
    next = store_.get_evaluation(id);
    if (next && next->state != store::JobState::kRunning) next.reset();
  }
  if (!next) {
    for (const store::Evaluation& e : store_.list_evaluations()) {
      if (e.state == store::JobState::kQueued) next = e;
    }
  }
  if (!next) return;
  const int64_t id = next->id;
  const fs::path dir = evaluation_dir(id);
  ChildSpec spec;
  spec.program = options_.isac_program;
  spec.stdout_path = (dir / "result.json").string();
  spec.stderr_path = (dir / "log.txt").string();
  spec.nice_increment = options_.nice_increment;
  spec.cpus = options_.cpus;
  const json& r = next->request;
  spec.args = {"eval",
               "--policy",
               r.value("policy", std::string()),
               "--episodes",
               std::to_string(r.value("episodes", uint64_t{5})),
               "--seed",
               std::to_string(r.value("seed", uint64_t{1})),
               "--json",
               "--config",
               (dir / "config.json").string()};
  if (!scripted::is_scripted_policy(r.value("policy", std::string()))) {
    spec.args.insert(spec.args.end(), {"--comm", r.value("comm", std::string("channel")), "--power",
                                       r.value("power", std::string("learned"))});
  }
  try {
    fs::create_directories(dir);
    write_file(dir / "config.json", next->config.dump(2) + "\n");
    std::ofstream(dir / "result.json", std::ios::trunc);
    append_line(dir / "log.txt", "isac-twin: starting evaluation " + std::to_string(id) + ": " + command_line(spec));
    const pid_t pid = start_child(spec);
    store_.update_evaluation(id, {store::JobState::kRunning, pid, std::nullopt, std::nullopt});
    evaluation_ = RunningEvaluation{id, pid};
  } catch (const std::exception& e) {
    store_.update_evaluation(id, {store::JobState::kFailed, std::nullopt, e.what(), std::nullopt});
  }
}

void JobRunner::notify(const std::vector<int64_t>& ids, const std::vector<std::pair<int64_t, int64_t>>& epochs) {
  std::function<void(const json&)> listener;
  {
    std::lock_guard lock(mu_);
    listener = listener_;
  }
  if (!listener) return;
  std::vector<int64_t> once;
  for (int64_t id : ids) {
    if (std::find(once.begin(), once.end(), id) == once.end()) once.push_back(id);
  }
  try {
    // Every epoch once: those before a job's newest of this tick as running at that epoch (its
    // curve up to it); the newest is carried by the job's own view below.
    for (size_t i = 0; i < epochs.size(); ++i) {
      const auto [id, epoch] = epochs[i];
      const bool newest = std::none_of(epochs.begin() + static_cast<std::ptrdiff_t>(i) + 1, epochs.end(),
                                       [id = id](const auto& later) { return later.first == id; });
      if (newest && std::find(once.begin(), once.end(), id) != once.end()) continue;
      json at = to_json(training(id));
      at["epoch"] = epoch;
      at["state"] = "running";
      json curve = json::array();
      for (const json& point : at["curve"]) {
        if (point["epoch"].get<int64_t>() <= epoch) curve.push_back(point);
      }
      at["curve"] = curve;
      listener(at);
    }
    for (int64_t id : once) listener(to_json(training(id)));
  } catch (const std::exception&) {
    // A listener's (or a view's) failure is its own; the jobs go on.
  }
}

TrainingView JobRunner::view(const store::TrainingJob& job) {
  TrainingView v;
  v.id = job.id;
  v.state = store::job_state_name(job.state);
  v.epochs = job.epochs;
  v.seed = job.seed;
  v.config_overrides = job.config_overrides;
  v.checkpoint = job.checkpoint;
  v.error = job.error;
  v.created_at = job.created_at;
  v.started_at = job.started_at;
  v.ended_at = job.ended_at;
  double seconds = 0;
  int64_t timed = 0;
  for (const store::TrainingCurvePoint& p : store_.curve(job.id)) {
    v.curve.push_back({p.epoch, p.coverage, p.discounted_reward, p.efficiency});
    v.epoch = std::max(v.epoch, p.epoch);
    if (p.stats.contains("seconds") && p.stats.at("seconds").is_number()) {
      seconds += p.stats.at("seconds").get<double>();
      ++timed;
    }
  }
  if (job.state == store::JobState::kRunning && timed > 0) {
    v.eta_s = seconds / static_cast<double>(timed) * static_cast<double>(std::max<int64_t>(0, job.epochs - v.epoch));
  }
  return v;
}

EvaluationView JobRunner::view(const store::Evaluation& e) const {
  EvaluationView v;
  v.id = e.id;
  v.state = store::job_state_name(e.state);
  v.request.policy = e.request.value("policy", std::string());
  v.request.episodes = e.request.value("episodes", uint64_t{0});
  v.request.seed = e.request.value("seed", uint64_t{0});
  v.request.comm = e.request.value("comm", std::string());
  v.request.power = e.request.value("power", std::string());
  v.result = e.result;
  v.error = e.error;
  v.created_at = e.created_at;
  v.started_at = e.started_at;
  v.ended_at = e.ended_at;
  return v;
}

TrainingView JobRunner::create_training(const TrainingRequest& request) {
  if (!request.config_overrides.is_object()) throw sim::ConfigError("config: expected a JSON object");
  json document = options_.scenario ? options_.scenario() : json::object();
  document.merge_patch(request.config_overrides);
  try {
    const sim::Config config = sim::parse_config(document);
    scenario::validate_whole_config(config, "config");
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(config_field_message(e.what()));
  }
  store::TrainingJob job;
  {
    std::lock_guard lock(mu_);
    int64_t queued = 0;
    for (const store::TrainingJob& j : store_.list_jobs()) queued += j.state == store::JobState::kQueued ? 1 : 0;
    if (queued >= options_.max_queued) throw JobQueueFull(queue_full_message("training jobs", queued));
    job = store_write([&] {
      return store_.create_job({request.config_overrides, static_cast<int64_t>(request.epochs), request.seed,
                                (options_.data_dir / "jobs").string()});
    });
    try {
      fs::create_directories(job_dir(job.id));
      write_file(job_dir(job.id) / "config.json", document.dump(2) + "\n");
    } catch (const std::exception& e) {
      store_.update_job_state(job.id, {store::JobState::kFailed, std::nullopt,
                                       std::string("cannot write the job's config: ") + e.what(), std::nullopt});
    }
  }
  wake_worker();
  notify({job.id}, {});
  return training(job.id);
}

std::vector<TrainingView> JobRunner::list_training() {
  std::vector<TrainingView> views;
  for (const store::TrainingJob& job : store_.list_jobs()) views.push_back(view(job));
  return views;
}

TrainingView JobRunner::training(int64_t id) {
  const std::optional<store::TrainingJob> job = store_.get_job(id);
  if (!job) throw JobNotFound("no training job " + std::to_string(id));
  return view(*job);
}

TrainingView JobRunner::cancel_training(int64_t id) {
  {
    std::lock_guard lock(mu_);
    const std::optional<store::TrainingJob> job = store_.get_job(id);
    if (!job) throw JobNotFound("no training job " + std::to_string(id));
    if (store::job_state_is_terminal(job->state)) {
      throw JobConflict("training job " + std::to_string(id) + " is " + store::job_state_name(job->state) +
                        ": only a queued or running job can be cancelled");
    }
    const bool running = training_ && training_->id == id;
    // Its last progress first: that may record the job's checkpoint, an update of a running job
    // that a cancelled one refuses (the DELETE answered 500 when a checkpoint had just appeared).
    if (running) read_progress_locked(*training_);
    try {
      store_.update_job_state(id, {store::JobState::kCancelled, std::nullopt, std::nullopt, std::nullopt});
    } catch (const store::StoreConflict& e) {
      throw JobConflict(e.what());
    }
    resume_jobs_.erase(id);
    if (running) {
      signal_child(training_->pid, SIGTERM);
      ending_.push_back({training_->pid, std::chrono::steady_clock::now()});
      training_.reset();
    }
  }
  wake_worker();
  notify({id}, {});
  return training(id);
}

EvaluationView JobRunner::create_evaluation(const EvaluationRequest& request) {
  EvaluationRequest r = request;
  if (scripted::is_scripted_policy(r.policy)) {
    if (r.comm != "channel") throw sim::ConfigError("comm = \"" + r.comm + "\": expected channel (a scripted policy)");
    if (r.power != "learned")
      throw sim::ConfigError("power = \"" + r.power + "\": expected learned (a scripted policy)");
  } else {
    r.policy = resolve_checkpoint_reference(r.policy, options_.checkpoint_folders, options_.data_dir);
  }
  const json document = options_.scenario ? options_.scenario() : json::object();
  const json stored = {
      {"policy", r.policy}, {"episodes", r.episodes}, {"seed", r.seed}, {"comm", r.comm}, {"power", r.power}};
  store::Evaluation e;
  {
    std::lock_guard lock(mu_);
    int64_t queued = 0;
    for (const store::Evaluation& q : store_.list_evaluations()) queued += q.state == store::JobState::kQueued ? 1 : 0;
    if (queued >= options_.max_queued) throw JobQueueFull(queue_full_message("evaluations", queued));
    e = store_write([&] { return store_.create_evaluation({stored, document}); });
  }
  wake_worker();
  return view(e);
}

EvaluationView JobRunner::evaluation(int64_t id) {
  const std::optional<store::Evaluation> e = store_.get_evaluation(id);
  if (!e) throw JobNotFound("no evaluation " + std::to_string(id));
  return view(*e);
}

JobMetrics JobRunner::job_metrics() {
  JobMetrics m;
  const std::vector<store::JobState> states = {store::JobState::kQueued, store::JobState::kRunning,
                                               store::JobState::kFinished, store::JobState::kFailed,
                                               store::JobState::kCancelled};
  std::vector<uint64_t> counts(states.size(), 0);
  for (const store::TrainingJob& job : store_.list_jobs()) {
    for (size_t i = 0; i < states.size(); ++i) counts[i] += job.state == states[i] ? 1 : 0;
  }
  for (size_t i = 0; i < states.size(); ++i)
    m.training_by_state.emplace_back(store::job_state_name(states[i]), counts[i]);
  std::lock_guard lock(mu_);
  if (training_) {
    m.running_epoch = training_->last_epoch;
    m.running_coverage = training_->last_coverage;
  }
  return m;
}

}  // namespace isac::jobs
