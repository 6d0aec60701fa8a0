// The store: one SQLite connection behind a mutex, the schema's migration chain, and the
// records' reads and writes. Every mutating call runs in one BEGIN IMMEDIATE transaction that
// is committed before the call returns.
#include "services/store/store.hpp"

#include <array>
#include <charconv>
#include <system_error>
#include <type_traits>
#include <utility>
#include <variant>

#include <sqlite3.h>

#include "services/store/episode_fields.hpp"
#include "services/store/sql.hpp"

namespace isac::store {

namespace {

using nlohmann::json;
using namespace sql;

// The migration chain: kMigrations[v] takes schema v to v + 1 (0 is an empty database).
// Never edit a step once shipped; add the next one and raise kSchemaVersion.
constexpr std::array<const char*, kSchemaVersion> kMigrations = {
    // 0 -> 1: runs, episodes, scenario changes.
    R"sql(
CREATE TABLE runs (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  seed TEXT NOT NULL,
  label TEXT NOT NULL,
  config TEXT NOT NULL,
  started_at TEXT NOT NULL,
  ended_at TEXT
);
CREATE TABLE episodes (
  run_id TEXT NOT NULL REFERENCES runs(id),
  episode INTEGER NOT NULL,
  seed TEXT NOT NULL,
  coverage REAL NOT NULL,
  instant_coverage_mean REAL NOT NULL,
  discounted_reward REAL NOT NULL,
  total_reward REAL NOT NULL,
  total_reward_db_sum REAL NOT NULL,
  efficiency REAL NOT NULL,
  transmitted INTEGER NOT NULL,
  decoded INTEGER NOT NULL,
  detected INTEGER NOT NULL,
  lost INTEGER NOT NULL,
  steps INTEGER NOT NULL,
  finished_at TEXT NOT NULL,
  PRIMARY KEY (run_id, episode)
);
CREATE TABLE scenario_changes (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  at TEXT NOT NULL,
  config TEXT NOT NULL,
  source TEXT NOT NULL
);
)sql",
    // 1 -> 2: missed actions per episode, training jobs and their curves.
    R"sql(
ALTER TABLE episodes ADD COLUMN missed_actions INTEGER NOT NULL DEFAULT 0;
CREATE TABLE training_jobs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'finished', 'failed', 'cancelled')),
  config_overrides TEXT NOT NULL,
  epochs INTEGER NOT NULL,
  seed TEXT NOT NULL,
  out_dir TEXT NOT NULL,
  pid INTEGER,
  created_at TEXT NOT NULL,
  started_at TEXT,
  ended_at TEXT,
  error TEXT,
  checkpoint TEXT
);
CREATE TABLE training_curve (
  job_id INTEGER NOT NULL REFERENCES training_jobs(id),
  epoch INTEGER NOT NULL,
  coverage REAL NOT NULL,
  discounted_reward REAL NOT NULL,
  efficiency REAL NOT NULL,
  stats TEXT NOT NULL,
  PRIMARY KEY (job_id, epoch)
);
)sql",
    // 2 -> 3: evaluation jobs and their results; the checkpoints activated for the live swarm.
    R"sql(
CREATE TABLE evaluations (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'finished', 'failed', 'cancelled')),
  request TEXT NOT NULL,
  config TEXT NOT NULL,
  pid INTEGER,
  created_at TEXT NOT NULL,
  started_at TEXT,
  ended_at TEXT,
  error TEXT,
  result TEXT
);
CREATE TABLE policy_activations (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  at TEXT NOT NULL,
  checkpoint TEXT NOT NULL,
  path TEXT NOT NULL,
  sha256 TEXT NOT NULL,
  run_id TEXT NOT NULL,
  from_episode INTEGER NOT NULL
);
)sql",
    // 3 -> 4: a run its twin never ended (killed) is closed as aborted at the next start.
    R"sql(
ALTER TABLE runs ADD COLUMN aborted INTEGER NOT NULL DEFAULT 0;
)sql",
};

// One integer PRAGMA's value.
int64_t pragma_int(sqlite3* db, const std::string& file, const std::string& op, const std::string& name) {
  Statement s(db, file, op, "PRAGMA " + name);
  return s.step() ? s.int64(0) : 0;
}

// Refuses a database that is not an isac-twin store of a version this build knows; returns the
// version. Reading the header is the first access to the file, so a file that is not an SQLite
// database fails here.
int64_t checked_version(sqlite3* db, const std::string& file) {
  int64_t version = 0, application_id = 0, tables = 0;
  try {
    version = pragma_int(db, file, "open", "user_version");
    application_id = pragma_int(db, file, "open", "application_id");
    Statement s(db, file, "open", "SELECT COUNT(*) FROM sqlite_schema");
    tables = s.step() ? s.int64(0) : 0;
  } catch (const StoreError&) {
    int code = sqlite3_errcode(db);
    if (code == SQLITE_NOTADB || code == SQLITE_CORRUPT) {
      throw StoreError(file + ": not an SQLite database (" + sqlite3_errmsg(db) + "); use another --data");
    }
    throw;
  }
  bool foreign = (application_id != 0 && application_id != kApplicationId) || (version == 0 && tables > 0) ||
                 (version > 0 && application_id != kApplicationId);
  if (foreign) {
    throw StoreError(file + ": an SQLite database but not an isac-twin store (application_id " +
                     std::to_string(application_id) + ", schema version " + std::to_string(version) + ", " +
                     std::to_string(tables) + " schema objects); use another --data");
  }
  if (version > kSchemaVersion) {
    throw StoreError(file + ": schema version " + std::to_string(version) + " is newer than this isac-twin (" +
                     std::to_string(kSchemaVersion) + "); use a newer build or another --data");
  }
  if (version < 0) {
    throw StoreError(file + ": schema version " + std::to_string(version) + " is unknown to this isac-twin (" +
                     std::to_string(kSchemaVersion) + "); use another --data");
  }
  return version;
}

// Brings the schema to kSchemaVersion in one transaction (re-reading the version inside it, so
// two processes opening one fresh folder at once migrate it once).
void migrate(sqlite3* db, const std::string& file) {
  if (checked_version(db, file) == kSchemaVersion) return;
  Transaction tx(db, file, "migrate");
  int64_t from = checked_version(db, file);
  for (int64_t v = from; v < kSchemaVersion; ++v) {
    exec(db, file, "migrate schema " + std::to_string(v) + " -> " + std::to_string(v + 1),
         kMigrations[static_cast<size_t>(v)]);
  }
  exec(db, file, "migrate", ("PRAGMA application_id = " + std::to_string(kApplicationId)).c_str());
  exec(db, file, "migrate", ("PRAGMA user_version = " + std::to_string(kSchemaVersion)).c_str());
  tx.commit();
}

// The columns every run read selects, in Run's order (with the episode count last).
constexpr const char* kRunColumns =
    "r.id, r.seed, r.label, r.config, r.started_at, r.ended_at, "
    "(SELECT COUNT(*) FROM episodes e WHERE e.run_id = r.id), r.aborted";

Run read_run(const Statement& s) {
  Run r;
  r.id = s.u64(0);
  r.seed = s.u64(1);
  r.label = s.text(2);
  r.config = s.json_value(3);
  r.started_at = s.text(4);
  r.ended_at = s.optional_text(5);
  r.episodes = s.int64(6);
  r.aborted = s.int64(7) != 0;
  return r;
}

// The columns every episode read selects, from kEpisodeFields: "e.run_id AS run_id, ...".
const std::string& episode_columns() {
  static const std::string columns = [] {
    std::string list;
    for (const EpisodeField& f : kEpisodeFields) {
      list += std::string(list.empty() ? "" : ", ") + "e." + f.name + " AS " + f.name;
    }
    return list;
  }();
  return columns;
}

// The INSERT of an episode: every field's column, its value a parameter (bound in the table's
// order) or, for a field the store sets, the time now.
const std::string& episode_insert() {
  static const std::string insert = [] {
    std::string names, values;
    for (const EpisodeField& f : kEpisodeFields) {
      const char* sep = names.empty() ? "" : ", ";
      names += std::string(sep) + f.name;
      values += std::string(sep) + (f.set_by_store ? kNowSql : "?");
    }
    return "INSERT INTO episodes (" + names + ") VALUES (" + values + ")";
  }();
  return insert;
}

// Binds parameter `index` to a field's value (a uint64 as decimal text).
void bind_field(Statement& s, int index, const FieldValue& value) {
  std::visit(
      [&](const auto& v) {
        if constexpr (std::is_same_v<std::decay_t<decltype(v)>, uint64_t>) {
          s.bind(index, u64_text(v));
        } else {
          s.bind(index, v);
        }
      },
      value);
}

// The episode of the current row of a statement that selects episode_columns(), each field
// read from the column of its name.
Episode read_episode(const Statement& s) {
  Episode e;
  for (const EpisodeField& f : kEpisodeFields) {
    const int col = s.column(f.name);
    switch (f.kind) {
      case FieldKind::kU64Text:
        f.set(e, s.u64(col));
        break;
      case FieldKind::kInteger:
        f.set(e, s.int64(col));
        break;
      case FieldKind::kReal:
        f.set(e, s.real(col));
        break;
      case FieldKind::kText:
        f.set(e, s.text(col));
        break;
    }
  }
  return e;
}

// A field's value as CSV text: decimal integers, shortest round-trip doubles, text as is.
std::string csv_text(const FieldValue& value) {
  return std::visit(
      [](const auto& v) -> std::string {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, uint64_t>) {
          return u64_text(v);
        } else if constexpr (std::is_same_v<T, int64_t>) {
          return std::to_string(v);
        } else if constexpr (std::is_same_v<T, double>) {
          return double_text(v);
        } else {
          return v;
        }
      },
      value);
}

}  // namespace

bool is_disk_full(const StoreError& e) {
  const std::string what = e.what();
  return what.find("database or disk is full") != std::string::npos ||
         what.find("No space left on device") != std::string::npos;
}

std::unique_ptr<Store> Store::open(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw StoreError(dir.string() + ": cannot create the data folder: " + ec.message());
  std::filesystem::path path = dir / kStoreFileName;
  const std::string file = path.string();
  sqlite3* db = nullptr;
  int rc =
      sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    std::string what = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    sqlite3_close(db);
    throw StoreError(failure(file, "open", what));
  }
  // Owns the connection from here (the destructor closes it should a check below throw).
  std::unique_ptr<Store> store(new Store(path, db));
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, 10000);
  checked_version(db, file);
  {
    Statement s(db, file, "open: journal_mode", "PRAGMA journal_mode = WAL");
    std::string mode = s.step() ? s.text(0) : "";
    if (mode != "wal") throw StoreError(failure(file, "open", "journal_mode = " + mode + ": expected wal"));
  }
  exec(db, file, "open", "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON");
  migrate(db, file);
  return store;
}

Store::Store(std::filesystem::path file, sqlite3* db) : file_(std::move(file)), db_(db) {}

Store::~Store() { sqlite3_close(db_); }

Run Store::begin_run(uint64_t id, uint64_t seed, const std::string& label, const json& config) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "begin_run";
  Transaction tx(db_, file, op);
  {
    Statement s(db_, file, op, "SELECT 1 FROM runs WHERE id = ?");
    if (s.bind(1, u64_text(id)).step()) throw StoreConflict(failure(file, op, "run " + u64_text(id) + " exists"));
  }
  Statement insert(
      db_, file, op,
      std::string("INSERT INTO runs (id, seed, label, config, started_at) VALUES (?, ?, ?, ?, ") + kNowSql + ")");
  insert.bind(1, u64_text(id)).bind(2, u64_text(seed)).bind(3, label).bind(4, config.dump()).run();
  Statement read(db_, file, op, std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.id = ?");
  read.bind(1, u64_text(id)).step();
  Run run = read_run(read);
  tx.commit();
  return run;
}

std::vector<Run> Store::close_abandoned_runs() {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "close_abandoned_runs";
  Transaction tx(db_, file, op);
  std::vector<Run> closed;
  {
    Statement open(db_, file, op, std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.ended_at IS NULL");
    while (open.step()) closed.push_back(read_run(open));
  }
  Statement update(db_, file, op,
                   "UPDATE runs SET aborted = 1, ended_at = COALESCE((SELECT MAX(e.finished_at) FROM episodes e "
                   "WHERE e.run_id = runs.id), started_at) WHERE ended_at IS NULL");
  update.run();
  for (Run& run : closed) {
    Statement again(db_, file, op, std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.id = ?");
    again.bind(1, u64_text(run.id)).step();
    run = read_run(again);
  }
  tx.commit();
  return closed;
}

Run Store::end_run(uint64_t id) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "end_run";
  Transaction tx(db_, file, op);
  Statement read(db_, file, op, std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.id = ?");
  if (!read.bind(1, u64_text(id)).step()) throw StoreNotFound(failure(file, op, "no run " + u64_text(id)));
  if (!read.is_null(5)) throw StoreConflict(failure(file, op, "run " + u64_text(id) + " has ended already"));
  Statement update(db_, file, op, std::string("UPDATE runs SET ended_at = ") + kNowSql + " WHERE id = ?");
  update.bind(1, u64_text(id)).run();
  Statement again(db_, file, op, std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.id = ?");
  again.bind(1, u64_text(id)).step();
  Run run = read_run(again);
  tx.commit();
  return run;
}

std::optional<Run> Store::get_run(uint64_t id) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "get_run", std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.id = ?");
  if (!s.bind(1, u64_text(id)).step()) return std::nullopt;
  return read_run(s);
}

std::vector<Run> Store::list_runs(int64_t limit, int64_t offset) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "list_runs",
              std::string("SELECT ") + kRunColumns + " FROM runs r ORDER BY r.seq DESC LIMIT ? OFFSET ?");
  s.bind(1, sql_limit(limit)).bind(2, offset);
  std::vector<Run> runs;
  while (s.step()) runs.push_back(read_run(s));
  return runs;
}

Episode Store::add_episode(const Episode& episode) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "add_episode";
  const std::string run_id = u64_text(episode.run_id);
  Transaction tx(db_, file, op);
  {
    Statement s(db_, file, op, "SELECT 1 FROM runs WHERE id = ?");
    if (!s.bind(1, run_id).step()) throw StoreNotFound(failure(file, op, "no run " + run_id));
  }
  {
    Statement s(db_, file, op, "SELECT 1 FROM episodes WHERE run_id = ? AND episode = ?");
    if (s.bind(1, run_id).bind(2, episode.episode).step()) {
      throw StoreConflict(failure(file, op, "run " + run_id + " has episode " + std::to_string(episode.episode)));
    }
  }
  Statement insert(db_, file, op, episode_insert());
  int index = 1;
  for (const EpisodeField& f : kEpisodeFields) {
    if (!f.set_by_store) bind_field(insert, index++, f.get(episode));
  }
  insert.run();
  Statement read(db_, file, op,
                 "SELECT " + episode_columns() + " FROM episodes e WHERE e.run_id = ? AND e.episode = ?");
  read.bind(1, run_id).bind(2, episode.episode).step();
  Episode stored = read_episode(read);
  tx.commit();
  return stored;
}

EpisodePage Store::list_episodes(const EpisodeQuery& query) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "list_episodes";
  // One read transaction, so the page and the total see the same snapshot.
  exec(db_, file, op, "BEGIN");
  EpisodePage page;
  try {
    const std::string where = query.run_id ? " WHERE e.run_id = ?" : "";
    Statement s(db_, file, op,
                "SELECT " + episode_columns() + " FROM episodes e JOIN runs r ON r.id = e.run_id" + where +
                    " ORDER BY r.seq DESC, e.episode LIMIT ? OFFSET ?");
    Statement count(db_, file, op, "SELECT COUNT(*) FROM episodes e" + where);
    int next = 1;
    if (query.run_id) {
      s.bind(next++, u64_text(*query.run_id));
      count.bind(1, u64_text(*query.run_id));
    }
    s.bind(next, sql_limit(query.limit));
    s.bind(next + 1, query.offset);
    while (s.step()) page.episodes.push_back(read_episode(s));
    page.total = count.step() ? count.int64(0) : 0;
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  exec(db_, file, op, "COMMIT");
  return page;
}

std::string Store::episodes_csv(std::optional<uint64_t> run_id) {
  EpisodeQuery query;
  query.run_id = run_id;
  EpisodePage page = list_episodes(query);
  std::string csv;
  for (const EpisodeField& f : kEpisodeFields) {
    if (!csv.empty()) csv += ',';
    csv += f.name;
  }
  csv += '\n';
  for (const Episode& e : page.episodes) {
    for (size_t i = 0; i < kEpisodeFields.size(); ++i) {
      if (i > 0) csv += ',';
      csv += csv_text(kEpisodeFields[i].get(e));
    }
    csv += '\n';
  }
  return csv;
}

ScenarioChange Store::record_scenario_change(const json& config, const std::string& source) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "record_scenario_change";
  Transaction tx(db_, file, op);
  Statement insert(db_, file, op,
                   std::string("INSERT INTO scenario_changes (at, config, source) VALUES (") + kNowSql + ", ?, ?)");
  insert.bind(1, config.dump()).bind(2, source).run();
  Statement read(db_, file, op, "SELECT id, at, config, source FROM scenario_changes WHERE id = ?");
  read.bind(1, int64_t{sqlite3_last_insert_rowid(db_)}).step();
  ScenarioChange change{read.int64(0), read.text(1), read.json_value(2), read.text(3)};
  tx.commit();
  return change;
}

std::optional<ScenarioChange> Store::latest_scenario() {
  std::vector<ScenarioChange> newest = list_changes(1);
  if (newest.empty()) return std::nullopt;
  return newest.front();
}

std::vector<ScenarioChange> Store::list_changes(int64_t limit) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "list_changes",
              "SELECT id, at, config, source FROM scenario_changes ORDER BY id DESC LIMIT ?");
  s.bind(1, sql_limit(limit));
  std::vector<ScenarioChange> changes;
  while (s.step()) changes.push_back(ScenarioChange{s.int64(0), s.text(1), s.json_value(2), s.text(3)});
  return changes;
}

PolicyActivation Store::record_policy_activation(const PolicyActivation& a) {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string(), op = "record_policy_activation";
  Transaction tx(db_, file, op);
  Statement insert(db_, file, op,
                   std::string("INSERT INTO policy_activations (at, checkpoint, path, sha256, run_id, from_episode) "
                               "VALUES (") +
                       kNowSql + ", ?, ?, ?, ?, ?)");
  insert.bind(1, a.checkpoint)
      .bind(2, a.path)
      .bind(3, a.sha256)
      .bind(4, u64_text(a.run_id))
      .bind(5, a.from_episode)
      .run();
  PolicyActivation stored = a;
  stored.id = sqlite3_last_insert_rowid(db_);
  Statement read(db_, file, op, "SELECT at FROM policy_activations WHERE id = ?");
  read.bind(1, stored.id).step();
  stored.at = read.text(0);
  tx.commit();
  return stored;
}

std::optional<PolicyActivation> Store::latest_policy_activation() {
  std::lock_guard lock(mutex_);
  const std::string file = file_.string();
  Statement s(db_, file, "latest_policy_activation",
              "SELECT id, at, checkpoint, path, sha256, run_id, from_episode FROM policy_activations "
              "ORDER BY id DESC LIMIT 1");
  if (!s.step()) return std::nullopt;
  return PolicyActivation{s.int64(0), s.text(1), s.text(2),
                          s.text(3),  s.text(4), u64_from_text(s.text(5), "policy_activations.run_id"),
                          s.int64(6)};
}

}  // namespace isac::store
