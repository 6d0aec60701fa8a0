// The store's operations on a fresh data folder: round trips of every record through the
// database (reopened, so nothing is only in memory), uint64 run ids above 2^63, pagination with
// a total, CSV, the job state machine, and the errors for unknown and duplicate records.
#include "services/store/store.hpp"

#include <limits>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/store/store_test_dir.hpp"

namespace isac::store {
namespace {

using nlohmann::json;
using test::TestDir;

// An episode of `run_id` whose every field differs from the others' and from the defaults.
Episode make_episode(uint64_t run_id, int64_t index) {
  Episode e;
  e.run_id = run_id;
  e.episode = index;
  e.seed = 1000 + static_cast<uint64_t>(index);
  double x = static_cast<double>(index);
  e.result = sim::EpisodeResult{0.1 + x / 100,
                                0.2 / 3 + x,
                                -1.0 / 3 - x,
                                -2.5 - x,
                                -30.125 - x,
                                0.7 + x / 1000,
                                11 + index,
                                7 + index,
                                2 + index,
                                2,
                                40 + static_cast<int>(index)};
  e.missed_actions = 3 * index;
  return e;
}

TEST(Store, OpenCreatesTheFolderAndAWalDatabase) {
  TestDir dir;
  auto store = Store::open(dir.path() / "nested");
  EXPECT_EQ(store->file(), dir.path() / "nested" / "isac.sqlite");
  EXPECT_TRUE(std::filesystem::exists(store->file()));
  store->begin_run(1, 2, "x", json::object());
  // WAL mode keeps the -wal file beside the database while a connection is open.
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "nested" / "isac.sqlite-wal"));
}

TEST(Store, RunRoundTripWithUint64IdsAboveTwoToThe63) {
  TestDir dir;
  const uint64_t big = std::numeric_limits<uint64_t>::max(), above = (uint64_t{1} << 63) + 1;
  json config{{"sim", {{"num_uavs", 3}}}, {"name", "paper"}};
  {
    auto store = Store::open(dir.path());
    store::Run r = store->begin_run(big, above, "first", config);
    EXPECT_EQ(r.id, big);
    EXPECT_EQ(r.seed, above);
    EXPECT_FALSE(r.started_at.empty());
    EXPECT_FALSE(r.ended_at);
    store->begin_run(above, 5, "second", json::object());
    store->begin_run(1, 6, "third", json::object());
    store::Run ended = store->end_run(big);
    ASSERT_TRUE(ended.ended_at);
    EXPECT_GE(*ended.ended_at, ended.started_at);
  }
  auto store = Store::open(dir.path());
  std::vector<store::Run> runs = store->list_runs();
  ASSERT_EQ(runs.size(), 3u);
  // Newest first.
  EXPECT_EQ(runs[0].id, 1u);
  EXPECT_EQ(runs[1].id, above);
  EXPECT_EQ(runs[2].id, big);
  EXPECT_EQ(runs[2].seed, above);
  EXPECT_EQ(runs[2].label, "first");
  EXPECT_EQ(runs[2].config, config);
  EXPECT_TRUE(runs[2].ended_at);
  EXPECT_FALSE(runs[1].ended_at);
  EXPECT_EQ(store->list_runs(1, 1).at(0).id, above);
  ASSERT_TRUE(store->get_run(above));
  EXPECT_FALSE(store->get_run(above + 1));
  EXPECT_THROW(store->begin_run(big, 0, "again", json::object()), StoreConflict);
  EXPECT_THROW(store->end_run(big), StoreConflict);
  EXPECT_THROW(store->end_run(2), StoreNotFound);
}

TEST(Store, RunsLeftOpenAreClosedAsAbortedAtTheirLastEpisode) {
  TestDir dir;
  std::string last_of_killed;
  {
    auto store = Store::open(dir.path());
    store->begin_run(1, 1, "ended", json::object());
    store->add_episode(make_episode(1, 0));
    store->end_run(1);
    store->begin_run(2, 1, "killed with episodes", json::object());
    store->add_episode(make_episode(2, 0));
    last_of_killed = store->add_episode(make_episode(2, 1)).finished_at;
    store->begin_run(3, 1, "killed before an episode", json::object());
  }
  auto store = Store::open(dir.path());
  const std::vector<store::Run> closed = store->close_abandoned_runs();
  ASSERT_EQ(closed.size(), 2u);
  const store::Run two = *store->get_run(2), three = *store->get_run(3), one = *store->get_run(1);
  EXPECT_TRUE(two.aborted);
  EXPECT_EQ(two.ended_at, last_of_killed);
  EXPECT_TRUE(three.aborted);
  EXPECT_EQ(three.ended_at, three.started_at);
  EXPECT_FALSE(one.aborted);
  EXPECT_TRUE(one.ended_at);
  // Nothing is left to close; a later run is not touched by an earlier close.
  EXPECT_TRUE(store->close_abandoned_runs().empty());
  store->begin_run(4, 1, "now", json::object());
  EXPECT_FALSE(store->get_run(4)->ended_at);
  EXPECT_FALSE(store->get_run(4)->aborted);
}

TEST(Store, EpisodeRoundTripKeepsEveryField) {
  TestDir dir;
  const uint64_t run = std::numeric_limits<uint64_t>::max() - 1;
  Episode stored;
  {
    auto store = Store::open(dir.path());
    store->begin_run(run, 1, "r", json::object());
    stored = store->add_episode(make_episode(run, 3));
    EXPECT_FALSE(stored.finished_at.empty());
  }
  auto store = Store::open(dir.path());
  EpisodePage page = store->list_episodes({run, 0, 0});
  ASSERT_EQ(page.episodes.size(), 1u);
  EXPECT_EQ(page.total, 1);
  Episode expected = make_episode(run, 3);
  expected.finished_at = stored.finished_at;
  // Doubles come back bit-exact, every count and the uint64 run id too.
  EXPECT_EQ(json(page.episodes[0]).dump(), json(expected).dump());
  EXPECT_EQ(store->get_run(run)->episodes, 1);
  EXPECT_THROW(store->add_episode(make_episode(run, 3)), StoreConflict);
  EXPECT_THROW(store->add_episode(make_episode(run + 1, 0)), StoreNotFound);
}

TEST(Store, ListEpisodesPagesWithATotal) {
  TestDir dir;
  auto store = Store::open(dir.path());
  store->begin_run(10, 0, "a", json::object());
  store->begin_run(20, 0, "b", json::object());
  for (int64_t i = 0; i < 25; ++i) store->add_episode(make_episode(10, i));
  for (int64_t i = 0; i < 5; ++i) store->add_episode(make_episode(20, i));

  EpisodePage page = store->list_episodes({10, 10, 20});
  EXPECT_EQ(page.total, 25);
  ASSERT_EQ(page.episodes.size(), 5u);
  EXPECT_EQ(page.episodes.front().episode, 20);
  EXPECT_EQ(page.episodes.back().episode, 24);

  EXPECT_EQ(store->list_episodes({10, 10, 30}).episodes.size(), 0u);
  EXPECT_EQ(store->list_episodes({10, 10, 30}).total, 25);

  // All runs: the newest run's episodes first, in episode order.
  EpisodePage all = store->list_episodes({std::nullopt, 7, 0});
  EXPECT_EQ(all.total, 30);
  ASSERT_EQ(all.episodes.size(), 7u);
  EXPECT_EQ(all.episodes[0].run_id, 20u);
  EXPECT_EQ(all.episodes[4].episode, 4);
  EXPECT_EQ(all.episodes[5].run_id, 10u);
  EXPECT_EQ(all.episodes[5].episode, 0);
  EXPECT_EQ(store->list_episodes({30, 0, 0}).total, 0);
}

TEST(Store, EpisodesCsvHasAHeaderAndOneExactLinePerEpisode) {
  TestDir dir;
  auto store = Store::open(dir.path());
  const uint64_t run = (uint64_t{1} << 63) + 7;
  store->begin_run(run, 0, "a", json::object());
  store->begin_run(5, 0, "b", json::object());
  Episode e0 = store->add_episode(make_episode(run, 0));
  store->add_episode(make_episode(run, 1));
  store->add_episode(make_episode(5, 0));
  std::string csv = store->episodes_csv(run);
  std::istringstream in(csv);
  std::string header, line0, line1, extra;
  std::getline(in, header);
  std::getline(in, line0);
  std::getline(in, line1);
  EXPECT_FALSE(std::getline(in, extra));
  EXPECT_EQ(header,
            "run_id,episode,seed,coverage,instant_coverage_mean,discounted_reward,total_reward,total_reward_db_sum,"
            "efficiency,transmitted,decoded,detected,lost,steps,missed_actions,finished_at");
  // Shortest round-trip doubles: 0.2/3 and -1/3 keep all their digits.
  EXPECT_EQ(line0,
            "9223372036854775815,0,1000,0.1,0.06666666666666667,-0.3333333333333333,-2.5,-30.125,0.7,11,7,2,2,"
            "40,0," +
                e0.finished_at);
  EXPECT_EQ(line1.substr(0, 22), "9223372036854775815,1,");
  // Without a run: every episode.
  std::string all = store->episodes_csv();
  EXPECT_EQ(std::count(all.begin(), all.end(), '\n'), 4);
}

TEST(Store, JobsFollowTheirStateMachineAndKeepEveryField) {
  TestDir dir;
  int64_t id = 0;
  {
    auto store = Store::open(dir.path());
    TrainingJob queued = store->create_job({json{{"lr", 0.0005}}, 12, std::numeric_limits<uint64_t>::max(), "runs/j"});
    id = queued.id;
    EXPECT_EQ(queued.state, JobState::kQueued);
    EXPECT_FALSE(queued.created_at.empty());
    EXPECT_FALSE(queued.started_at);
    TrainingJob running = store->update_job_state(id, {JobState::kRunning, 4242, std::nullopt, std::nullopt});
    EXPECT_EQ(running.pid, 4242);
    ASSERT_TRUE(running.started_at);
    TrainingJob again = store->update_job_state(id, {JobState::kRunning, std::nullopt, std::nullopt, "runs/j/a.pt"});
    EXPECT_EQ(again.pid, 4242);
    EXPECT_EQ(again.started_at, running.started_at);
    EXPECT_EQ(again.checkpoint, "runs/j/a.pt");
    TrainingJob failed = store->update_job_state(id, {JobState::kFailed, std::nullopt, "exit 3", std::nullopt});
    EXPECT_TRUE(failed.ended_at);
    store->create_job({json::object(), 1, 2, "runs/k"});
  }
  auto store = Store::open(dir.path());
  std::vector<TrainingJob> jobs = store->list_jobs();
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[1].id, id);
  const TrainingJob& j = jobs[1];
  EXPECT_EQ(j.state, JobState::kFailed);
  EXPECT_EQ(j.config_overrides, (json{{"lr", 0.0005}}));
  EXPECT_EQ(j.epochs, 12);
  EXPECT_EQ(j.seed, std::numeric_limits<uint64_t>::max());
  EXPECT_EQ(j.out_dir, "runs/j");
  EXPECT_EQ(j.pid, 4242);
  EXPECT_EQ(j.error, "exit 3");
  EXPECT_EQ(j.checkpoint, "runs/j/a.pt");
  EXPECT_EQ(json(*store->get_job(id)), json(j));
  EXPECT_FALSE(store->get_job(99));
  // A terminal job changes no more; a queued job cannot finish without running.
  try {
    store->update_job_state(id, {JobState::kRunning, std::nullopt, std::nullopt, std::nullopt});
    FAIL() << "a failed job started again";
  } catch (const StoreConflict& e) {
    EXPECT_NE(std::string(e.what()).find("job " + std::to_string(id) + " is failed: cannot become running"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(store->update_job_state(jobs[0].id, {JobState::kFinished, std::nullopt, std::nullopt, std::nullopt}),
               StoreConflict);
  EXPECT_EQ(store->update_job_state(jobs[0].id, {JobState::kCancelled, std::nullopt, std::nullopt, std::nullopt}).state,
            JobState::kCancelled);
  EXPECT_THROW(store->update_job_state(99, {JobState::kRunning, std::nullopt, std::nullopt, std::nullopt}),
               StoreNotFound);
}

TEST(Store, CurvePointsRoundTripInEpochOrder) {
  TestDir dir;
  int64_t job = 0;
  {
    auto store = Store::open(dir.path());
    job = store->create_job({json::object(), 3, 1, "runs/c"}).id;
    store->add_curve_point({job, 2, 0.6, -1.5, 0.9, json{{"epoch", 2}, {"total_loss", 0.25}}});
    store->add_curve_point({job, 1, 0.5, -2.0 / 3, 0.8, json{{"epoch", 1}, {"total_loss", 0.5}}});
  }
  auto store = Store::open(dir.path());
  std::vector<TrainingCurvePoint> curve = store->curve(job);
  ASSERT_EQ(curve.size(), 2u);
  EXPECT_EQ(curve[0].epoch, 1);
  EXPECT_EQ(json(curve[0]),
            json(TrainingCurvePoint{job, 1, 0.5, -2.0 / 3, 0.8, json{{"epoch", 1}, {"total_loss", 0.5}}}));
  EXPECT_EQ(curve[1].stats["total_loss"], 0.25);
  EXPECT_TRUE(store->curve(job + 1).empty());
  EXPECT_THROW(store->add_curve_point({job, 1, 0, 0, 0, json::object()}), StoreConflict);
  EXPECT_THROW(store->add_curve_point({job + 1, 1, 0, 0, 0, json::object()}), StoreNotFound);
}

TEST(Store, ScenarioChangesRoundTripNewestFirst) {
  TestDir dir;
  {
    auto store = Store::open(dir.path());
    EXPECT_FALSE(store->latest_scenario());
    store->record_scenario_change(json{{"num_uavs", 3}}, "startup");
    ScenarioChange second = store->record_scenario_change(json{{"num_uavs", 4}}, "api");
    EXPECT_EQ(second.id, 2);
    EXPECT_FALSE(second.at.empty());
  }
  auto store = Store::open(dir.path());
  ASSERT_TRUE(store->latest_scenario());
  EXPECT_EQ(store->latest_scenario()->config, (json{{"num_uavs", 4}}));
  EXPECT_EQ(store->latest_scenario()->source, "api");
  std::vector<ScenarioChange> changes = store->list_changes();
  ASSERT_EQ(changes.size(), 2u);
  EXPECT_EQ(changes[1].source, "startup");
  EXPECT_EQ(changes[1].config, (json{{"num_uavs", 3}}));
  EXPECT_EQ(store->list_changes(1).size(), 1u);
}

TEST(Store, PolicyActivationsRoundTripTheNewestWithUint64RunIds) {
  TestDir dir;
  {
    auto store = Store::open(dir.path());
    EXPECT_FALSE(store->latest_policy_activation());
    store->record_policy_activation({0, "", "models/a.pt", "/m/a.pt", std::string(64, 'a'), 7, 1});
    const PolicyActivation second = store->record_policy_activation(
        {0, "", "jobs/3", "/d/jobs/3/run/checkpoint.pt", std::string(64, 'b'), 18446744073709551615ULL, 4});
    EXPECT_EQ(second.id, 2);
    EXPECT_FALSE(second.at.empty());
  }
  auto store = Store::open(dir.path());
  const auto latest = store->latest_policy_activation();
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest->checkpoint, "jobs/3");
  EXPECT_EQ(latest->path, "/d/jobs/3/run/checkpoint.pt");
  EXPECT_EQ(latest->sha256, std::string(64, 'b'));
  EXPECT_EQ(latest->run_id, 18446744073709551615ULL);
  EXPECT_EQ(latest->from_episode, 4);
}

}  // namespace
}  // namespace isac::store
