// isac-twin --http under concurrent clients while it steps with a greedy agent (5 UAVs) on a
// reserved DDS domain: 64 stream clients plus readers of state, status, episodes and metrics
// (and, in the second test, a client that pauses, steps and resumes). The twin stays up
// (every read answers 200, every command 202 or 409), stays in lockstep (no missed action),
// every stream client gets states with increasing ids and increasing (episode, step), plus
// one episode event per finished episode; and the twin's episodes equal the in-process
// runner's for the same seed (nothing changed the scenario or the seed). No wall-clock time
// is asserted: waits only bound a hang.
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <iostream>
#include <map>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "agents/scripted/swarm_runner.hpp"
#include "services/sim/config.hpp"
#include "tests/api/sse_client.hpp"
#include "tests/api/twin_http_util.hpp"

namespace {

using namespace std::chrono_literals;
using isac::api::testing::SseEvent;
using isac::api::testing::SseStream;
using isac::twin::testing::Process;
using nlohmann::json;

// Stream clients of each test (the server's default limit).
constexpr int kStreamClients = 64;
// Reader threads, and episodes the twin plays before the test stops it.
constexpr int kReaders = 4, kEpisodes = 3;
// The run seed.
constexpr uint64_t kSeed = 7;

// eventually() waits 120 s here by default (64 clients on a loaded machine).
template <class Pred>
bool eventually(Pred done, std::chrono::milliseconds limit = 120s) {
  return isac::twin::testing::eventually(done, limit);
}
using isac::twin::testing::get_json;
using isac::twin::testing::wait_for_http_port;

// Keeps a state event's episode and step only (a state is kilobytes; 64 clients keep hundreds).
void keep_episode_and_step(SseEvent& e) {
  if (e.type != "state") return;
  const json state = json::parse(e.data);
  e.data = json{{"episode", state.at("episode")}, {"step", state.at("step")}}.dump();
}

// Whether events hold at least `n` events of `type`.
auto events_at_least(const std::string& type, int n) {
  return [type, n](const std::vector<SseEvent>& events) {
    int of_type = 0;
    for (const SseEvent& e : events) of_type += !e.is_comment && e.type == type;
    return of_type >= n;
  };
}

// Readers cycling through the read routes until stopped, counting answers that were not 200.
class Readers {
 public:
  explicit Readers(int port) {
    for (int i = 0; i < kReaders; ++i) {
      threads_.emplace_back([this, port, i] {
        httplib::Client client("127.0.0.1", port);
        const char* const paths[] = {"/api/v1/state", "/api/v1/status", "/api/v1/episodes?limit=5", "/api/v1/metrics",
                                     "/metrics"};
        for (size_t k = static_cast<size_t>(i); !stop_; ++k) {
          const char* path = paths[k % std::size(paths)];
          auto r = client.Get(path);
          ++answered_;
          if (!r || r->status != 200) {
            std::lock_guard<std::mutex> lock(mu_);
            failures_.push_back(std::string(path) + ": " +
                                (r ? std::to_string(r->status) : httplib::to_string(r.error())));
          }
        }
      });
    }
  }
  ~Readers() { stop(); }
  // Stops and joins the readers.
  void stop() {
    stop_ = true;
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
  }
  uint64_t answered() const { return answered_; }
  std::vector<std::string> failures() const {
    std::lock_guard<std::mutex> lock(mu_);
    return failures_;
  }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> answered_{0};
  mutable std::mutex mu_;
  std::vector<std::string> failures_;
  std::vector<std::thread> threads_;
};

// A twin with a greedy agent for every UAV of the paper scenario, and its HTTP client.
struct LiveTwin {
  explicit LiveTwin(bool paused) {
    const std::string domain = std::to_string(isac::twin::testing::random_domain());
    agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
    std::vector<std::string> args = {"--config",
                                     isac::twin::testing::paper_config_path(),
                                     "--domain",
                                     domain,
                                     "--seed",
                                     std::to_string(kSeed),
                                     "--http",
                                     "127.0.0.1:0",
                                     "--deadline-ms",
                                     "10000",
                                     "--join-timeout-ms",
                                     "60000",
                                     "--data",
                                     isac::twin::testing::temp_path("data")};
    if (paused) args.push_back("--paused");
    twin = isac::twin::testing::start_twin(args);
    port = wait_for_http_port(*twin);
  }
  std::unique_ptr<Process> agent, twin;
  int port = 0;
};

// Checks one stream client's events: ids increase, states' (episode, step) increase, it got
// an episode event for each of the first `episodes` episodes, and its `steps` events carry
// every step of each of those once, in order, from 0 to the last (a client that joined
// mid-episode gets that episode's earlier steps first); returns how many states it got.
size_t check_stream(const SseStream& stream, int episodes, const std::string& name) {
  uint64_t last_id = 0;
  std::pair<int, int> last_step{-1, -1};
  std::vector<int> finished;
  std::map<int, std::vector<int>> steps_of;
  const int max_steps = isac::sim::load_config(isac::twin::testing::paper_config_path()).episode.max_steps;
  size_t states = 0;
  for (const SseEvent& e : stream.events()) {
    if (e.is_comment || e.type.empty()) continue;
    EXPECT_FALSE(e.id.empty()) << name << ": event " << e.type << " without id";
    if (e.id.empty()) continue;
    const uint64_t id = std::stoull(e.id);
    EXPECT_GT(id, last_id) << name;
    last_id = id;
    const json data = json::parse(e.data);
    if (e.type == "state") {
      const std::pair<int, int> at{data.at("episode").get<int>(), data.at("step").get<int>()};
      EXPECT_GT(at, last_step) << name << ": state of episode " << at.first << " step " << at.second;
      last_step = at;
      ++states;
    } else if (e.type == "episode") {
      finished.push_back(data.at("episode").get<int>());
    } else if (e.type == "steps") {
      std::vector<int>& steps = steps_of[data.at("episode").get<int>()];
      for (const json& step : data.at("step")) steps.push_back(step.get<int>());
      EXPECT_EQ(data.at("coverage").size(), data.at("step").size()) << name;
    } else {
      ADD_FAILURE() << name << ": unexpected event " << e.type << " " << e.data;
    }
  }
  for (int ep = 0; ep < episodes; ++ep) {
    EXPECT_NE(std::find(finished.begin(), finished.end(), ep), finished.end()) << name << ": no episode " << ep;
    const std::vector<int>& steps = steps_of[ep];
    bool every_step = steps.size() == static_cast<size_t>(max_steps) + 1;
    for (size_t i = 0; i < steps.size(); ++i) every_step = every_step && steps[i] == static_cast<int>(i);
    EXPECT_TRUE(every_step) << name << ": episode " << ep << " steps " << json(steps).dump();
  }
  return states;
}

// The twin's first `n` episodes equal the in-process runner's (isac eval's) for kSeed, field by field.
void expect_in_process_episodes(const json& episodes, int n) {
  const isac::sim::Model model =
      isac::sim::make_model(isac::sim::load_config(isac::twin::testing::paper_config_path()));
  const auto expected = isac::scripted::run_scripted_episodes(model, "greedy", n, kSeed);
  ASSERT_GE(episodes.size(), static_cast<size_t>(n)) << episodes.dump();
  for (int i = 0; i < n; ++i) {
    const json& e = episodes[static_cast<size_t>(i)];
    const isac::sim::EpisodeResult& want = expected[static_cast<size_t>(i)];
    EXPECT_EQ(e["episode"], i);
    EXPECT_EQ(e["seed"], kSeed);
    EXPECT_EQ(e["missed_actions"], 0);
    EXPECT_EQ(e["steps"], want.steps);
    EXPECT_EQ(e["coverage"].get<double>(), want.coverage);
    EXPECT_EQ(e["instant_coverage_mean"].get<double>(), want.instant_coverage_mean);
    EXPECT_EQ(e["discounted_reward"].get<double>(), want.discounted_reward);
    EXPECT_EQ(e["total_reward"].get<double>(), want.total_reward);
    EXPECT_EQ(e["efficiency"].get<double>(), want.efficiency);
  }
}

// Stops the twin over HTTP; checks it exits 0 in lockstep (no missed action) and every
// stream ends cleanly with it.
void stop_twin(LiveTwin& live, httplib::Client& client, std::vector<std::unique_ptr<SseStream>>& streams) {
  auto r = client.Post("/api/v1/control", R"({"command": "stop"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202);
  EXPECT_EQ(live.twin->wait(120s), 0) << live.twin->err();
  const json counters = isac::twin::testing::twin_counters(live.twin->err());
  ASSERT_TRUE(counters.is_object()) << live.twin->err();
  EXPECT_EQ(counters["missed_actions"], 0) << counters.dump();
  for (auto& s : streams) {
    EXPECT_TRUE(s->wait_ended());
    EXPECT_TRUE(s->ended_ok()) << "the stream ends with the twin's last chunk";
  }
}

TEST(TwinStreamTest, SixtyFourStreamsAndReadsWhileStepping_EpisodesEqualInProcess) {
  LiveTwin live(/*paused=*/false);
  ASSERT_NE(live.port, 0) << live.twin->err();
  std::vector<std::unique_ptr<SseStream>> streams;
  for (int i = 0; i < kStreamClients; ++i) {
    streams.push_back(std::make_unique<SseStream>(live.port, httplib::Headers{}, keep_episode_and_step));
  }
  for (auto& s : streams) ASSERT_EQ(s->wait_status(), 200) << s->body();
  // Once the first state is out, /api/v1/state answers 200 (503 before).
  for (auto& s : streams) ASSERT_TRUE(s->wait_for(events_at_least("state", 1)));
  Readers readers(live.port);
  httplib::Client client("127.0.0.1", live.port);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/episodes").value("total", 0) >= kEpisodes; }, 300s))
      << live.twin->err();
  for (auto& s : streams) ASSERT_TRUE(s->wait_for(events_at_least("episode", kEpisodes)));
  readers.stop();
  EXPECT_GT(readers.answered(), 0u);
  EXPECT_EQ(readers.failures(), std::vector<std::string>{});
  const json episodes = get_json(client, "/api/v1/episodes?limit=100")["episodes"];
  stop_twin(live, client, streams);
  size_t fewest_states = SIZE_MAX;
  for (int i = 0; i < kStreamClients; ++i) {
    fewest_states = std::min(fewest_states,
                             check_stream(*streams[static_cast<size_t>(i)], kEpisodes, "stream " + std::to_string(i)));
  }
  EXPECT_GT(fewest_states, 0u);
  std::cout << "reads answered " << readers.answered() << ", fewest states of a stream client " << fewest_states
            << std::endl;
  expect_in_process_episodes(episodes, kEpisodes);
}

TEST(TwinStreamTest, SixtyFourStreamsReadsAndPauseStepResumeWhileStepping) {
  LiveTwin live(/*paused=*/true);
  ASSERT_NE(live.port, 0) << live.twin->err();
  std::vector<std::unique_ptr<SseStream>> streams;
  for (int i = 0; i < kStreamClients; ++i) {
    streams.push_back(std::make_unique<SseStream>(live.port, httplib::Headers{}, keep_episode_and_step));
  }
  for (auto& s : streams) ASSERT_EQ(s->wait_status(), 200) << s->body();
  // Once the first state is out, /api/v1/state answers 200 (503 before).
  for (auto& s : streams) ASSERT_TRUE(s->wait_for(events_at_least("state", 1)));
  Readers readers(live.port);
  httplib::Client client("127.0.0.1", live.port);
  const auto control = [&](const json& body) {
    auto r = client.Post("/api/v1/control", body.dump(), "application/json");
    return r ? r->status : -1;
  };
  // Mutations while clients stream and read: each is queued (202) or refused for the mode it
  // meets (409: step while running), never an error.
  std::vector<int> statuses;
  for (int round = 0; round < 20; ++round) {
    statuses.push_back(control({{"command", "step"}, {"steps", 3}}));
    statuses.push_back(control({{"command", "resume"}}));
    statuses.push_back(control({{"command", "step"}, {"steps", 1}}));
    statuses.push_back(control({{"command", "pause"}}));
  }
  for (int s : statuses) EXPECT_TRUE(s == 202 || s == 409) << s;
  std::cout << "commands queued " << std::count(statuses.begin(), statuses.end(), 202) << ", refused "
            << std::count(statuses.begin(), statuses.end(), 409) << std::endl;
  EXPECT_EQ(control({{"command", "resume"}}), 202);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/episodes").value("total", 0) >= 2; }, 300s))
      << live.twin->err();
  for (auto& s : streams) ASSERT_TRUE(s->wait_for(events_at_least("episode", 2)));
  readers.stop();
  EXPECT_EQ(readers.failures(), std::vector<std::string>{});
  const json episodes = get_json(client, "/api/v1/episodes?limit=100")["episodes"];
  stop_twin(live, client, streams);
  for (int i = 0; i < kStreamClients; ++i) {
    EXPECT_GT(check_stream(*streams[static_cast<size_t>(i)], 2, "stream " + std::to_string(i)), 0u);
  }
  // Pausing and stepping change when steps are taken, not what they do.
  expect_in_process_episodes(episodes, 2);
}

}  // namespace
