// api_bench: the twin's HTTP API under load while the twin steps. The twin runs in this
// process as isac-twin --http runs it (Twin + TwinApi + EventHub + ApiServer on 127.0.0.1:0)
// with M isac-agent processes (one UAV each, scripted policy, as fast as they answer); then,
// phase after phase of --phase-s seconds each: nothing (unloaded), `wrk` hammering
// GET /api/v1/state, 64 stream clients on GET /api/v1/stream (threads of this process),
// both together, and nothing again. Per phase it prints the twin's step latency
// (observations published -> last answer in; p50/p99 from the twin's histogram, as
// bench/twin_latency), steps per second, the CPU (cores) of the twin's process, the agents
// and wrk, and wrk's requests per second, errors and latency; first, what a state costs to
// serialize and what handing it to the hub costs the loop. --wrk-nice N runs wrk at a lower
// priority (a load generator that yields the CPU to the twin, as clients on other machines
// would). Needs wrk (Debian's wrk 4.1.0: `scripts/setup --bench` or `apt-get install wrk`).
// Speed only: never part of the test suite. docs/api.md has the figures.
#include <httplib.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <sys/resource.h>
#include <sys/wait.h>

#include "agents/scripted/scripted.hpp"
#include "services/api/event_hub.hpp"
#include "services/api/run_history.hpp"
#include "services/api/server.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/cli/dds_environment.hpp"
#include "services/cli/validated_config.hpp"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/stop_signal.hpp"
#include "services/sim/config.hpp"
#include "services/twin/state_json.hpp"
#include "services/twin/twin.hpp"
#include "services/twin/twin_api.hpp"
#include "tests/support/spawn.hpp"

namespace {

using nlohmann::json;

// Reads a whole file ("" when missing).
std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// CPU time (user + system) of process `pid` so far from /proc, in ms (0 when unreadable).
double proc_cpu_ms(pid_t pid) {
  const std::string text = read_file("/proc/" + std::to_string(pid) + "/stat");
  const auto close = text.rfind(')');
  if (close == std::string::npos) return 0;
  std::stringstream fields(text.substr(close + 2));
  std::string f;
  double utime = 0, stime = 0;
  // After "pid (comm) ": state is field 3; utime and stime are fields 14 and 15.
  for (int i = 3; i <= 15 && fields >> f; ++i) {
    if (i == 14) utime = std::stod(f);
    if (i == 15) stime = std::stod(f);
  }
  return (utime + stime) * 1e3 / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// CPU time of the given processes together (ms).
double cpu_ms(const std::vector<pid_t>& pids) {
  double ms = 0;
  for (pid_t p : pids) ms += proc_cpu_ms(p);
  return ms;
}

// Stream clients reading GET /api/v1/stream on threads of their own, counting state events.
class StreamLoad {
 public:
  StreamLoad(int port, int clients) {
    for (int i = 0; i < clients; ++i) {
      auto c = std::make_unique<Client>(port);
      Client* raw = c.get();
      raw->thread = std::thread([raw] {
        raw->http.set_read_timeout(std::chrono::seconds(300));
        // Like an EventSource: a 503 (the slots of the previous phase's clients not yet
        // freed) is retried after a second, until the stream is served or the load stops.
        while (!raw->stopping) {
          raw->status = 0;
          streams_once(*raw);
          if (raw->status != 503) break;
          for (int i = 0; i < 100 && !raw->stopping; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
      });
      clients_.push_back(std::move(c));
    }
  }
  ~StreamLoad() { stop(); }
  // Leaves every stream and joins the clients.
  void stop() {
    for (auto& c : clients_) {
      c->stopping = true;
      c->http.stop();
    }
    for (auto& c : clients_) {
      if (c->thread.joinable()) c->thread.join();
    }
  }
  // State events each client received so far.
  std::vector<uint64_t> states() const {
    std::vector<uint64_t> n;
    for (const auto& c : clients_) n.push_back(c->states);
    return n;
  }
  // Clients whose stream answered 200.
  int streaming() const {
    int n = 0;
    for (const auto& c : clients_) n += c->status == 200;
    return n;
  }

 private:
  struct Client {
    explicit Client(int port) : http("127.0.0.1", port) {}
    httplib::Client http;
    std::thread thread;
    std::atomic<int> status{0};
    std::atomic<uint64_t> states{0};
    std::atomic<bool> stopping{false};
  };
  // One GET /api/v1/stream of `c`, until the server ends it or the client stops.
  static void streams_once(Client& c) {
    c.http.Get(
        "/api/v1/stream",
        [&c](const httplib::Response& head) {
          c.status = head.status;
          return true;
        },
        [&c](const char* data, size_t size) {
          // Events arrive whole (one write each), so counting per chunk counts them all.
          const std::string_view text(data, size);
          for (size_t at = text.find("event: state"); at != std::string_view::npos;
               at = text.find("event: state", at + 1)) {
            ++c.states;
          }
          return !c.stopping;
        });
  }

  std::vector<std::unique_ptr<Client>> clients_;
};

// What wrk reported.
struct WrkResult {
  double requests_per_s = 0;
  uint64_t requests = 0, non_2xx = 0, socket_errors = 0;
  std::string latency_p50, latency_p99;
  std::string raw;
  // CPU time wrk used (ms).
  double cpu_ms = 0;
};

// Parses wrk 4.1.0's report (with --latency).
WrkResult parse_wrk(const std::string& text) {
  WrkResult r;
  r.raw = text;
  std::smatch m;
  if (std::regex_search(text, m, std::regex("Requests/sec:\\s+([0-9.]+)"))) r.requests_per_s = std::stod(m[1]);
  if (std::regex_search(text, m, std::regex("([0-9]+) requests in"))) r.requests = std::stoull(m[1]);
  if (std::regex_search(text, m, std::regex("Non-2xx or 3xx responses:\\s+([0-9]+)"))) r.non_2xx = std::stoull(m[1]);
  if (std::regex_search(
          text, m, std::regex("Socket errors: connect ([0-9]+), read ([0-9]+), write ([0-9]+), timeout ([0-9]+)"))) {
    for (int i = 1; i <= 4; ++i) r.socket_errors += std::stoull(m[i]);
  }
  if (std::regex_search(text, m, std::regex("\\n\\s+50%\\s+(\\S+)"))) r.latency_p50 = m[1];
  if (std::regex_search(text, m, std::regex("\\n\\s+99%\\s+(\\S+)"))) r.latency_p99 = m[1];
  return r;
}

// What handing one state to an EventHub costs the twin's loop (us per publish_lazy, mean
// over `publishes`), with `readers` threads reading the hub meanwhile.
double hub_publish_us(int readers, int publishes) {
  isac::api::EventHub hub;
  std::atomic<bool> done{false};
  std::vector<std::thread> threads;
  for (int i = 0; i < readers; ++i) {
    threads.emplace_back([&] {
      auto cursor = hub.cursor();
      while (!done) {
        const auto batch = hub.next(cursor, std::chrono::milliseconds(50));
        // A stream client then writes for a while (the server's minimum interval).
        if (!batch.events.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
  }
  const auto state = std::make_shared<const std::string>(20000, 'x');
  double total_us = 0;
  for (int i = 0; i < publishes; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    hub.publish_lazy(isac::api::EventHub::kStateType, [state] { return *state; });
    total_us += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    // At the twin's pace (a step every ~0.5 ms).
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  done = true;
  for (auto& t : threads) t.join();
  return total_us / publishes;
}

// How a phase loads the API.
struct Phase {
  std::string name;
  bool wrk = false;
  int streams = 0;
};

// The bench's settings.
struct Settings {
  int agents = 5;
  int phase_s = 10;
  int streams = 64;
  int wrk_threads = 2, wrk_connections = 8;
  std::string wrk = "/usr/bin/wrk";
  std::string path = "/api/v1/state";
  std::string policy = "greedy";
  // Nice value wrk runs at (0 = as the bench).
  int wrk_nice = 0;
  // ApiOptions::stream_min_interval_ms.
  int stream_min_interval_ms = isac::api::ApiOptions{}.stream_min_interval_ms;
};

// Runs wrk for `seconds` against `url` (blocking); its parsed report.
WrkResult run_wrk(const Settings& s, const std::string& url, int seconds) {
  const std::string out = "/tmp/api_bench_wrk_" + std::to_string(getpid()) + ".out";
  std::vector<std::string> argv = {"-t", std::to_string(s.wrk_threads), "-c",        std::to_string(s.wrk_connections),
                                   "-d", std::to_string(seconds) + "s", "--latency", url};
  std::string exe = s.wrk;
  if (s.wrk_nice > 0) {
    // nice -n N wrk ...: the load generator yields the CPU to the twin and its agents.
    argv.insert(argv.begin(), {"-n", std::to_string(s.wrk_nice), s.wrk});
    exe = "/usr/bin/nice";
  }
  const pid_t pid = isac::test_support::spawn_process(exe, argv, out, out + ".err", /*append=*/false);
  int status = 0;
  struct rusage usage {};
  wait4(pid, &status, 0, &usage);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(s.wrk + " failed: " + read_file(out + ".err"));
  }
  WrkResult r = parse_wrk(read_file(out));
  const auto ms = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_usec) / 1e3;
  };
  r.cpu_ms = ms(usage.ru_utime) + ms(usage.ru_stime);
  std::filesystem::remove(out);
  std::filesystem::remove(out + ".err");
  return r;
}

// Runs one phase while the twin steps; its row.
json run_phase(const Phase& phase, const Settings& s, const isac::twin::Twin& twin, int port,
               const std::vector<pid_t>& agents) {
  std::unique_ptr<StreamLoad> streams;
  if (phase.streams > 0) {
    streams = std::make_unique<StreamLoad>(port, phase.streams);
    // Let every client connect and get going before measuring.
    for (int i = 0; i < 1500 && streams->streaming() < phase.streams; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  const auto before = twin.timings();
  const uint64_t steps_before = twin.counters().steps();
  const std::vector<uint64_t> states_before = streams ? streams->states() : std::vector<uint64_t>{};
  const double self_cpu_before = proc_cpu_ms(getpid()), agents_cpu_before = cpu_ms(agents);
  const auto started = std::chrono::steady_clock::now();
  WrkResult wrk;
  if (phase.wrk) {
    wrk = run_wrk(s, "http://127.0.0.1:" + std::to_string(port) + s.path, s.phase_s);
  } else {
    std::this_thread::sleep_for(std::chrono::seconds(s.phase_s));
  }
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const double self_cores = (proc_cpu_ms(getpid()) - self_cpu_before) / 1e3 / took_s;
  const double agents_cores = (cpu_ms(agents) - agents_cpu_before) / 1e3 / took_s;
  const auto after = twin.timings();
  const uint64_t steps = twin.counters().steps() - steps_before;
  const auto lat = after.step_latency_ms.since(before.step_latency_ms);
  json row = {{"phase", phase.name},
              {"seconds", took_s},
              {"steps", steps},
              {"steps_per_s", static_cast<double>(steps) / took_s},
              {"step_latency_p50_ms", lat.quantile_ms(0.5)},
              {"step_latency_p99_ms", lat.quantile_ms(0.99)},
              {"step_latency_mean_ms", lat.mean_ms()},
              {"cores_twin_process", self_cores},
              {"cores_agents", agents_cores},
              {"cores_wrk", wrk.cpu_ms / 1e3 / took_s}};
  if (phase.wrk) {
    row["wrk"] = {
        {"requests_per_s", wrk.requests_per_s}, {"requests", wrk.requests},       {"non_2xx", wrk.non_2xx},
        {"socket_errors", wrk.socket_errors},   {"latency_p50", wrk.latency_p50}, {"latency_p99", wrk.latency_p99}};
  }
  if (streams) {
    const std::vector<uint64_t> states_after = streams->states();
    uint64_t total = 0, fewest = UINT64_MAX;
    for (size_t i = 0; i < states_after.size(); ++i) {
      total += states_after[i] - states_before[i];
      fewest = std::min(fewest, states_after[i] - states_before[i]);
    }
    row["streams"] = {{"clients", phase.streams},
                      {"streaming", streams->streaming()},
                      {"states_received", total},
                      {"fewest_states_of_a_client", fewest}};
    streams->stop();
  }
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  isac::dds::StopForwarder<isac::twin::Twin> forward;
  isac::dds::StopSignal signals([&forward](int) { forward.stop(); });
  const char* const usage =
      "api_bench [--agents M] [--phase-s S] [--streams N] [--wrk-threads T] [--wrk-connections C] [--wrk PATH]\n"
      "          [--path /api/v1/state] [--policy NAME] [--wrk-nice N]\n"
      "          [--stream-min-interval-ms T] [--config FILE] [--json]";
  return isac::cli::run_with_exit_codes("api_bench", usage, [&] {
    isac::cli::Args args(argc, argv, 1,
                         {"--config", "--agents", "--phase-s", "--streams", "--wrk-threads", "--wrk-connections",
                          "--wrk", "--path", "--policy", "--stream-min-interval-ms", "--wrk-nice"},
                         {"--json"});
    Settings s;
    const std::string config_path = args.text_or("--config", isac::cli::default_config_path());
    s.agents = static_cast<int>(args.integer_or("--agents", 5, 1, 100));
    s.phase_s = static_cast<int>(args.integer_or("--phase-s", 10, 1, 3600));
    s.streams = static_cast<int>(args.integer_or("--streams", 64, 1, 64));
    s.wrk_threads = static_cast<int>(args.integer_or("--wrk-threads", 2, 1, 64));
    s.wrk_connections = static_cast<int>(args.integer_or("--wrk-connections", 8, 1, 1000));
    s.wrk = args.text_or("--wrk", s.wrk);
    s.path = args.text_or("--path", s.path);
    s.policy = args.text_or("--policy", s.policy);
    s.wrk_nice = static_cast<int>(args.integer_or("--wrk-nice", 0, 0, 19));
    s.stream_min_interval_ms =
        static_cast<int>(args.integer_or("--stream-min-interval-ms", s.stream_min_interval_ms, 0, 10000));
    const bool as_json = args.has("--json");
    args.finish();
    if (!isac::scripted::is_scripted_policy(s.policy)) {
      throw isac::cli::UsageError("--policy \"" + s.policy + "\": expected " +
                                  isac::scripted::scripted_policy_list(""));
    }
    if (!std::filesystem::exists(s.wrk)) {
      throw isac::cli::UsageError("--wrk = " + s.wrk + ": no such program (install it: apt-get install wrk)");
    }
    isac::dds::set_log_identity("api_bench", false);
    json doc = isac::cli::load_validated_config(config_path).source;
    doc["uav"]["count"] = s.agents;
    const isac::sim::Model model = isac::sim::make_model(isac::sim::parse_config(doc));

    // The twin as isac-twin --http 127.0.0.1:0 serves it.
    isac::api::MemoryRunHistory history;
    isac::twin::TwinApi api(history, "api_bench");
    isac::api::EventHub events;
    api.set_events(&events);
    isac::api::ApiParts parts;
    parts.events = &events;
    isac::api::ApiOptions ao;
    ao.stream_min_interval_ms = s.stream_min_interval_ms;
    isac::api::ApiServer server(api, history, ao, parts);
    const int domain = isac::test_support::reserve_dds_domain(1, 200);
    isac::twin::TwinOptions o;
    o.domain = domain;
    o.seed = 1;
    o.deadline_ms = 10000;
    o.join_timeout_ms = 120000;
    o.label = "api_bench";
    // The deployment's DDS settings, as isac-twin's main reads them.
    o.dds = isac::cli::dds_settings_from_environment();
    o.keep_state = true;
    o.on_episode = [&api](const isac::twin::FinishedEpisode& e) { api.record(e); };
    o.on_state = [&api](const std::shared_ptr<const isac::msg::ScenarioState>& st) { api.publish_state(st); };
    isac::twin::Twin twin(model, o);
    api.attach(&twin, doc, o.seed);
    const std::string log = "/tmp/api_bench_agents_" + std::to_string(getpid()) + ".log";
    std::vector<pid_t> agents;
    for (int m = 0; m < s.agents; ++m) {
      agents.push_back(isac::test_support::spawn_process(
          ISAC_AGENT_EXE,
          {"--policy", s.policy, "--uav", std::to_string(m), "--domain", std::to_string(domain), "--once"}, "/dev/null",
          log, /*append=*/true));
    }
    json rows = json::array();
    json serialize_row = nullptr;
    {
      isac::dds::StopForwarder<isac::twin::Twin>::Live live(forward, twin);
      std::thread loop([&] { twin.run(); });
      // Warm-up: agents joined, discovery and transports settled.
      while (!signals.stopped() && twin.counters().steps() < 50)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      // What one state costs to serialize (once per step a reader asks for it): the JSON
      // tree's dump against the tree-free writer the twin uses.
      if (const auto st = twin.snapshot().state) {
        constexpr int kRepeats = 200;
        size_t bytes = 0;
        const auto t0 = std::chrono::steady_clock::now();
        for (int i = 0; i < kRepeats; ++i) bytes = isac::dds::to_json(*st).dump().size();
        const auto t1 = std::chrono::steady_clock::now();
        for (int i = 0; i < kRepeats; ++i) bytes = isac::twin::state_json_text(*st).size();
        const auto t2 = std::chrono::steady_clock::now();
        const auto us = [](auto d) { return std::chrono::duration<double, std::micro>(d).count() / kRepeats; };
        serialize_row = {{"state_bytes", bytes}, {"tree_dump_us", us(t1 - t0)}, {"state_json_text_us", us(t2 - t1)}};
        if (!as_json) {
          std::printf("state JSON: %zu bytes; dds::to_json + dump %.1f us, state_json_text %.1f us\n\n", bytes,
                      us(t1 - t0), us(t2 - t1));
        }
      }
      // What the loop pays to hand a state to the hub (its on_state), without and with 64 readers.
      const double publish_alone_us = hub_publish_us(0, 2000), publish_64_us = hub_publish_us(s.streams, 2000);
      serialize_row["hub_publish_us"] = publish_alone_us;
      serialize_row["hub_publish_with_readers_us"] = publish_64_us;
      if (!as_json) {
        std::printf("hub publish (the loop's on_state): %.2f us alone, %.2f us with %d readers\n\n", publish_alone_us,
                    publish_64_us, s.streams);
      }
      const std::vector<Phase> phases = {{"unloaded", false, 0},
                                         {"wrk " + s.path, true, 0},
                                         {std::to_string(s.streams) + " streams", false, s.streams},
                                         {"wrk + " + std::to_string(s.streams) + " streams", true, s.streams},
                                         {"unloaded again", false, 0}};
      for (const Phase& p : phases) {
        if (signals.stopped()) break;
        const json row = run_phase(p, s, twin, server.port(), agents);
        rows.push_back(row);
        if (!as_json) {
          std::printf(
              "%-22s step latency p50 %.3f ms  p99 %.3f ms  (%.0f steps/s; cores: twin process %.2f, agents %.2f, wrk "
              "%.2f)",
              p.name.c_str(), row["step_latency_p50_ms"].get<double>(), row["step_latency_p99_ms"].get<double>(),
              row["steps_per_s"].get<double>(), row["cores_twin_process"].get<double>(),
              row["cores_agents"].get<double>(), row["cores_wrk"].get<double>());
          if (row.contains("wrk")) {
            std::printf("\n    wrk %.0f req/s, %llu non-2xx, %llu socket errors, latency p50 %s p99 %s",
                        row["wrk"]["requests_per_s"].get<double>(),
                        static_cast<unsigned long long>(row["wrk"]["non_2xx"].get<uint64_t>()),
                        static_cast<unsigned long long>(row["wrk"]["socket_errors"].get<uint64_t>()),
                        row["wrk"]["latency_p50"].get<std::string>().c_str(),
                        row["wrk"]["latency_p99"].get<std::string>().c_str());
          }
          if (row.contains("streams")) {
            std::printf("\n    streams %d/%d, fewest states %llu", row["streams"]["streaming"].get<int>(),
                        row["streams"]["clients"].get<int>(),
                        static_cast<unsigned long long>(row["streams"]["fewest_states_of_a_client"].get<uint64_t>()));
          }
          std::printf("\n\n");
          std::fflush(stdout);
        }
      }
      twin.stop();
      loop.join();
    }
    events.close();
    server.stop();
    api.detach();
    for (pid_t p : agents) {
      ::kill(p, SIGTERM);
      waitpid(p, nullptr, 0);
    }
    const auto c = twin.counters();
    if (as_json) {
      std::cout << json{{"benchmark", "api_bench"},
                        {"agents", s.agents},
                        {"wrk_threads", s.wrk_threads},
                        {"wrk_connections", s.wrk_connections},
                        {"wrk_nice", s.wrk_nice},
                        {"stream_min_interval_ms", s.stream_min_interval_ms},
                        {"missed_actions", c.missed_actions()},
                        {"serialize", serialize_row},
                        {"phases", rows}}
                       .dump()
                << "\n";
    } else {
      std::printf("missed actions %llu over %llu steps\n", static_cast<unsigned long long>(c.missed_actions()),
                  static_cast<unsigned long long>(c.steps()));
    }
    return 0;
  });
}
