// Policy activation end to end: a real isac-twin --http with two greedy isac-agent processes;
// POST /api/v1/policy offers models/paper.pt (from a --models folder of the test) on
// isac/policy while the twin is paused; every agent checks and loads it and the swarm
// switches at the next episode: episode 0 equals the in-process greedy swarm's, episodes 1
// and 2 equal `isac eval` of the checkpoint for the same seed. A checkpoint that does not fit
// the scenario, a file that is not a checkpoint and references outside the models and data
// folders are refused naming the field. No wall-clock time is asserted.
#include <httplib.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "agents/scripted/swarm_runner.hpp"
#include "services/digest/sha256.hpp"
#include "services/sim/config.hpp"
#include "tests/api/twin_http_util.hpp"

namespace {

using namespace std::chrono_literals;
using isac::twin::testing::Process;
using isac::twin::testing::wait_for_http_port;
using nlohmann::json;
namespace fs = std::filesystem;

// A models folder of the test holding a copy of the shipped checkpoint.
std::string models_folder() {
  const std::string dir = isac::twin::testing::temp_path("models");
  fs::create_directories(dir);
  fs::copy_file(std::string(ISAC_MODELS_DIR) + "/paper.pt", dir + "/paper.pt");
  return dir;
}

TEST(TwinPolicyTest, ActivatedCheckpointPlaysFromTheNextEpisodeOnEveryAgent) {
  const std::string config = isac::twin::testing::write_config({{"episode", {{"max_steps", 20}}}});
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  const std::string models = models_folder();
  auto first = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2", "--domain", domain, "--once"});
  auto second = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "3,4", "--domain", domain, "--once"});
  auto twin = isac::twin::testing::start_twin({"--config", config, "--domain", domain, "--seed", "11", "--episodes",
                                               "3", "--http", "127.0.0.1:0", "--paused", "--models", models, "--data",
                                               isac::twin::testing::temp_path("data"), "--deadline-ms", "10000",
                                               "--join-timeout-ms", "60000"});
  const int port = wait_for_http_port(*twin);
  ASSERT_GT(port, 0) << twin->err();
  httplib::Client client("127.0.0.1", port);

  // Activation asks `isac checkpoint` (LibTorch start-up): allow a slow machine.
  client.set_read_timeout(120, 0);
  auto r = client.Post("/api/v1/policy", R"({"checkpoint": "models/paper.pt"})", "application/json");
  ASSERT_TRUE(r) << httplib::to_string(r.error()) << "\n" << twin->err();
  ASSERT_EQ(r->status, 202) << r->body;
  const json accepted = json::parse(r->body);
  const std::string sha = isac::digest::sha256_file_hex(models + "/paper.pt");
  EXPECT_EQ(accepted["sha256"], sha);
  EXPECT_EQ(accepted["from_episode"], 1);
  r = client.Get("/api/v1/checkpoints");
  ASSERT_TRUE(r);
  const json listed = json::parse(r->body)["checkpoints"];
  ASSERT_EQ(listed.size(), 1u) << r->body;
  EXPECT_EQ(listed[0]["id"], "models/paper.pt");
  EXPECT_EQ(listed[0]["sha256"], sha);
  EXPECT_EQ(listed[0]["active"], true);
  r = client.Get("/api/v1/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["policy"], "models/paper.pt");
  EXPECT_EQ(json::parse(r->body)["policy_from_episode"], 1);

  r = client.Post("/api/v1/control", R"({"command": "start"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202);
  ASSERT_EQ(twin->wait(180s), 0) << twin->err();
  EXPECT_EQ(first->wait(30s), 0) << first->err();
  EXPECT_EQ(second->wait(30s), 0) << second->err();
  EXPECT_NE(twin->err().find("every agent plays policy models/paper.pt from episode 1"), std::string::npos)
      << twin->err();
  for (Process* agent : {first.get(), second.get()}) {
    EXPECT_NE(agent->err().find("playing policy models/paper.pt from episode 1"), std::string::npos) << agent->err();
  }

  // Episode 0: the greedy swarm; episodes 1 and 2: the checkpoint, as `isac eval` plays it.
  const json summary = isac::twin::testing::twin_summary(twin->out());
  ASSERT_TRUE(summary.is_object()) << twin->out();
  const json greedy = isac::twin::testing::in_process(config, "greedy", 3, 11);
  Process eval(
      ISAC_CLI_EXE,
      {"eval", "--policy", models + "/paper.pt", "--config", config, "--episodes", "3", "--seed", "11", "--json"},
      "eval");
  ASSERT_EQ(eval.wait(120s), 0) << eval.err();
  const json learned = isac::twin::testing::twin_summary(eval.out());
  ASSERT_EQ(summary["per_episode"].size(), 3u) << summary.dump();
  EXPECT_EQ(summary["per_episode"][0], greedy["per_episode"][0]);
  EXPECT_EQ(summary["per_episode"][1], learned["per_episode"][1]);
  EXPECT_EQ(summary["per_episode"][2], learned["per_episode"][2]);
  EXPECT_NE(summary["per_episode"][1], greedy["per_episode"][1]) << "the switch must show";
}

TEST(TwinPolicyTest, AnAcknowledgedActivationSurvivesASigkilledTwin) {
  const std::string config = isac::twin::testing::write_config({{"episode", {{"max_steps", 10}}}});
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  const std::string models = models_folder(), data = isac::twin::testing::temp_path("data");
  const std::vector<std::string> twin_args = {"--config", config,
                                              "--domain", domain,
                                              "--seed",   "5",
                                              "--http",   "127.0.0.1:0",
                                              "--paused", "--models",
                                              models,     "--data",
                                              data,       "--deadline-ms",
                                              "10000",    "--join-timeout-ms",
                                              "60000"};
  {
    auto twin = isac::twin::testing::start_twin(twin_args);
    const int port = wait_for_http_port(*twin);
    ASSERT_GT(port, 0) << twin->err();
    httplib::Client client("127.0.0.1", port);
    client.set_read_timeout(120, 0);
    auto r = client.Post("/api/v1/policy", R"({"checkpoint": "models/paper.pt"})", "application/json");
    ASSERT_TRUE(r) << twin->err();
    ASSERT_EQ(r->status, 202) << r->body;
    twin->kill(SIGKILL);
    twin->wait(30s);
  }
  // Restarted on the same --data: the activation is offered again from the new run's first episode.
  auto agent =
      isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain, "--once"});
  std::vector<std::string> args = twin_args;
  args.insert(args.end(), {"--episodes", "2"});
  auto twin = isac::twin::testing::start_twin(args);
  const int port = wait_for_http_port(*twin);
  ASSERT_GT(port, 0) << twin->err();
  EXPECT_NE(twin->err().find("offering again policy models/paper.pt"), std::string::npos) << twin->err();
  httplib::Client client("127.0.0.1", port);
  auto r = client.Get("/api/v1/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["policy"], "models/paper.pt") << r->body;
  EXPECT_EQ(json::parse(r->body)["policy_from_episode"], 0) << r->body;
  r = client.Post("/api/v1/control", R"({"command": "start"})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(twin->wait(180s), 0) << twin->err();
  EXPECT_EQ(agent->wait(30s), 0) << agent->err();
  EXPECT_NE(agent->err().find("playing policy models/paper.pt from episode 0"), std::string::npos) << agent->err();
  Process eval(
      ISAC_CLI_EXE,
      {"eval", "--policy", models + "/paper.pt", "--config", config, "--episodes", "2", "--seed", "5", "--json"},
      "eval");
  ASSERT_EQ(eval.wait(120s), 0) << eval.err();
  EXPECT_EQ(isac::twin::testing::twin_summary(twin->out())["per_episode"],
            isac::twin::testing::twin_summary(eval.out())["per_episode"]);
}

TEST(TwinPolicyTest, MisfitsNonCheckpointsAndPathsOutsideTheFoldersAreRefused) {
  // 8-value messages: the shipped checkpoint (24) does not fit.
  const std::string config = isac::twin::testing::write_config({{"comm", {{"message_size", 8}}}});
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  const std::string models = models_folder();
  { std::ofstream(models + "/garbage.pt") << "not a checkpoint"; }
  const std::string data = isac::twin::testing::temp_path("data");
  auto twin = isac::twin::testing::start_twin({"--config", config, "--domain", domain, "--http", "127.0.0.1:0",
                                               "--paused", "--models", models, "--data", data});
  const int port = wait_for_http_port(*twin);
  ASSERT_GT(port, 0) << twin->err();
  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(120, 0);
  const auto activate = [&](const json& reference) {
    auto r = client.Post("/api/v1/policy", json{{"checkpoint", reference}}.dump(), "application/json");
    return r ? std::make_pair(r->status, json::parse(r->body)) : std::make_pair(-1, json());
  };
  auto [status, problem] = activate("models/paper.pt");
  EXPECT_EQ(status, 409) << problem;
  EXPECT_NE(problem.value("detail", "").find("policy.message_size = 24: the scenario has 8"), std::string::npos)
      << problem;
  std::tie(status, problem) = activate("models/garbage.pt");
  EXPECT_EQ(status, 409) << problem;
  EXPECT_NE(problem.value("detail", "").find("not a usable checkpoint"), std::string::npos) << problem;
  std::tie(status, problem) = activate("models/absent.pt");
  EXPECT_EQ(status, 404) << problem;
  std::tie(status, problem) = activate(7);
  EXPECT_EQ(status, 404) << problem;
  // Out of the folders, however spelled: traversal, absolute paths, a link leading out.
  fs::create_symlink("/etc/hostname", models + "/link.pt");
  for (const std::string& outside :
       std::vector<std::string>{"models/../../etc/passwd", "/etc/passwd", "../paper.pt", "data/../../x.pt",
                                "models/link.pt", models + "/../x.pt", "jobs/../../../etc/passwd"}) {
    std::tie(status, problem) = activate(outside);
    EXPECT_EQ(status, 400) << outside << ": " << problem;
    EXPECT_EQ(problem.value("field", ""), "checkpoint") << outside << ": " << problem;
  }
  // Nothing was offered: the status names no checkpoint.
  auto r = client.Get("/api/v1/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["policy_sha256"], nullptr) << r->body;
  r = client.Post("/api/v1/control", R"({"command": "stop"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(twin->wait(60s), 0) << twin->err();
}

}  // namespace
