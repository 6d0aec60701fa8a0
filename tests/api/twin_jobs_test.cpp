// Training and evaluation jobs end to end: a real isac-twin --http (paused, no agents needed)
// running the real `isac train` and `isac eval` (found in the build tree beside it). A small job
// is watched to finished and its checkpoint exists; a long one is cancelled by DELETE and its
// child ends; a third runs while the twin is SIGKILLed (its child ends with it), and after a
// restart on the same --data it is resumed from its checkpoint (`isac train --resume` in its
// log) and finishes with every epoch in its curve once; evaluations (a scripted policy, and the
// small job's checkpoint) return isac eval's JSON.
// No wall-clock time is asserted: waits only bound a hang.
#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "tests/api/twin_http_util.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
namespace tt = isac::twin::testing;
using tt::eventually;
using tt::wait_for_http_port;

// Whether a process whose command line contains `needle` runs (zombies do not count).
bool process_runs_with(const std::string& needle) {
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmd = tt::read_file(e.path() / "cmdline");
    std::replace(cmd.begin(), cmd.end(), '\0', ' ');
    const std::string stat = tt::read_file(e.path() / "stat");
    const size_t paren = stat.rfind(')');
    const bool zombie = paren != std::string::npos && stat.size() > paren + 2 && stat[paren + 2] == 'Z';
    if (!zombie && cmd.find(needle) != std::string::npos) return true;
  }
  return false;
}

// The JSON body of GET `path` (null when the request failed or was not 200).
json get_json(httplib::Client& client, const std::string& path) {
  auto r = client.Get(path.c_str());
  if (!r || r->status != 200) return nullptr;
  return json::parse(r->body);
}

// POSTs `body`; returns the answer's JSON (null unless `status`).
json post_json(httplib::Client& client, const std::string& path, const json& body, int status = 202) {
  auto r = client.Post(path.c_str(), body.dump(), "application/json");
  EXPECT_TRUE(r) << path;
  if (!r) return nullptr;
  EXPECT_EQ(r->status, status) << r->body;
  return r->status == status ? json::parse(r->body) : json(nullptr);
}

// Overrides of the paper scenario for a short training: `steps` per episode, `episodes` per epoch.
json small_training(int steps, int episodes) {
  return {{"episode", {{"max_steps", steps}}}, {"train", {{"episodes_per_epoch", episodes}, {"batch_episodes", 5}}}};
}

TEST(TwinJobsTest, TrainFinishCancelAndResumeAfterAKilledTwinWithTheRealIsac) {
  ::unsetenv("ISAC_BIN");  // the twin finds the isac of its own build tree
  const std::string data = tt::temp_path("data");
  const std::vector<std::string> twin_args = {"--config", tt::paper_config_path(),
                                              "--domain", std::to_string(tt::random_domain()),
                                              "--http",   "127.0.0.1:0",
                                              "--paused", "--join-timeout-ms",
                                              "600000",   "--data",
                                              data};
  auto twin = tt::start_twin(twin_args);
  int port = wait_for_http_port(*twin);
  ASSERT_NE(port, 0) << twin->err();
  auto client = std::make_unique<httplib::Client>("127.0.0.1", port);

  // A small job, watched to finished.
  const json small = post_json(*client, "/api/v1/training", {{"config", small_training(10, 5)}, {"epochs", 3}});
  ASSERT_TRUE(small.is_object());
  const std::string small_url = small["url"];
  json now;
  ASSERT_TRUE(eventually([&] {
    now = get_json(*client, small_url);
    return now.is_object() && (now["state"] == "finished" || now["state"] == "failed");
  })) << now.dump();
  ASSERT_EQ(now["state"], "finished") << now.dump() << tt::read_file(data + "/jobs/1/log.txt");
  EXPECT_EQ(now["epoch"], 3);
  EXPECT_EQ(now["curve"].size(), 3u);
  ASSERT_TRUE(now["checkpoint"].is_string());
  EXPECT_TRUE(fs::is_regular_file(now["checkpoint"].get<std::string>()));
  EXPECT_GT(fs::file_size(now["checkpoint"].get<std::string>()), 0u);
  const std::string small_checkpoint = now["checkpoint"];

  // A long job, cancelled while it runs: its child ends.
  const json long_job =
      post_json(*client, "/api/v1/training", {{"config", small_training(50, 20)}, {"epochs", 100000}});
  ASSERT_TRUE(long_job.is_object());
  const std::string long_url = long_job["url"];
  const std::string long_run = data + "/jobs/" + long_job["id"].dump() + "/run";
  ASSERT_TRUE(eventually([&] {
    now = get_json(*client, long_url);
    return now.is_object() && now["epoch"].get<int>() >= 1;
  })) << now.dump();
  EXPECT_EQ(now["state"], "running");
  EXPECT_TRUE(now["eta_s"].is_number()) << now.dump();
  EXPECT_TRUE(process_runs_with(long_run));
  auto deleted = client->Delete(long_url.c_str());
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 200) << deleted->body;
  EXPECT_EQ(json::parse(deleted->body)["state"], "cancelled");
  EXPECT_TRUE(eventually([&] { return !process_runs_with(long_run); })) << "the cancelled child still runs";

  // An evaluation of the scripted greedy swarm: isac eval's JSON.
  const json evaluation =
      post_json(*client, "/api/v1/evaluations", {{"policy", "greedy"}, {"episodes", 2}, {"seed", 3}});
  ASSERT_TRUE(evaluation.is_object());
  ASSERT_TRUE(eventually([&] {
    now = get_json(*client, evaluation["url"]);
    return now.is_object() && (now["state"] == "finished" || now["state"] == "failed");
  })) << now.dump();
  ASSERT_EQ(now["state"], "finished") << now.dump();
  EXPECT_EQ(now["result"]["policy"], "greedy");
  EXPECT_EQ(now["result"]["episodes"], 2);
  // The small job's checkpoint (in the data folder) evaluated as a learned policy.
  const json learned = post_json(*client, "/api/v1/evaluations",
                                 {{"policy", small_checkpoint}, {"episodes", 1}, {"comm", "none"}, {"power", "max"}});
  ASSERT_TRUE(learned.is_object());
  ASSERT_TRUE(eventually([&] {
    now = get_json(*client, learned["url"]);
    return now.is_object() && (now["state"] == "finished" || now["state"] == "failed");
  })) << now.dump();
  ASSERT_EQ(now["state"], "finished") << now.dump();
  EXPECT_EQ(now["result"]["policy"], "marl");
  EXPECT_EQ(now["result"]["comm"], "none");
  EXPECT_EQ(now["result"]["power"], "max");
  EXPECT_EQ(now["result"]["checkpoint"], fs::canonical(small_checkpoint).string());

  // A job running when the twin is SIGKILLed: its child ends with the twin; a restart resumes it.
  const json resumed = post_json(*client, "/api/v1/training", {{"config", small_training(50, 20)}, {"epochs", 40}});
  ASSERT_TRUE(resumed.is_object());
  const std::string resumed_url = resumed["url"];
  const std::string resumed_dir = data + "/jobs/" + resumed["id"].dump();
  ASSERT_TRUE(eventually([&] {
    now = get_json(*client, resumed_url);
    return now.is_object() && now["epoch"].get<int>() >= 2;
  })) << now.dump();
  ASSERT_EQ(now["state"], "running") << "the job finished before the kill: give it more epochs";
  twin->kill(SIGKILL);
  twin->wait(60s);
  EXPECT_TRUE(eventually([&] { return !process_runs_with(resumed_dir + "/run"); }))
      << "the child outlived the killed twin";
  twin = tt::start_twin(twin_args);
  port = wait_for_http_port(*twin);
  ASSERT_NE(port, 0) << twin->err();
  client = std::make_unique<httplib::Client>("127.0.0.1", port);
  ASSERT_TRUE(eventually(
      [&] {
        now = get_json(*client, resumed_url);
        return now.is_object() && (now["state"] == "finished" || now["state"] == "failed");
      },
      120s))
      << now.dump();
  const std::string log = tt::read_file(resumed_dir + "/log.txt");
  ASSERT_EQ(now["state"], "finished") << now.dump() << log;
  EXPECT_NE(log.find("train --resume " + resumed_dir + "/run --epochs 40"), std::string::npos) << log;
  EXPECT_EQ(now["epoch"], 40);
  ASSERT_EQ(now["curve"].size(), 40u);
  for (int i = 0; i < 40; ++i) EXPECT_EQ(now["curve"][i]["epoch"], i + 1);
  EXPECT_TRUE(fs::is_regular_file(now["checkpoint"].get<std::string>()));
  // What the first twin did is in the store: the finished, the cancelled job and the evaluation.
  EXPECT_EQ(get_json(*client, small_url)["state"], "finished");
  EXPECT_EQ(get_json(*client, long_url)["state"], "cancelled");
  EXPECT_EQ(get_json(*client, evaluation["url"])["result"]["episodes"], 2);
  auto stop = client->Post("/api/v1/control", R"({"command": "stop"})", "application/json");
  ASSERT_TRUE(stop);
  EXPECT_EQ(stop->status, 202);
  EXPECT_EQ(twin->wait(60s), 0) << twin->err();
}

}  // namespace
