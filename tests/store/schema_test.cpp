// The schema's life: a v1 database (made here with the v1 schema as shipped) is migrated to the
// current version with its rows kept, and so is a v2 one (v3 added the evaluations); a migration that fails leaves the
// v1 database as it was; a newer schema, an unknown one, another application's database and a file that is not a
// database are refused, naming the file.
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "services/store/store.hpp"
#include "tests/store/store_test_dir.hpp"

namespace isac::store {
namespace {

using nlohmann::json;
using test::TestDir;

// The v1 schema exactly as version 1 of the store created it (frozen here on purpose: the
// store's own copy is what is under test).
constexpr const char* kV1Schema = R"sql(
CREATE TABLE runs (seq INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE, seed TEXT NOT NULL, label TEXT NOT NULL,
  config TEXT NOT NULL, started_at TEXT NOT NULL, ended_at TEXT);
CREATE TABLE episodes (run_id TEXT NOT NULL REFERENCES runs(id), episode INTEGER NOT NULL, seed TEXT NOT NULL,
  coverage REAL NOT NULL, instant_coverage_mean REAL NOT NULL, discounted_reward REAL NOT NULL,
  total_reward REAL NOT NULL, total_reward_db_sum REAL NOT NULL, efficiency REAL NOT NULL,
  transmitted INTEGER NOT NULL, decoded INTEGER NOT NULL, detected INTEGER NOT NULL, lost INTEGER NOT NULL,
  steps INTEGER NOT NULL, finished_at TEXT NOT NULL, PRIMARY KEY (run_id, episode));
CREATE TABLE scenario_changes (id INTEGER PRIMARY KEY AUTOINCREMENT, at TEXT NOT NULL, config TEXT NOT NULL,
  source TEXT NOT NULL);
)sql";

// Runs SQL on the database file `file` directly (creating it), failing the test on an error.
void raw_sql(const std::filesystem::path& file, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  char* message = nullptr;
  int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message);
  std::string what = message ? message : "";
  sqlite3_free(message);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << what;
}

// One integer the query `sql` gives on `file`.
int64_t raw_int(const std::filesystem::path& file, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open(file.c_str(), &db);
  sqlite3_stmt* s = nullptr;
  int64_t value = -999;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW) {
    value = sqlite3_column_int64(s, 0);
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return value;
}

// Makes DIR/isac.sqlite a v1 store with one run above 2^63 and two episodes.
void make_v1_store(const std::filesystem::path& dir, const std::string& extra_sql = "") {
  std::filesystem::create_directories(dir);
  raw_sql(dir / "isac.sqlite",
          std::string(kV1Schema) + extra_sql +
              "PRAGMA application_id = 1230192963; PRAGMA user_version = 1;"
              "INSERT INTO runs (id, seed, label, config, started_at) VALUES "
              "('18446744073709551615', '7', 'old', '{\"num_uavs\":3}', '2026-01-01T00:00:00.000Z');"
              "INSERT INTO episodes VALUES ('18446744073709551615', 0, '11', 0.5, 0.25, -1.5, -2.5, -30.0, 0.75, "
              "10, 7, 2, 1, 40, '2026-01-01T00:01:00.000Z');"
              "INSERT INTO episodes VALUES ('18446744073709551615', 1, '12', 0.6, 0.35, -1.0, -2.0, -29.0, 0.8, "
              "10, 8, 1, 1, 40, '2026-01-01T00:02:00.000Z');"
              "INSERT INTO scenario_changes (at, config, source) VALUES ('2026-01-01T00:00:00.000Z', '{\"a\":1}', "
              "'api');");
}

// What Store::open(dir) throws, or "" when it opens.
std::string open_error(const std::filesystem::path& dir) {
  try {
    Store::open(dir);
  } catch (const StoreError& e) {
    return e.what();
  }
  return "";
}

TEST(StoreSchema, FreshStoreIsTheCurrentVersionInWalMode) {
  TestDir dir;
  Store::open(dir.path());
  const auto file = dir.path() / "isac.sqlite";
  EXPECT_EQ(raw_int(file, "PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(raw_int(file, "PRAGMA application_id"), kApplicationId);
  // WAL is persistent in the file: a new connection sees it.
  sqlite3* db = nullptr;
  sqlite3_open(file.c_str(), &db);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "wal");
  sqlite3_finalize(s);
  sqlite3_close(db);
}

TEST(StoreSchema, MigratesAVersion1StoreKeepingItsRows) {
  TestDir dir;
  make_v1_store(dir.path());
  const uint64_t run = std::numeric_limits<uint64_t>::max();
  {
    auto store = Store::open(dir.path());
    EXPECT_EQ(raw_int(store->file(), "PRAGMA user_version"), kSchemaVersion);
    std::vector<store::Run> runs = store->list_runs();
    ASSERT_EQ(runs.size(), 1u);
    EXPECT_EQ(runs[0].id, run);
    EXPECT_EQ(runs[0].label, "old");
    EXPECT_EQ(runs[0].config, (json{{"num_uavs", 3}}));
    EXPECT_EQ(runs[0].episodes, 2);
    EpisodePage page = store->list_episodes({run, 0, 0});
    ASSERT_EQ(page.episodes.size(), 2u);
    EXPECT_EQ(page.episodes[1].seed, 12u);
    EXPECT_EQ(page.episodes[1].result.decoded, 8);
    EXPECT_EQ(page.episodes[1].result.total_reward_db_sum, -29.0);
    // The column v2 added reads 0 for v1's episodes; v2's tables work.
    EXPECT_EQ(page.episodes[1].missed_actions, 0);
    Episode e = page.episodes[1];
    e.episode = 2;
    e.missed_actions = 5;
    EXPECT_EQ(store->add_episode(e).missed_actions, 5);
    int64_t job = store->create_job({json::object(), 1, 1, "runs/j"}).id;
    store->add_curve_point({job, 1, 0.5, -1, 0.5, json::object()});
    EXPECT_EQ(store->curve(job).size(), 1u);
    EXPECT_EQ(store->latest_scenario()->config, (json{{"a", 1}}));
  }
  // Reopening a migrated store migrates nothing.
  EXPECT_EQ(Store::open(dir.path())->list_episodes({run, 0, 0}).total, 3);
}

// What version 2 of the store added to v1, exactly as shipped (frozen here on purpose).
constexpr const char* kV2Additions = R"sql(
ALTER TABLE episodes ADD COLUMN missed_actions INTEGER NOT NULL DEFAULT 0;
CREATE TABLE training_jobs (id INTEGER PRIMARY KEY AUTOINCREMENT,
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'finished', 'failed', 'cancelled')),
  config_overrides TEXT NOT NULL, epochs INTEGER NOT NULL, seed TEXT NOT NULL, out_dir TEXT NOT NULL, pid INTEGER,
  created_at TEXT NOT NULL, started_at TEXT, ended_at TEXT, error TEXT, checkpoint TEXT);
CREATE TABLE training_curve (job_id INTEGER NOT NULL REFERENCES training_jobs(id), epoch INTEGER NOT NULL,
  coverage REAL NOT NULL, discounted_reward REAL NOT NULL, efficiency REAL NOT NULL, stats TEXT NOT NULL,
  PRIMARY KEY (job_id, epoch));
)sql";

TEST(StoreSchema, MigratesAVersion2StoreKeepingItsJobsAndAddingEvaluations) {
  TestDir dir;
  make_v1_store(dir.path());
  raw_sql(dir.path() / "isac.sqlite",
          std::string(kV2Additions) +
              "PRAGMA user_version = 2;"
              "INSERT INTO training_jobs (state, config_overrides, epochs, seed, out_dir, pid, created_at, started_at) "
              "VALUES ('running', '{\"train\":{\"epochs\":3}}', 3, '9', 'runs/j1', 4242, "
              "'2026-01-01T00:00:00.000Z', '2026-01-01T00:00:01.000Z');"
              "INSERT INTO training_curve VALUES (1, 1, 0.25, -3.5, 0.5, '{\"epoch\":1}');");
  {
    auto store = Store::open(dir.path());
    EXPECT_EQ(raw_int(store->file(), "PRAGMA user_version"), kSchemaVersion);
    const std::optional<TrainingJob> job = store->get_job(1);
    ASSERT_TRUE(job.has_value());
    EXPECT_EQ(job->state, JobState::kRunning);
    EXPECT_EQ(job->seed, 9u);
    EXPECT_EQ(job->pid, 4242);
    EXPECT_EQ(job->config_overrides, (json{{"train", {{"epochs", 3}}}}));
    ASSERT_EQ(store->curve(1).size(), 1u);
    EXPECT_EQ(store->curve(1)[0].discounted_reward, -3.5);
    EXPECT_EQ(store->list_episodes({}).total, 2);
    // The table v3 added works.
    const json request = {{"policy", "greedy"}, {"episodes", 2}};
    const Evaluation created = store->create_evaluation({request, json{{"num_uavs", 3}}});
    EXPECT_EQ(created.id, 1);
    EXPECT_EQ(created.state, JobState::kQueued);
    store->update_evaluation(created.id, {JobState::kRunning, 77, std::nullopt, std::nullopt});
    store->update_evaluation(created.id, {JobState::kFinished, std::nullopt, std::nullopt, json{{"coverage", 0.5}}});
  }
  auto again = Store::open(dir.path());
  const std::optional<Evaluation> evaluation = again->get_evaluation(1);
  ASSERT_TRUE(evaluation.has_value());
  EXPECT_EQ(evaluation->state, JobState::kFinished);
  EXPECT_EQ(evaluation->request["policy"], "greedy");
  EXPECT_EQ(evaluation->pid, 77);
  EXPECT_EQ(evaluation->result, (json{{"coverage", 0.5}}));
  EXPECT_TRUE(evaluation->ended_at.has_value());
}

TEST(StoreSchema, AFailingMigrationLeavesTheVersion2StoreUntouched) {
  TestDir dir;
  make_v1_store(dir.path());
  // A v2 store that already has a table named like v3's: the migration fails.
  raw_sql(dir.path() / "isac.sqlite",
          std::string(kV2Additions) + "CREATE TABLE evaluations (x INTEGER); PRAGMA user_version = 2;");
  const std::string error = open_error(dir.path());
  EXPECT_NE(error.find((dir.path() / "isac.sqlite").string() + ": migrate schema 2 -> 3: "), std::string::npos)
      << error;
  EXPECT_EQ(raw_int(dir.path() / "isac.sqlite", "PRAGMA user_version"), 2);
  EXPECT_EQ(raw_int(dir.path() / "isac.sqlite", "SELECT COUNT(*) FROM episodes"), 2);
}

TEST(StoreSchema, AFailingMigrationLeavesTheVersion1StoreUntouched) {
  TestDir dir;
  // A v1 store that already has a table named like one of v2's: the migration fails half-way.
  make_v1_store(dir.path(), "CREATE TABLE training_curve (x INTEGER);");
  std::string error = open_error(dir.path());
  EXPECT_NE(error.find((dir.path() / "isac.sqlite").string() + ": migrate schema 1 -> 2: "), std::string::npos)
      << error;
  const auto file = dir.path() / "isac.sqlite";
  EXPECT_EQ(raw_int(file, "PRAGMA user_version"), 1);
  // The ALTER TABLE and the training_jobs table made before the failure were rolled back.
  EXPECT_EQ(raw_int(file, "SELECT COUNT(*) FROM sqlite_schema WHERE name = 'training_jobs'"), 0);
  EXPECT_EQ(raw_int(file, "SELECT COUNT(*) FROM pragma_table_info('episodes') WHERE name = 'missed_actions'"), 0);
  EXPECT_EQ(raw_int(file, "SELECT COUNT(*) FROM episodes"), 2);
}

TEST(StoreSchema, RefusesANewerSchemaNamingTheFile) {
  TestDir dir;
  std::filesystem::create_directories(dir.path());
  raw_sql(dir.path() / "isac.sqlite",
          "CREATE TABLE future (x INTEGER); PRAGMA application_id = 1230192963; PRAGMA user_version = 7;");
  EXPECT_EQ(open_error(dir.path()), (dir.path() / "isac.sqlite").string() +
                                        ": schema version 7 is newer than this isac-twin (4); use a newer build or "
                                        "another --data");
  // Refused means untouched.
  EXPECT_EQ(raw_int(dir.path() / "isac.sqlite", "PRAGMA user_version"), 7);
}

TEST(StoreSchema, RefusesAnUnknownSchemaVersion) {
  TestDir dir;
  std::filesystem::create_directories(dir.path());
  raw_sql(dir.path() / "isac.sqlite",
          "CREATE TABLE t (x INTEGER); PRAGMA application_id = 1230192963; PRAGMA user_version = -3;");
  EXPECT_EQ(open_error(dir.path()), (dir.path() / "isac.sqlite").string() +
                                        ": schema version -3 is unknown to this isac-twin (4); use another --data");
}

TEST(StoreSchema, RefusesAnotherApplicationsDatabase) {
  TestDir dir;
  std::filesystem::create_directories(dir.path());
  raw_sql(dir.path() / "isac.sqlite", "CREATE TABLE notes (body TEXT);");
  std::string error = open_error(dir.path());
  EXPECT_EQ(error.rfind((dir.path() / "isac.sqlite").string() + ": an SQLite database but not an isac-twin store", 0),
            0u)
      << error;
}

TEST(StoreSchema, RefusesAFileThatIsNotADatabaseNamingIt) {
  TestDir dir;
  std::filesystem::create_directories(dir.path());
  {
    std::ofstream out(dir.path() / "isac.sqlite");
    for (int i = 0; i < 200; ++i) out << "this is a text file, not an SQLite database\n";
  }
  EXPECT_EQ(open_error(dir.path()), (dir.path() / "isac.sqlite").string() +
                                        ": not an SQLite database (file is not a database); use another --data");
}

TEST(StoreSchema, RefusesADataFolderThatCannotBeCreated) {
  TestDir dir;
  std::filesystem::create_directories(dir.path());
  std::ofstream(dir.path() / "plain-file") << "x";
  std::string error = open_error(dir.path() / "plain-file" / "data");
  EXPECT_EQ(error.rfind((dir.path() / "plain-file" / "data").string() + ": cannot create the data folder: ", 0), 0u)
      << error;
}

}  // namespace
}  // namespace isac::store
