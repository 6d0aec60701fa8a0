// JobRunner with a fake `isac` (tests/jobs/fake_isac.hpp) on a store in a temp folder: jobs
// queue and run one at a time, their curves, epochs, ETA and checkpoints follow the run
// folder's log, a cancel ends the child, a failing child fails the job with its log's tail, a
// restart resumes a job left running (--resume) and starts the queued ones, overrides are
// validated naming the dotted field, children run at a lower priority, and evaluations run,
// refuse paths outside models/ and the data folder, and survive a restart. No wall-clock time
// is asserted: waits only bound a hang.
#include "services/jobs/job_runner.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <sys/resource.h>

#include "services/api/problem.hpp"
#include "services/process/cpu_set.hpp"
#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"
#include "tests/jobs/fake_isac.hpp"
#include "tests/support/eventually.hpp"

namespace isac::jobs {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;

// Polls `done` every 10 ms for up to `limit`; true when it held.
template <class Pred>
bool eventually(Pred done, std::chrono::milliseconds limit = 30s) {
  return isac::test_support::eventually(done, limit, std::chrono::milliseconds(10));
}

// A whole file ("" when missing).
std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The nice value a child of this process gets: ours + 10, at most 19.
int expected_child_nice() { return std::min(19, ::getpriority(PRIO_PROCESS, 0) + 10); }

class JobRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static int counter = 0;
    root = fs::path(::testing::TempDir()) / ("jobs_" + std::to_string(::getpid()) + "_" + std::to_string(++counter));
    fs::remove_all(root);
    fs::create_directories(root / "models");
    data = root / "data";
    store = store::Store::open(data);
  }
  void TearDown() override {
    runner.reset();
    store.reset();
    fs::remove_all(root);
  }

  // A runner with the fake `f` (started).
  JobRunner& start(const testing::FakeIsac& f = {}, std::chrono::milliseconds poll_interval = 10ms,
                   const std::vector<int>& cpus = {}) {
    runner.reset();
    JobRunnerOptions o;
    o.cpus = cpus;
    o.data_dir = data;
    o.isac_program = testing::write_fake_isac((root / "isac").string(), f);
    o.scenario = [] { return sim::read_json_file(std::string(ISAC_CONFIG_DIR) + "/paper.json"); };
    o.checkpoint_folders = {root / "models"};
    o.kill_grace = 5s;
    o.poll_interval = poll_interval;
    runner = std::make_unique<JobRunner>(*store, o);
    runner->set_progress_listener([this](const json& j) {
      std::lock_guard lock(mu);
      events.push_back(j);
    });
    runner->start();
    return *runner;
  }

  // Waits until job `id` is in `state`; returns its view.
  jobs::TrainingView wait_state(int64_t id, const std::string& state, std::chrono::milliseconds limit = 30s) {
    jobs::TrainingView v;
    EXPECT_TRUE(eventually(
        [&] {
          v = runner->training(id);
          return v.state == state;
        },
        limit))
        << "job " << id << " is " << v.state << ", expected " << state << "; log:\n"
        << read_text(runner->job_log(id));
    return v;
  }

  // The ConfigError message of create_training(overrides).
  std::string training_error(const json& overrides) {
    try {
      runner->create_training({overrides, 2, 1});
    } catch (const sim::ConfigError& e) {
      return e.what();
    }
    return "";
  }

  // The ConfigError message of create_evaluation(request).
  std::string evaluation_error(const jobs::EvaluationRequest& request) {
    try {
      runner->create_evaluation(request);
    } catch (const sim::ConfigError& e) {
      return e.what();
    }
    return "";
  }

  fs::path root, data;
  std::unique_ptr<store::Store> store;
  std::unique_ptr<JobRunner> runner;
  std::mutex mu;
  std::vector<json> events;
};

TEST_F(JobRunnerTest, RunsQueuedJobsOneAtATimeWithCurveAndCheckpoint) {
  JobRunner& r = start();
  const json overrides = {{"train", {{"learning_rate", 0.0005}}}};
  const jobs::TrainingView a = r.create_training({overrides, 3, 5});
  const jobs::TrainingView b = r.create_training({json::object(), 2, 6});
  EXPECT_EQ(b.state, "queued");
  bool both_running = false;
  ASSERT_TRUE(eventually([&] {
    // B first: once B runs, A (read after) must have finished, as it did before B started.
    const std::string sb = r.training(b.id).state;
    const std::string sa = r.training(a.id).state;
    both_running = both_running || (sa == "running" && sb == "running");
    if (sb == "running") {
      EXPECT_EQ(sa, "finished");
    }
    return sa == "finished" && sb == "finished";
  })) << read_text(r.job_log(a.id));
  EXPECT_FALSE(both_running);
  const jobs::TrainingView done = r.training(a.id);
  EXPECT_EQ(done.epoch, 3);
  EXPECT_EQ(done.epochs, 3);
  EXPECT_EQ(done.seed, 5u);
  EXPECT_FALSE(done.eta_s);
  EXPECT_FALSE(done.error);
  ASSERT_EQ(done.curve.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(done.curve[i].epoch, i + 1);
    EXPECT_DOUBLE_EQ(done.curve[i].coverage, 0.1 * (i + 1));
    EXPECT_DOUBLE_EQ(done.curve[i].discounted_reward, -(i + 1.5));
    EXPECT_DOUBLE_EQ(done.curve[i].efficiency, 0.25);
  }
  ASSERT_TRUE(done.checkpoint);
  EXPECT_EQ(*done.checkpoint, (r.run_dir(a.id) / "checkpoint.pt").string());
  EXPECT_EQ(read_text(*done.checkpoint), "3\n");
  // The whole stats of each epoch are in the store's curve.
  EXPECT_EQ(store->curve(a.id)[1].stats.value("seconds", 0.0), 0.5);
  // The job's config is the scenario with the overrides merged in.
  const json config = sim::read_json_file((r.job_dir(a.id) / "config.json").string());
  const json paper = sim::read_json_file(std::string(ISAC_CONFIG_DIR) + "/paper.json");
  EXPECT_EQ(config["train"]["learning_rate"], 0.0005);
  EXPECT_EQ(config["episode"], paper["episode"]);
  // How it was started: the config, the run folder, epochs, seed; at a lower priority.
  const std::string log = read_text(r.job_log(a.id));
  EXPECT_NE(log.find("train --config " + (r.job_dir(a.id) / "config.json").string() + " --out " +
                     r.run_dir(a.id).string() + " --epochs 3 --seed 5"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("nice " + std::to_string(expected_child_nice()) + "\n"), std::string::npos) << log;
  // The listener saw the job's JSON as the API answers it, up to finished.
  std::lock_guard lock(mu);
  const auto last_a = std::find_if(events.rbegin(), events.rend(), [&](const json& j) { return j["id"] == a.id; });
  ASSERT_NE(last_a, events.rend());
  EXPECT_EQ((*last_a)["state"], "finished");
  EXPECT_EQ((*last_a)["url"], "/api/v1/training/" + std::to_string(a.id));
  EXPECT_EQ((*last_a)["curve"].size(), 3u);
  EXPECT_EQ(*last_a, jobs::to_json(done));
}

// Epochs that land between two looks of the worker (a slow poll, instant epochs) are each sent
// once, in order, and `finished` once.
TEST_F(JobRunnerTest, JobsRunOnTheCpusGivenAndElseWhereTheTwinRuns) {
  const std::vector<int> mine = process::thread_cpus();
  ASSERT_FALSE(mine.empty());
  for (const std::vector<int>& cpus : {std::vector<int>{mine.back()}, std::vector<int>{}}) {
    JobRunner& r = start({}, 10ms, cpus);
    const jobs::TrainingView a = r.create_training({json::object(), 1, 1});
    wait_state(a.id, "finished");
    const std::string log = read_text(r.job_log(a.id));
    const std::string expected = process::cpu_list_text(cpus.empty() ? mine : cpus);
    EXPECT_NE(log.find("Cpus_allowed_list:\t" + expected + "\n"), std::string::npos) << log;
  }
}

TEST_F(JobRunnerTest, ProgressCarriesEveryEpochOnceAndFinishedOnce) {
  testing::FakeIsac f;
  f.sleep_s = 0.01;
  JobRunner& r = start(f, 150ms);
  const int64_t id = r.create_training({json::object(), 12, 1}).id;
  wait_state(id, "finished");
  // The last notification follows the state change (same worker turn): wait for it.
  ASSERT_TRUE(eventually([&] {
    std::lock_guard lock(mu);
    return !events.empty() && events.back()["state"] == "finished";
  }));
  std::lock_guard lock(mu);
  std::vector<int64_t> running;
  int finished = 0;
  int64_t finished_epoch = -1;
  for (const json& e : events) {
    if (e["id"] != id) continue;
    if (e["state"] == "running" && e["epoch"].get<int64_t>() > 0) {
      running.push_back(e["epoch"].get<int64_t>());
      EXPECT_EQ(e["curve"].size(), static_cast<size_t>(running.back())) << e.dump();
    }
    if (e["state"] == "finished") {
      ++finished;
      finished_epoch = e["epoch"].get<int64_t>();
    }
  }
  EXPECT_EQ(finished, 1);
  EXPECT_EQ(finished_epoch, 12);
  // 1, 2, ..., 11 and 12 (12 either running or only in the finished event).
  std::vector<int64_t> expected;
  for (int64_t e = 1; e <= 12; ++e) expected.push_back(e);
  if (!running.empty() && running.back() != 12) running.push_back(12);
  EXPECT_EQ(running, expected);
}

TEST_F(JobRunnerTest, EpochEtaAndMetricsWhileRunningThenCancel) {
  testing::FakeIsac f;
  f.stall_after = 2;
  f.epoch_s = 0.5;
  JobRunner& r = start(f);
  const int64_t id = r.create_training({json::object(), 6, 1}).id;
  const int64_t queued = r.create_training({json::object(), 2, 1}).id;
  ASSERT_TRUE(eventually([&] { return r.training(id).epoch == 2; })) << read_text(r.job_log(id));
  jobs::TrainingView v = r.training(id);
  EXPECT_EQ(v.state, "running");
  ASSERT_TRUE(v.eta_s);
  EXPECT_DOUBLE_EQ(*v.eta_s, 0.5 * 4);  // mean epoch time so far x epochs left
  EXPECT_EQ(v.curve.size(), 2u);
  ASSERT_TRUE(eventually([&] { return r.job_metrics().running_epoch == 2; }));
  const jobs::JobMetrics m = r.job_metrics();
  EXPECT_EQ(m.running_coverage, 0.2);
  ASSERT_EQ(m.training_by_state.size(), 5u);
  EXPECT_EQ(m.training_by_state[0], (std::pair<std::string, uint64_t>{"queued", 1}));
  EXPECT_EQ(m.training_by_state[1], (std::pair<std::string, uint64_t>{"running", 1}));

  // A queued job is cancelled at once; the running one gets SIGTERM.
  EXPECT_EQ(r.cancel_training(queued).state, "cancelled");
  v = r.cancel_training(id);
  EXPECT_EQ(v.state, "cancelled");
  EXPECT_TRUE(v.ended_at);
  EXPECT_EQ(store->get_job(id)->state, store::JobState::kCancelled);
  ASSERT_TRUE(eventually([&] { return read_text(r.job_log(id)).find("fake isac: terminated") != std::string::npos; }))
      << read_text(r.job_log(id));
  EXPECT_FALSE(r.training(id).eta_s);
  EXPECT_THROW(r.cancel_training(id), jobs::JobConflict);
  EXPECT_THROW(r.cancel_training(queued), jobs::JobConflict);
  EXPECT_THROW(r.cancel_training(999), jobs::JobNotFound);
  EXPECT_THROW(r.training(999), jobs::JobNotFound);
  EXPECT_FALSE(fs::exists(r.run_dir(queued)));
  EXPECT_EQ(r.job_metrics().training_by_state[4], (std::pair<std::string, uint64_t>{"cancelled", 2}));
}

TEST_F(JobRunnerTest, CancelRightAfterACheckpointAppearedCancelsAndKeepsTheCheckpoint) {
  // The runner reads a job's progress on its ticks (an hour apart here, so it has not seen
  // any): the cancel reads the last progress itself, which records the checkpoint that just
  // appeared. That update of a running job used to come after the job was marked cancelled,
  // which refused it, and the cancel (DELETE /api/v1/training/ID) failed with 500.
  testing::FakeIsac f;
  f.stall_after = 2;
  JobRunner& r = start(f, std::chrono::hours(1));
  const int64_t id = r.create_training({json::object(), 6, 1}).id;
  const fs::path progress = r.run_dir(id) / "log.jsonl";
  ASSERT_TRUE(eventually([&] {
    const std::string text = read_text(progress);
    return std::count(text.begin(), text.end(), '\n') >= 2;
  })) << r.training(id).state
      << "\n"
      << read_text(r.job_log(id)) << "\n"
      << read_text(progress);
  EXPECT_FALSE(store->get_job(id)->checkpoint);  // not seen by a tick yet
  const jobs::TrainingView v = r.cancel_training(id);
  EXPECT_EQ(v.state, "cancelled");
  EXPECT_EQ(v.epoch, 2);
  EXPECT_EQ(store->get_job(id)->state, store::JobState::kCancelled);
  ASSERT_TRUE(store->get_job(id)->checkpoint);
  EXPECT_EQ(*store->get_job(id)->checkpoint, (r.run_dir(id) / "checkpoint.pt").string());
}

TEST_F(JobRunnerTest, AFailingChildFailsTheJobWithItsLogTail) {
  testing::FakeIsac f;
  f.fail_at = 2;
  JobRunner& r = start(f);
  const int64_t id = r.create_training({json::object(), 4, 1}).id;
  const jobs::TrainingView v = wait_state(id, "failed");
  ASSERT_TRUE(v.error);
  EXPECT_NE(v.error->find("isac train exited with status 3"), std::string::npos) << *v.error;
  EXPECT_NE(v.error->find("fake isac: boom at epoch 2"), std::string::npos) << *v.error;
  EXPECT_EQ(v.curve.size(), 1u);
  EXPECT_TRUE(v.ended_at);
}

TEST_F(JobRunnerTest, ARestartResumesTheRunningJobFromItsCheckpointAndStartsTheQueuedOne) {
  testing::FakeIsac f;
  f.stall_after = 2;
  JobRunner& first = start(f);
  const int64_t a = first.create_training({json::object(), 4, 1}).id;
  const int64_t b = first.create_training({json::object(), 2, 1}).id;
  ASSERT_TRUE(eventually([&] { return first.training(a).epoch == 2; })) << read_text(first.job_log(a));
  first.stop();  // the twin's clean stop: the child ends, the job stays running in the store
  EXPECT_EQ(store->get_job(a)->state, store::JobState::kRunning);
  EXPECT_EQ(store->get_job(b)->state, store::JobState::kQueued);
  EXPECT_NE(read_text(first.job_log(a)).find("fake isac: terminated"), std::string::npos);

  JobRunner& again = start(f);
  const jobs::TrainingView va = wait_state(a, "finished");
  const jobs::TrainingView vb = wait_state(b, "finished");
  const std::string log = read_text(again.job_log(a));
  EXPECT_NE(log.find("isac-twin: resuming job " + std::to_string(a) + ": "), std::string::npos) << log;
  EXPECT_NE(log.find("train --resume " + again.run_dir(a).string() + " --epochs 4"), std::string::npos) << log;
  EXPECT_NE(log.find("fake isac: resumed from epoch 2"), std::string::npos) << log;
  ASSERT_EQ(va.curve.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(va.curve[i].epoch, i + 1);
  EXPECT_EQ(vb.curve.size(), 2u);
  EXPECT_EQ(read_text(again.job_log(b)).find("--resume"), std::string::npos);
}

TEST_F(JobRunnerTest, AChildLeftRunningByAKilledTwinIsEndedBeforeTheResume) {
  JobRunner& r = start();
  r.stop();
  // A job the store says is running, whose child (a process naming its run folder) outlived the twin.
  const int64_t id = store->create_job({json::object(), 2, 1, (data / "jobs").string()}).id;
  fs::create_directories(r.run_dir(id));
  std::ofstream(r.job_dir(id) / "config.json") << sim::read_json_file(std::string(ISAC_CONFIG_DIR) + "/paper.json");
  const pid_t orphan = ::fork();
  ASSERT_GE(orphan, 0);
  if (orphan == 0) {
    // A group of its own, as the runner's children have (so ending the group ends its sleep).
    ::setpgid(0, 0);
    const std::string run = r.run_dir(id).string();
    ::execl("/bin/sh", "sh", "-c", "sleep 300; exit 0", run.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ASSERT_TRUE(eventually([&] {
    std::ifstream in("/proc/" + std::to_string(orphan) + "/cmdline");
    std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return cmd.find(r.run_dir(id).string()) != std::string::npos;
  }));
  store->update_job_state(id, {store::JobState::kRunning, orphan, std::nullopt, std::nullopt});
  std::thread reaper([orphan] { ::waitpid(orphan, nullptr, 0); });  // the orphan is our child here
  JobRunner& again = start();
  reaper.join();  // ended by start()
  const jobs::TrainingView v = wait_state(id, "finished");
  EXPECT_EQ(v.curve.size(), 2u);
  EXPECT_NE(read_text(again.job_log(id)).find("isac-twin: starting job"), std::string::npos);
}

TEST_F(JobRunnerTest, OverridesAreValidatedNamingTheDottedField) {
  start();
  const std::string bad_rate = training_error({{"train", {{"learning_rate", -1}}}});
  EXPECT_EQ(api::bad_field_problem(bad_rate).field, "config.train.learning_rate") << bad_rate;
  EXPECT_NE(api::bad_field_problem(bad_rate).allowed, "") << bad_rate;
  const std::string unknown = training_error({{"nope", 1}});
  EXPECT_EQ(api::bad_field_problem(unknown).field, "config.nope") << unknown;
  const std::string type = training_error({{"episode", {{"max_steps", "ten"}}}});
  EXPECT_EQ(api::bad_field_problem(type).field, "config.episode.max_steps") << type;
  const std::string deep = training_error({{"train", {{"optimizer", "sgd-ish"}}}});
  EXPECT_EQ(api::bad_field_problem(deep).field, "config.train.optimizer") << deep;
  EXPECT_TRUE(runner->list_training().empty());
  EXPECT_TRUE(store->list_jobs().empty());
}

TEST_F(JobRunnerTest, EvaluationsRunAsIsacEvalAndSurviveARestart) {
  JobRunner& r = start();
  jobs::EvaluationRequest request;
  request.policy = "greedy";
  request.episodes = 3;
  request.seed = 9;
  const int64_t id = r.create_evaluation(request).id;
  jobs::EvaluationView v;
  ASSERT_TRUE(eventually([&] {
    v = r.evaluation(id);
    return v.state == "finished" || v.state == "failed";
  })) << read_text(r.evaluation_dir(id) / "log.txt");
  ASSERT_EQ(v.state, "finished") << v.error.value_or("");
  ASSERT_TRUE(v.result);
  EXPECT_EQ(*v.result, (json{{"policy", "greedy"}, {"episodes", 3}, {"seed", 9}, {"coverage_mean", 0.5}}));
  const std::string log = read_text(r.evaluation_dir(id) / "log.txt");
  EXPECT_NE(log.find("eval --policy greedy --episodes 3 --seed 9 --json --config " +
                     (r.evaluation_dir(id) / "config.json").string()),
            std::string::npos)
      << log;
  EXPECT_EQ(log.find("--comm"), std::string::npos) << "a scripted policy takes no --comm";
  EXPECT_NE(log.find("nice " + std::to_string(expected_child_nice()) + "\n"), std::string::npos) << log;

  // A checkpoint in models/ runs with its comm and power; a failing eval fails with its log.
  std::ofstream(root / "models" / "a.pt") << "weights";
  std::ofstream(root / "models" / "bad.pt") << "weights";
  jobs::EvaluationRequest learned;
  learned.policy = (root / "models" / "a.pt").string();
  learned.comm = "none";
  learned.power = "max";
  const jobs::EvaluationView accepted = r.create_evaluation(learned);
  EXPECT_EQ(accepted.request.policy, fs::canonical(root / "models" / "a.pt").string());
  learned.policy = (root / "models" / "bad.pt").string();
  const int64_t bad = r.create_evaluation(learned).id;
  ASSERT_TRUE(eventually([&] { return r.evaluation(bad).state == "failed"; }));
  EXPECT_EQ(r.evaluation(accepted.id).state, "finished");
  const std::string learned_log = read_text(r.evaluation_dir(accepted.id) / "log.txt");
  EXPECT_NE(learned_log.find("--comm none --power max"), std::string::npos) << learned_log;
  EXPECT_NE(r.evaluation(bad).error.value_or("").find("isac eval exited with status 4"), std::string::npos);
  EXPECT_NE(r.evaluation(bad).error.value_or("").find("not a checkpoint"), std::string::npos);

  JobRunner& again = start();
  EXPECT_EQ(again.evaluation(id).result, v.result);
  EXPECT_EQ(again.evaluation(bad).state, "failed");
  EXPECT_THROW(again.evaluation(99), jobs::JobNotFound);
}

TEST_F(JobRunnerTest, EvaluationPoliciesOutsideModelsAndTheDataFolderAreRefused) {
  start();
  const auto field = [&](const jobs::EvaluationRequest& request) {
    const std::string message = evaluation_error(request);
    EXPECT_NE(message, "");
    return api::bad_field_problem(message).field;
  };
  jobs::EvaluationRequest r;
  for (const std::string& policy :
       {std::string("../x.pt"), std::string("/etc/passwd"), (root / "models" / ".." / "data" / "x.pt").string(),
        (root / "models" / "missing.pt").string(), (root / "elsewhere.pt").string()}) {
    r.policy = policy;
    EXPECT_EQ(field(r), "policy") << policy;
  }
  std::ofstream(root / "elsewhere.pt") << "w";
  fs::create_symlink(root / "elsewhere.pt", root / "models" / "link.pt");
  r.policy = (root / "models" / "link.pt").string();
  EXPECT_EQ(field(r), "policy") << "a link out of models/ is outside it";
  r.policy = "lawnmower";
  r.comm = "none";
  EXPECT_EQ(field(r), "comm");
  r.comm = "channel";
  r.power = "max";
  EXPECT_EQ(field(r), "power");
  EXPECT_TRUE(store->list_evaluations().empty());
  // A checkpoint the store's folder holds is fine.
  fs::create_directories(data / "jobs" / "1" / "run");
  std::ofstream(data / "jobs" / "1" / "run" / "checkpoint.pt") << "w";
  r.power = "learned";
  r.policy = (data / "jobs" / "1" / "run" / "checkpoint.pt").string();
  EXPECT_EQ(evaluation_error(r), "");
}

TEST(DefaultIsacProgram, IsIsacBinWhenSet) {
  ::setenv("ISAC_BIN", "/opt/isac/bin/isac", 1);
  EXPECT_EQ(default_isac_program(), "/opt/isac/bin/isac");
  ::unsetenv("ISAC_BIN");
  EXPECT_NE(default_isac_program(), "");
}

}  // namespace
}  // namespace isac::jobs
