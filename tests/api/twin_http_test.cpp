// isac-twin --http end to end: a real twin with a scripted agent on a reserved DDS domain,
// driven over HTTP with a bearer token: paused at start, step 3, reset with another seed,
// resume, stop; the state follows the steps and the episodes after the reset equal the
// in-process runner's for that seed; a scenario PUT starts a new run; a twin SIGKILLed after
// acknowledged episodes and a scenario PUT finds them all in its --data store after a restart,
// and a store that cannot be opened ends the twin with exit 1 and the store's message. No
// wall-clock time is asserted: waits only bound a hang.
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "agents/scripted/swarm_runner.hpp"
#include "services/sim/config.hpp"
#include "services/store/store.hpp"
#include "tests/api/twin_http_util.hpp"

namespace {

using namespace std::chrono_literals;
using isac::twin::testing::eventually;
using isac::twin::testing::get_json;
using isac::twin::testing::Process;
using isac::twin::testing::wait_for_http_port;
using nlohmann::json;

TEST(TwinHttpTest, PauseStepResetResumeStopOverHttp) {
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  const std::string token_path = isac::twin::testing::temp_path("token");
  { std::ofstream(token_path) << "t0ken-for-the-test\n"; }
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  auto twin = isac::twin::testing::start_twin({"--config", isac::twin::testing::paper_config_path(), "--domain", domain,
                                               "--seed", "7", "--http", "127.0.0.1:0", "--paused", "--api-token-file",
                                               token_path, "--deadline-ms", "10000", "--join-timeout-ms", "60000",
                                               "--data", isac::twin::testing::temp_path("data")});
  std::smatch url;
  const std::regex url_line("HTTP API on http://127\\.0\\.0\\.1:([0-9]+)");
  std::string err;
  ASSERT_TRUE(eventually([&] {
    err = twin->err();
    return std::regex_search(err, url, url_line);
  })) << err;
  EXPECT_EQ(err.find("t0ken"), std::string::npos) << "the token must not be logged";
  httplib::Client client("127.0.0.1", std::stoi(url[1].str()));
  const httplib::Headers auth = {{"Authorization", "Bearer t0ken-for-the-test"}};
  const auto control = [&](const json& body, const httplib::Headers& headers) {
    auto r = client.Post("/api/v1/control", headers, body.dump(), "application/json");
    return r ? r->status : -1;
  };

  json status = get_json(client, "/api/v1/status");
  ASSERT_FALSE(status.is_null());
  EXPECT_EQ(status["mode"], "paused");
  EXPECT_EQ(status["step"], 0);
  EXPECT_EQ(control({{"command", "step"}, {"steps", 3}}, {}), 401);
  EXPECT_EQ(control({{"command", "step"}, {"steps", 3}}, {{"Authorization", "Bearer wrong"}}), 401);
  EXPECT_EQ(control({{"command", "step"}, {"steps", 3}}, auth), 202);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/status").value("step", 0) == 3; }));
  const json state = get_json(client, "/api/v1/state");
  EXPECT_EQ(state["step"], 3);
  EXPECT_EQ(state["episode"], 0);
  // Paused after the three steps: no fourth comes.
  status = get_json(client, "/api/v1/status");
  EXPECT_EQ(status["mode"], "paused");
  EXPECT_EQ(status["matched_uavs"], json::array({0, 1, 2, 3, 4}));
  EXPECT_EQ(control({{"command", "step"}, {"steps", 1}}, auth), 202);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/status").value("step", 0) == 4; }));

  // Reset with seed 11: episode 0 is abandoned, episode 1 plays run seed 11.
  EXPECT_EQ(control({{"command", "reset"}, {"seed", 11}}, auth), 202);
  ASSERT_TRUE(eventually([&] {
    const json s = get_json(client, "/api/v1/status");
    return s.value("episode", 0) == 1 && s.value("seed", 0) == 11 && s.value("step", 99) == 0;
  }));
  EXPECT_EQ(control({{"command", "resume"}}, auth), 202);
  const std::string episodes_path = "/api/v1/episodes?run=" + status["run_id"].dump();
  ASSERT_TRUE(eventually([&] { return get_json(client, episodes_path).value("total", 0) >= 2; }, 120s));
  const json page = get_json(client, episodes_path + "&limit=2");
  EXPECT_EQ(control({{"command", "stop"}}, auth), 202);
  EXPECT_EQ(twin->wait(60s), 0) << twin->err();

  // Episodes 1 and 2 under seed 11 equal the in-process runner's episodes 1 and 2 for seed 11.
  const isac::sim::Model model =
      isac::sim::make_model(isac::sim::load_config(isac::twin::testing::paper_config_path()));
  const auto expected = isac::scripted::run_scripted_episodes(model, "greedy", 3, 11);
  ASSERT_EQ(page["episodes"].size(), 2u) << page.dump();
  for (int i = 0; i < 2; ++i) {
    const json& got = page["episodes"][i];
    const isac::sim::EpisodeResult& want = expected[static_cast<size_t>(i) + 1];
    EXPECT_EQ(got["episode"], i + 1);
    EXPECT_EQ(got["seed"], 11);
    EXPECT_EQ(got["missed_actions"], 0);
    EXPECT_EQ(got["steps"], want.steps);
    EXPECT_EQ(got["coverage"].get<double>(), want.coverage);
    EXPECT_EQ(got["instant_coverage_mean"].get<double>(), want.instant_coverage_mean);
    EXPECT_EQ(got["discounted_reward"].get<double>(), want.discounted_reward);
    EXPECT_EQ(got["total_reward"].get<double>(), want.total_reward);
    EXPECT_EQ(got["efficiency"].get<double>(), want.efficiency);
  }
  EXPECT_EQ(twin->err().find("episode 0: coverage"), std::string::npos) << "episode 0 was reset, not finished";
}

// A twin SIGKILLed after episodes and a scenario PUT were acknowledged over HTTP: restarted on
// the same --data, it lists every acknowledged episode (bit-exact) and run, and the store holds
// the scenario the PUT was acknowledged for.
TEST(TwinHttpTest, KilledTwinKeepsAcknowledgedEpisodesAndScenarioInItsStore) {
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  const std::string data = isac::twin::testing::temp_path("data");
  const std::string config_path = isac::twin::testing::write_config({{"episode", {{"max_steps", 20}}}});
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  const std::vector<std::string> twin_args = {
      "--config",      config_path, "--domain",          domain,  "--seed", "7", "--http", "127.0.0.1:0",
      "--deadline-ms", "10000",     "--join-timeout-ms", "60000", "--data", data};
  auto twin = isac::twin::testing::start_twin(twin_args);
  const int port = wait_for_http_port(*twin);
  ASSERT_NE(port, 0) << twin->err();
  httplib::Client client("127.0.0.1", port);
  constexpr int kEpisodesBeforeKill = 3;
  ASSERT_TRUE(
      eventually([&] { return get_json(client, "/api/v1/episodes").value("total", 0) >= kEpisodesBeforeKill; }, 120s))
      << twin->err();
  json scenario = get_json(client, "/api/v1/scenario")["config"];
  ASSERT_TRUE(scenario.is_object());
  scenario["episode"]["max_steps"] = 25;
  auto put = client.Put("/api/v1/scenario", scenario.dump(), "application/json");
  ASSERT_TRUE(put);
  ASSERT_EQ(put->status, 202) << put->body;
  const json seen = get_json(client, "/api/v1/episodes?limit=1000")["episodes"];
  const json seen_runs = get_json(client, "/api/v1/runs")["runs"];
  ASSERT_GE(seen.size(), static_cast<size_t>(kEpisodesBeforeKill));
  ASSERT_GE(seen_runs.size(), 1u);
  twin->kill(SIGKILL);
  twin->wait(60s);

  auto again = isac::twin::testing::start_twin(twin_args);
  const int port_again = wait_for_http_port(*again);
  ASSERT_NE(port_again, 0) << again->err();
  httplib::Client client_again("127.0.0.1", port_again);
  const json found = get_json(client_again, "/api/v1/episodes?limit=1000")["episodes"];
  const json found_runs = get_json(client_again, "/api/v1/runs")["runs"];
  ASSERT_TRUE(found.is_array());
  ASSERT_TRUE(found_runs.is_array());
  for (const json& want : seen) {
    bool match = false;
    for (const json& got : found) {
      if (got["run_id"] != want["run_id"] || got["episode"] != want["episode"]) continue;
      match = true;
      EXPECT_EQ(got["seed"], want["seed"]);
      EXPECT_EQ(got["world_seed"], want["world_seed"]);
      EXPECT_EQ(got["steps"], want["steps"]);
      EXPECT_EQ(got["coverage"].get<double>(), want["coverage"].get<double>());
      EXPECT_EQ(got["discounted_reward"].get<double>(), want["discounted_reward"].get<double>());
      EXPECT_EQ(got["total_reward"].get<double>(), want["total_reward"].get<double>());
      EXPECT_EQ(got["efficiency"].get<double>(), want["efficiency"].get<double>());
    }
    EXPECT_TRUE(match) << "episode acknowledged before the kill is missing: " << want.dump();
  }
  for (const json& want : seen_runs) {
    bool match = false;
    for (const json& got : found_runs) {
      if (got["run_id"] != want["run_id"]) continue;
      match = true;
      EXPECT_EQ(got["seed"], want["seed"]);
      EXPECT_EQ(got["label"], want["label"]);
      EXPECT_EQ(got["started_at"], want["started_at"]);
      // Closed at this start as aborted, at its last episode's time (never left open).
      EXPECT_EQ(got["status"], "aborted") << got.dump();
      std::string last_episode_at;
      for (const json& e : found) {
        if (e["run_id"] == want["run_id"])
          last_episode_at = std::max(last_episode_at, e["finished_at"].get<std::string>());
      }
      EXPECT_EQ(got["ended_at"], last_episode_at.empty() ? got["started_at"] : json(last_episode_at)) << got.dump();
    }
    EXPECT_TRUE(match) << "run acknowledged before the kill is missing: " << want.dump();
  }
  EXPECT_NE(again->err().find("closed as aborted"), std::string::npos) << again->err();
  auto stop = client_again.Post("/api/v1/control", R"({"command": "stop"})", "application/json");
  ASSERT_TRUE(stop);
  EXPECT_EQ(stop->status, 202);
  EXPECT_EQ(again->wait(60s), 0) << again->err();

  const std::unique_ptr<isac::store::Store> store = isac::store::Store::open(data);
  const std::optional<isac::store::ScenarioChange> change = store->latest_scenario();
  ASSERT_TRUE(change.has_value());
  EXPECT_EQ(change->config, scenario);
  EXPECT_EQ(change->source, "api");
}

// A twin SIGKILLed in the middle of a burst of scenario PUTs, pause/resume commands and reads
// while it steps: restarted on the same --data, its store holds every PUT that was answered
// 202 (in the order answered) and every episode the API listed before the kill.
TEST(TwinHttpTest, KilledMidBurstKeepsEveryAcknowledgedChangeAndEpisode) {
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  const std::string data = isac::twin::testing::temp_path("data");
  const std::string config_path = isac::twin::testing::write_config({{"episode", {{"max_steps", 10}}}});
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  auto twin = isac::twin::testing::start_twin({"--config", config_path, "--domain", domain, "--http", "127.0.0.1:0",
                                               "--deadline-ms", "10000", "--join-timeout-ms", "60000", "--data", data});
  const int port = wait_for_http_port(*twin);
  ASSERT_NE(port, 0) << twin->err();
  httplib::Client reader("127.0.0.1", port);
  ASSERT_TRUE(eventually([&] { return get_json(reader, "/api/v1/episodes").value("total", 0) >= 1; }, 120s))
      << twin->err();
  const json base = get_json(reader, "/api/v1/scenario")["config"];
  ASSERT_TRUE(base.is_object());
  // The burst: scenario PUTs (max_steps 10..), each followed by a pause and a resume.
  std::mutex mu;
  std::vector<json> acknowledged;
  std::atomic<bool> stop{false};
  std::thread burst([&] {
    httplib::Client client("127.0.0.1", port);
    for (int k = 0; !stop; ++k) {
      json scenario = base;
      scenario["episode"]["max_steps"] = 10 + k % 7;
      auto put = client.Put("/api/v1/scenario", scenario.dump(), "application/json");
      if (put && put->status == 202) {
        std::lock_guard<std::mutex> lock(mu);
        acknowledged.push_back(scenario);
      }
      client.Post("/api/v1/control", R"({"command": "pause"})", "application/json");
      client.Post("/api/v1/control", R"({"command": "resume"})", "application/json");
    }
  });
  json listed = nullptr;
  ASSERT_TRUE(eventually(
      [&] {
        listed = get_json(reader, "/api/v1/episodes?limit=10000");
        std::lock_guard<std::mutex> lock(mu);
        return acknowledged.size() >= 20 && listed.value("total", 0) >= 2;
      },
      120s))
      << twin->err();
  twin->kill(SIGKILL);
  stop = true;
  burst.join();
  twin->wait(60s);
  agent->kill(SIGTERM);
  agent->wait(30s);

  const std::unique_ptr<isac::store::Store> store = isac::store::Store::open(data);
  std::vector<isac::store::ScenarioChange> changes = store->list_changes();
  std::reverse(changes.begin(), changes.end());  // oldest first
  // Every acknowledged PUT is stored, in the order acknowledged (a PUT the kill cut short may
  // be stored unacknowledged after them).
  ASSERT_GE(changes.size(), acknowledged.size());
  for (size_t i = 0; i < acknowledged.size(); ++i) {
    EXPECT_EQ(changes[i].config, acknowledged[i]) << "acknowledged PUT " << i << " is not the stored change " << i;
  }
  const isac::store::EpisodePage stored = store->list_episodes({});
  for (const json& want : listed["episodes"]) {
    bool match = false;
    for (const isac::store::Episode& got : stored.episodes) {
      match = match ||
              (isac::store::u64_text(got.run_id) == want["run_id"].dump() &&
               got.episode == want["episode"].get<int64_t>() && got.result.coverage == want["coverage"].get<double>());
    }
    EXPECT_TRUE(match) << "listed episode missing from the store: " << want.dump();
  }
}

// A --data folder whose isac.sqlite is not a database: the twin exits 1 naming the file.
TEST(TwinHttpTest, UnopenableStoreEndsTheTwinWithItsMessage) {
  const std::string data = isac::twin::testing::temp_path("data");
  std::filesystem::create_directories(data);
  { std::ofstream(data + "/isac.sqlite") << "this is not an SQLite database, only text long enough to be read\n"; }
  auto twin = isac::twin::testing::start_twin(
      {"--config", isac::twin::testing::paper_config_path(), "--http", "127.0.0.1:0", "--data", data});
  EXPECT_EQ(twin->wait(60s), 1) << twin->err();
  EXPECT_NE(twin->err().find(data + "/isac.sqlite: not an SQLite database"), std::string::npos) << twin->err();
}

// A scenario PUT starts a new run with that scenario at the next episode; a bad one is refused naming the field.
TEST(TwinHttpTest, ScenarioPutStartsANewRunWithIt) {
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  auto twin = isac::twin::testing::start_twin(
      {"--config", isac::twin::testing::paper_config_path(), "--domain", domain, "--seed", "7", "--http", "127.0.0.1:0",
       "--deadline-ms", "10000", "--join-timeout-ms", "60000", "--data", isac::twin::testing::temp_path("data")});
  std::smatch url;
  const std::regex url_line("HTTP API on http://127\\.0\\.0\\.1:([0-9]+)");
  std::string err;
  ASSERT_TRUE(eventually([&] {
    err = twin->err();
    return std::regex_search(err, url, url_line);
  })) << err;
  httplib::Client client("127.0.0.1", std::stoi(url[1].str()));
  json config = get_json(client, "/api/v1/scenario")["config"];
  ASSERT_TRUE(config.is_object());
  const uint64_t first_run = get_json(client, "/api/v1/status")["run_id"].get<uint64_t>();
  json bad = config;
  bad["episode"]["max_steps"] = -3;
  auto r = client.Put("/api/v1/scenario", bad.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(json::parse(r->body).value("field", ""), "episode.max_steps") << r->body;
  config["episode"]["max_steps"] = 20;
  r = client.Put("/api/v1/scenario", config.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  json status;
  ASSERT_TRUE(eventually([&] {
    status = get_json(client, "/api/v1/status");
    if (!status.is_object()) return false;
    const uint64_t run = status["run_id"].get<uint64_t>();
    return run != 0 && run != first_run;  // 0: between runs
  }));
  EXPECT_EQ(get_json(client, "/api/v1/scenario")["config"]["episode"]["max_steps"], 20);
  const std::string episodes_path = "/api/v1/episodes?run=" + status["run_id"].dump();
  ASSERT_TRUE(eventually([&] { return get_json(client, episodes_path).value("total", 0) >= 1; }, 120s));
  EXPECT_EQ(get_json(client, episodes_path)["episodes"][0]["steps"], 20);
  const json runs = get_json(client, "/api/v1/runs")["runs"];
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_FALSE(runs[0]["ended_at"].is_null());
  r = client.Post("/api/v1/control", R"({"command": "stop"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202);
  EXPECT_EQ(twin->wait(60s), 0) << twin->err();
}

}  // namespace
