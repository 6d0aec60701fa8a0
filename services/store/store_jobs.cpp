// The store's training jobs (with their curves) and evaluations: create, state changes
// checked against the allowed transitions, reads. Each mutating call is one transaction.
#include <stdexcept>

#include "services/store/sql.hpp"
#include "services/store/store.hpp"

namespace isac::store {

namespace {

using nlohmann::json;
using namespace sql;

// The columns every job read selects, in TrainingJob's order.
constexpr const char* kJobColumns =
    "id, state, config_overrides, epochs, seed, out_dir, pid, created_at, started_at, ended_at, error, checkpoint";

TrainingJob read_job(const Statement& s, const std::string& file, const std::string& op) {
  TrainingJob t;
  t.id = s.int64(0);
  try {
    t.state = job_state_from_name(s.text(1));
  } catch (const std::invalid_argument& e) {
    throw StoreError(failure(file, op, e.what()));
  }
  t.config_overrides = s.json_value(2);
  t.epochs = s.int64(3);
  t.seed = s.u64(4);
  t.out_dir = s.text(5);
  t.pid = s.optional_int64(6);
  t.created_at = s.text(7);
  t.started_at = s.optional_text(8);
  t.ended_at = s.optional_text(9);
  t.error = s.optional_text(10);
  t.checkpoint = s.optional_text(11);
  return t;
}

// The columns every evaluation read selects, in Evaluation's order.
constexpr const char* kEvaluationColumns =
    "id, state, request, config, pid, created_at, started_at, ended_at, error, result";

Evaluation read_evaluation(const Statement& s, const std::string& file, const std::string& op) {
  Evaluation e;
  e.id = s.int64(0);
  try {
    e.state = job_state_from_name(s.text(1));
  } catch (const std::invalid_argument& error) {
    throw StoreError(failure(file, op, error.what()));
  }
  e.request = s.json_value(2);
  e.config = s.json_value(3);
  e.pid = s.optional_int64(4);
  e.created_at = s.text(5);
  e.started_at = s.optional_text(6);
  e.ended_at = s.optional_text(7);
  e.error = s.optional_text(8);
  if (!s.is_null(9)) e.result = s.json_value(9);
  return e;
}

// Whether a job or an evaluation may move from `from` to `to` (see update_job_state).
bool allowed_transition(JobState from, JobState to) {
  return (from == JobState::kQueued && to != JobState::kQueued && to != JobState::kFinished) ||
         (from == JobState::kRunning && to != JobState::kQueued);
}

}  // namespace

TrainingJob Store::create_job(const NewJob& job) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "create_job";
  Transaction tx(db_, file, op);
  Statement insert(db_, file, op,
                   std::string("INSERT INTO training_jobs (state, config_overrides, epochs, seed, out_dir, "
                               "created_at) VALUES ('queued', ?, ?, ?, ?, ") +
                       kNowSql + ")");
  insert.bind(1, job.config_overrides.dump()).bind(2, job.epochs).bind(3, u64_text(job.seed)).bind(4, job.out_dir);
  insert.run();
  int64_t id = sqlite3_last_insert_rowid(db_);
  Statement read(db_, file, op, std::string("SELECT ") + kJobColumns + " FROM training_jobs WHERE id = ?");
  read.bind(1, id).step();
  TrainingJob stored = read_job(read, file, op);
  tx.commit();
  return stored;
}

TrainingJob Store::update_job_state(int64_t id, const JobUpdate& update) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "update_job_state";
  Transaction tx(db_, file, op);
  const std::string select = std::string("SELECT ") + kJobColumns + " FROM training_jobs WHERE id = ?";
  Statement read(db_, file, op, select);
  if (!read.bind(1, id).step()) throw StoreNotFound(failure(file, op, "no job " + std::to_string(id)));
  const JobState from = read_job(read, file, op).state, to = update.state;
  if (!allowed_transition(from, to)) {
    throw StoreConflict(
        failure(file, op,
                "job " + std::to_string(id) + " is " + job_state_name(from) + ": cannot become " + job_state_name(to)));
  }
  const std::string now = kNowSql;
  Statement write(db_, file, op,
                  "UPDATE training_jobs SET state = ?, pid = COALESCE(?, pid), error = COALESCE(?, error), "
                  "checkpoint = COALESCE(?, checkpoint), started_at = CASE WHEN ? = 'running' THEN "
                  "COALESCE(started_at, " +
                      now + ") ELSE started_at END, ended_at = CASE WHEN ? THEN " + now +
                      " ELSE ended_at END WHERE id = ?");
  write.bind(1, job_state_name(to)).bind(2, update.pid).bind(3, update.error).bind(4, update.checkpoint);
  write.bind(5, job_state_name(to)).bind(6, int64_t{job_state_is_terminal(to)}).bind(7, id).run();
  Statement again(db_, file, op, select);
  again.bind(1, id).step();
  TrainingJob stored = read_job(again, file, op);
  tx.commit();
  return stored;
}

std::optional<TrainingJob> Store::get_job(int64_t id) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "get_job", std::string("SELECT ") + kJobColumns + " FROM training_jobs WHERE id = ?");
  if (!s.bind(1, id).step()) return std::nullopt;
  return read_job(s, file, "get_job");
}

std::vector<TrainingJob> Store::list_jobs() {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "list_jobs", std::string("SELECT ") + kJobColumns + " FROM training_jobs ORDER BY id DESC");
  std::vector<TrainingJob> jobs;
  while (s.step()) jobs.push_back(read_job(s, file, "list_jobs"));
  return jobs;
}

void Store::add_curve_point(const TrainingCurvePoint& point) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "add_curve_point";
  Transaction tx(db_, file, op);
  {
    Statement s(db_, file, op, "SELECT 1 FROM training_jobs WHERE id = ?");
    if (!s.bind(1, point.job_id).step())
      throw StoreNotFound(failure(file, op, "no job " + std::to_string(point.job_id)));
  }
  {
    Statement s(db_, file, op, "SELECT 1 FROM training_curve WHERE job_id = ? AND epoch = ?");
    if (s.bind(1, point.job_id).bind(2, point.epoch).step()) {
      throw StoreConflict(
          failure(file, op, "job " + std::to_string(point.job_id) + " has epoch " + std::to_string(point.epoch)));
    }
  }
  Statement insert(db_, file, op,
                   "INSERT INTO training_curve (job_id, epoch, coverage, discounted_reward, efficiency, stats) "
                   "VALUES (?, ?, ?, ?, ?, ?)");
  insert.bind(1, point.job_id).bind(2, point.epoch).bind(3, point.coverage).bind(4, point.discounted_reward);
  insert.bind(5, point.efficiency).bind(6, point.stats.dump()).run();
  tx.commit();
}

std::vector<TrainingCurvePoint> Store::curve(int64_t job_id) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "curve",
              "SELECT job_id, epoch, coverage, discounted_reward, efficiency, stats FROM training_curve "
              "WHERE job_id = ? ORDER BY epoch");
  s.bind(1, job_id);
  std::vector<TrainingCurvePoint> points;
  while (s.step()) {
    TrainingCurvePoint p;
    p.job_id = s.int64(0);
    p.epoch = s.int64(1);
    p.coverage = s.real(2);
    p.discounted_reward = s.real(3);
    p.efficiency = s.real(4);
    p.stats = s.json_value(5);
    points.push_back(std::move(p));
  }
  return points;
}

Evaluation Store::create_evaluation(const NewEvaluation& evaluation) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "create_evaluation";
  Transaction tx(db_, file, op);
  Statement insert(
      db_, file, op,
      std::string("INSERT INTO evaluations (state, request, config, created_at) VALUES ('queued', ?, ?, ") + kNowSql +
          ")");
  insert.bind(1, evaluation.request.dump()).bind(2, evaluation.config.dump()).run();
  const int64_t id = sqlite3_last_insert_rowid(db_);
  Statement read(db_, file, op, std::string("SELECT ") + kEvaluationColumns + " FROM evaluations WHERE id = ?");
  read.bind(1, id).step();
  Evaluation stored = read_evaluation(read, file, op);
  tx.commit();
  return stored;
}

Evaluation Store::update_evaluation(int64_t id, const EvaluationUpdate& update) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "update_evaluation";
  Transaction tx(db_, file, op);
  const std::string select = std::string("SELECT ") + kEvaluationColumns + " FROM evaluations WHERE id = ?";
  Statement read(db_, file, op, select);
  if (!read.bind(1, id).step()) throw StoreNotFound(failure(file, op, "no evaluation " + std::to_string(id)));
  const JobState from = read_evaluation(read, file, op).state, to = update.state;
  if (!allowed_transition(from, to)) {
    throw StoreConflict(failure(
        file, op,
        "evaluation " + std::to_string(id) + " is " + job_state_name(from) + ": cannot become " + job_state_name(to)));
  }
  const std::string now = kNowSql;
  Statement write(db_, file, op,
                  "UPDATE evaluations SET state = ?, pid = COALESCE(?, pid), error = COALESCE(?, error), "
                  "result = COALESCE(?, result), started_at = CASE WHEN ? = 'running' THEN "
                  "COALESCE(started_at, " +
                      now + ") ELSE started_at END, ended_at = CASE WHEN ? THEN " + now +
                      " ELSE ended_at END WHERE id = ?");
  const std::optional<std::string> result =
      update.result ? std::optional<std::string>(update.result->dump()) : std::nullopt;
  write.bind(1, job_state_name(to)).bind(2, update.pid).bind(3, update.error).bind(4, result);
  write.bind(5, job_state_name(to)).bind(6, int64_t{job_state_is_terminal(to)}).bind(7, id).run();
  Statement again(db_, file, op, select);
  again.bind(1, id).step();
  Evaluation stored = read_evaluation(again, file, op);
  tx.commit();
  return stored;
}

std::optional<Evaluation> Store::get_evaluation(int64_t id) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "get_evaluation",
              std::string("SELECT ") + kEvaluationColumns + " FROM evaluations WHERE id = ?");
  if (!s.bind(1, id).step()) return std::nullopt;
  return read_evaluation(s, file, "get_evaluation");
}

std::vector<Evaluation> Store::list_evaluations() {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "list_evaluations",
              std::string("SELECT ") + kEvaluationColumns + " FROM evaluations ORDER BY id DESC");
  std::vector<Evaluation> evaluations;
  while (s.step()) evaluations.push_back(read_evaluation(s, file, "list_evaluations"));
  return evaluations;
}

}  // namespace isac::store
