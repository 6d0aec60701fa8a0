// api_bench: the twin's HTTP API under load while the twin steps. The twin runs in this
// process as isac-twin --http runs it (Twin + TwinApi + EventHub + ApiServer on 127.0.0.1:0,
// the server's worker threads at the priority of --api-nice / --api-policy) with M isac-agent
// processes (one UAV each, scripted policy, as fast as they answer); then, phase after phase
// of --phase-s seconds each, unloaded phases alternated with loaded ones: nothing, `wrk`
// (-t1 -c64 by default) on GET /api/v1/state, nothing, wrk on GET /metrics, nothing (--paths
// picks the routes); with --stream-phases also 64 stream clients on GET /api/v1/stream
// (threads of this process), then those with wrk on the first path, then nothing. Per phase
// it prints the twin's step latency (observations published -> last answer in; p50/p99 from
// the twin's histogram, as bench/twin_latency) and its p50 over the mean of the unloaded
// phases before and after (the target: at most 1.2), steps per second, what the loop's
// on_state (state and metrics handed to the API) cost per step, the CPU (cores) of the twin's
// process, the agents and wrk, and wrk's requests per second (the target: at least 10,000),
// errors and latency; first, what a state costs to serialize and what handing it to the hub
// costs the loop. --wrk-nice N runs wrk at a lower priority (a load generator that yields the
// CPU to the twin, as clients on other machines would). --api-cpus LIST puts the API's threads
// on those CPUs and, as isac-twin --api-cpus does, the twin's other threads (and the agents
// spawned here) on the rest (--loop-cpus LIST names them); --wrk-cpus LIST runs wrk and the
// stream clients there (taskset). Needs wrk (Debian's wrk 4.1.0:
// `scripts/setup --bench` or `apt-get install wrk`). Speed only: never part of the test
// suite. docs/api.md has the figures.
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
#include "bench/api_load.hpp"
#include "services/api/event_hub.hpp"
#include "services/api/run_history.hpp"
#include "services/api/server.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/cli/dds_environment.hpp"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/stop_signal.hpp"
#include "services/process/cpu_set.hpp"
#include "services/process/spawn.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/twin/state_json.hpp"
#include "services/twin/twin.hpp"
#include "services/twin/twin_api.hpp"

namespace {

using isac::bench::cpu_ms;
using isac::bench::parse_wrk;
using isac::bench::proc_cpu_ms;
using isac::bench::read_file;
using isac::bench::StreamLoad;
using isac::bench::WrkResult;
using nlohmann::json;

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
  // The route wrk reads ("" = no wrk).
  std::string wrk_path;
  int streams = 0;
};

// The bench's settings.
struct Settings {
  std::string config_path;
  int agents = 5;
  int phase_s = 10;
  int streams = 64;
  bool stream_phases = false;
  int wrk_threads = 1, wrk_connections = 64;
  std::string wrk = "/usr/bin/wrk";
  std::vector<std::string> paths = {"/api/v1/state", "/metrics"};
  std::string policy = "greedy";
  // Nice value wrk runs at (0 = as the bench).
  int wrk_nice = 0;
  // ApiOptions::stream_min_interval_ms, threads and worker_priority.
  int stream_min_interval_ms = isac::api::ApiOptions{}.stream_min_interval_ms;
  int api_threads = isac::api::ApiOptions{}.threads;
  isac::api::WorkerPriority api_priority = isac::api::ApiOptions{}.worker_priority;
  // Where the loop (this process's twin and DDS threads, and the agents it spawns) and the load
  // (wrk, the stream clients) run, as isac-twin --loop-cpus and taskset place them; empty:
  // anywhere. The API's CPUs are api_priority.cpus (--api-cpus).
  isac::process::CpuList loop_cpus, wrk_cpus;
  bool as_json = false;
};

// Runs wrk for `seconds` against `url` (blocking); its parsed report.
WrkResult run_wrk(const Settings& s, const std::string& url, int seconds) {
  const std::string out = "/tmp/api_bench_wrk_" + std::to_string(getpid()) + ".out";
  std::vector<std::string> argv = {"-t", std::to_string(s.wrk_threads), "-c",        std::to_string(s.wrk_connections),
                                   "-d", std::to_string(seconds) + "s", "--latency", url};
  std::string exe = s.wrk;
  if (s.wrk_nice > 0) {
    // nice -n N wrk ...: the load generator yields the CPU to the twin and its agents.
    argv.insert(argv.begin(), {"-n", std::to_string(s.wrk_nice), exe});
    exe = "/usr/bin/nice";
  }
  if (!s.wrk_cpus.empty()) {
    // taskset -c LIST ...: the load generator runs on those CPUs only.
    argv.insert(argv.begin(), {"-c", isac::process::cpu_list_text(s.wrk_cpus), exe});
    exe = "/usr/bin/taskset";
  }
  const pid_t pid = isac::process::spawn_process(exe, argv, out, out + ".err", /*append=*/false);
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

// What the loop's on_state costs (the bench times each call).
struct OnStateCost {
  std::atomic<uint64_t> calls{0}, ns{0};
};

// The twin, its API and the counters a phase reads.
struct Rig {
  const isac::twin::Twin& twin;
  int port;
  const std::vector<pid_t>& agents;
  const OnStateCost& on_state;
};

// Starts `clients` stream clients and waits until they all stream (bounded); null for none.
std::unique_ptr<StreamLoad> start_streams(int port, int clients, const isac::process::CpuList& cpus) {
  if (clients == 0) return nullptr;
  auto streams = std::make_unique<StreamLoad>(port, clients, cpus);
  // Let every client connect and get going before measuring.
  for (int i = 0; i < 1500 && streams->streaming() < clients; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  return streams;
}

// The stream clients' part of a phase's row.
json streams_row(const StreamLoad& streams, const std::vector<uint64_t>& before, int clients) {
  const std::vector<uint64_t> after = streams.states();
  uint64_t total = 0, fewest = UINT64_MAX;
  for (size_t i = 0; i < after.size(); ++i) {
    total += after[i] - before[i];
    fewest = std::min(fewest, after[i] - before[i]);
  }
  return {{"clients", clients},
          {"streaming", streams.streaming()},
          {"states_received", total},
          {"fewest_states_of_a_client", fewest}};
}

// Runs one phase while the twin steps; its row.
json run_phase(const Phase& phase, const Settings& s, const Rig& rig) {
  std::unique_ptr<StreamLoad> streams = start_streams(rig.port, phase.streams, s.wrk_cpus);
  const auto before = rig.twin.timings();
  const uint64_t steps_before = rig.twin.counters().steps();
  const uint64_t calls_before = rig.on_state.calls, ns_before = rig.on_state.ns;
  const std::vector<uint64_t> states_before = streams ? streams->states() : std::vector<uint64_t>{};
  const double self_cpu_before = proc_cpu_ms(getpid()), agents_cpu_before = cpu_ms(rig.agents);
  const auto started = std::chrono::steady_clock::now();
  WrkResult wrk;
  if (!phase.wrk_path.empty()) {
    wrk = run_wrk(s, "http://127.0.0.1:" + std::to_string(rig.port) + phase.wrk_path, s.phase_s);
  } else {
    std::this_thread::sleep_for(std::chrono::seconds(s.phase_s));
  }
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const double self_cores = (proc_cpu_ms(getpid()) - self_cpu_before) / 1e3 / took_s;
  const double agents_cores = (cpu_ms(rig.agents) - agents_cpu_before) / 1e3 / took_s;
  const uint64_t steps = rig.twin.counters().steps() - steps_before;
  const auto lat = rig.twin.timings().step_latency_ms.since(before.step_latency_ms);
  const uint64_t calls = rig.on_state.calls - calls_before;
  json row = {{"phase", phase.name},
              {"seconds", took_s},
              {"steps", steps},
              {"steps_per_s", static_cast<double>(steps) / took_s},
              {"step_latency_p50_ms", lat.quantile_ms(0.5)},
              {"step_latency_p99_ms", lat.quantile_ms(0.99)},
              {"step_latency_mean_ms", lat.mean_ms()},
              {"on_state_us", calls ? static_cast<double>(rig.on_state.ns - ns_before) / 1e3 / calls : 0.0},
              {"cores_twin_process", self_cores},
              {"cores_agents", agents_cores},
              {"cores_wrk", wrk.cpu_ms / 1e3 / took_s}};
  if (!phase.wrk_path.empty()) {
    row["wrk"] = {
        {"requests_per_s", wrk.requests_per_s}, {"requests", wrk.requests},       {"non_2xx", wrk.non_2xx},
        {"socket_errors", wrk.socket_errors},   {"latency_p50", wrk.latency_p50}, {"latency_p99", wrk.latency_p99}};
  }
  if (streams) {
    row["streams"] = streams_row(*streams, states_before, phase.streams);
    streams->stop();
  }
  return row;
}

// The phases: unloaded, then each path's wrk phase followed by an unloaded one; with
// --stream-phases the stream clients alone and with wrk on the first path, each followed by
// an unloaded one.
std::vector<Phase> make_phases(const Settings& s) {
  std::vector<Phase> phases = {{"unloaded", "", 0}};
  for (const std::string& path : s.paths) {
    phases.push_back({"wrk " + path, path, 0});
    phases.push_back({"unloaded", "", 0});
  }
  if (s.stream_phases) {
    phases.push_back({std::to_string(s.streams) + " streams", "", s.streams});
    phases.push_back({"unloaded", "", 0});
    phases.push_back(
        {"wrk " + s.paths.front() + " + " + std::to_string(s.streams) + " streams", s.paths.front(), s.streams});
    phases.push_back({"unloaded", "", 0});
  }
  return phases;
}

// Adds to each loaded row its p50 over the mean p50 of the unloaded rows before and after it.
void add_ratios(json& rows) {
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i]["phase"] == "unloaded") continue;
    double sum = 0;
    int n = 0;
    for (size_t j : {i - 1, i + 1}) {
      if (j < rows.size() && rows[j]["phase"] == "unloaded") {
        sum += rows[j]["step_latency_p50_ms"].get<double>();
        ++n;
      }
    }
    if (n > 0 && sum > 0) rows[i]["p50_over_unloaded"] = rows[i]["step_latency_p50_ms"].get<double>() / (sum / n);
  }
}

// Prints one row (the text form).
void print_row(const json& row) {
  std::printf("%-22s step latency p50 %.3f ms", row["phase"].get<std::string>().c_str(),
              row["step_latency_p50_ms"].get<double>());
  if (row.contains("p50_over_unloaded")) std::printf(" (x%.2f unloaded)", row["p50_over_unloaded"].get<double>());
  std::printf("  p99 %.3f ms  (%.0f steps/s; on_state %.2f us; cores: twin process %.2f, agents %.2f, wrk %.2f)",
              row["step_latency_p99_ms"].get<double>(), row["steps_per_s"].get<double>(),
              row["on_state_us"].get<double>(), row["cores_twin_process"].get<double>(),
              row["cores_agents"].get<double>(), row["cores_wrk"].get<double>());
  if (row.contains("wrk")) {
    const json& w = row["wrk"];
    std::printf("\n    wrk %.0f req/s, %llu non-2xx, %llu socket errors, latency p50 %s p99 %s",
                w["requests_per_s"].get<double>(), static_cast<unsigned long long>(w["non_2xx"].get<uint64_t>()),
                static_cast<unsigned long long>(w["socket_errors"].get<uint64_t>()),
                w["latency_p50"].get<std::string>().c_str(), w["latency_p99"].get<std::string>().c_str());
  }
  if (row.contains("streams")) {
    std::printf("\n    streams %d/%d, fewest states %llu", row["streams"]["streaming"].get<int>(),
                row["streams"]["clients"].get<int>(),
                static_cast<unsigned long long>(row["streams"]["fewest_states_of_a_client"].get<uint64_t>()));
  }
  std::printf("\n\n");
  std::fflush(stdout);
}

// Prints each loaded phase against the targets: p50 within 1.2 times the unloaded phases'
// around it, at least 10,000 requests per second.
void print_summary(const json& rows) {
  std::printf("summary (p50 over the mean of the unloaded phases before and after; target <= 1.2, >= 10000 req/s):\n");
  for (const json& row : rows) {
    if (!row.contains("p50_over_unloaded")) continue;
    std::printf("  %-30s x%.2f", row["phase"].get<std::string>().c_str(), row["p50_over_unloaded"].get<double>());
    if (row.contains("wrk")) std::printf("  %.0f req/s", row["wrk"]["requests_per_s"].get<double>());
    std::printf("\n");
  }
}

// What one state costs to serialize (the JSON tree's dump against the tree-free writer the
// twin uses) and what the loop pays to hand a state to the hub, without and with readers.
json serialize_row(const isac::twin::Twin& twin, const Settings& s) {
  json row = json::object();
  if (const auto st = twin.snapshot().state) {
    constexpr int kRepeats = 200;
    size_t bytes = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < kRepeats; ++i) bytes = isac::dds::to_json(*st).dump().size();
    const auto t1 = std::chrono::steady_clock::now();
    for (int i = 0; i < kRepeats; ++i) bytes = isac::twin::state_json_text(*st).size();
    const auto t2 = std::chrono::steady_clock::now();
    const auto us = [](auto d) { return std::chrono::duration<double, std::micro>(d).count() / kRepeats; };
    row = {{"state_bytes", bytes}, {"tree_dump_us", us(t1 - t0)}, {"state_json_text_us", us(t2 - t1)}};
    if (!s.as_json) {
      std::printf("state JSON: %zu bytes; dds::to_json + dump %.1f us, state_json_text %.1f us\n\n", bytes, us(t1 - t0),
                  us(t2 - t1));
    }
  }
  row["hub_publish_us"] = hub_publish_us(0, 2000);
  row["hub_publish_with_readers_us"] = hub_publish_us(s.streams, 2000);
  if (!s.as_json) {
    std::printf("hub publish (the loop's on_state): %.2f us alone, %.2f us with %d readers\n\n",
                row["hub_publish_us"].get<double>(), row["hub_publish_with_readers_us"].get<double>(), s.streams);
  }
  return row;
}

// Splits "a,b" into its parts.
std::vector<std::string> comma_list(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ',');) {
    if (!part.empty()) parts.push_back(part);
  }
  return parts;
}

const char* const kUsage =
    "api_bench [--agents M] [--phase-s S] [--paths /api/v1/state,/metrics] [--wrk-threads T] [--wrk-connections C]\n"
    "          [--wrk PATH] [--wrk-nice N] [--policy NAME] [--stream-phases] [--streams N]\n"
    "          [--stream-min-interval-ms T] [--api-threads N] [--api-nice N] [--api-policy other|batch|idle]\n"
    "          [--api-cpus LIST] [--loop-cpus LIST (the CPUs not in --api-cpus)] [--wrk-cpus LIST]\n"
    "          [--config FILE] [--json]";

// The settings from the command line; throws UsageError.
Settings parse_settings(int argc, char** argv) {
  isac::cli::Args args(argc, argv, 1,
                       {"--config", "--agents", "--phase-s", "--streams", "--wrk-threads", "--wrk-connections", "--wrk",
                        "--paths", "--policy", "--stream-min-interval-ms", "--wrk-nice", "--api-threads", "--api-nice",
                        "--api-policy", "--api-cpus", "--loop-cpus", "--wrk-cpus"},
                       {"--json", "--stream-phases"});
  Settings s;
  s.config_path = args.text_or("--config", isac::cli::default_config_path());
  s.agents = static_cast<int>(args.integer_or("--agents", 5, 1, 100));
  s.phase_s = static_cast<int>(args.integer_or("--phase-s", 10, 1, 3600));
  s.streams = static_cast<int>(args.integer_or("--streams", 64, 1, 64));
  s.stream_phases = args.has("--stream-phases");
  s.wrk_threads = static_cast<int>(args.integer_or("--wrk-threads", s.wrk_threads, 1, 64));
  s.wrk_connections = static_cast<int>(args.integer_or("--wrk-connections", s.wrk_connections, 1, 1000));
  s.wrk = args.text_or("--wrk", s.wrk);
  s.paths = comma_list(args.text_or("--paths", "/api/v1/state,/metrics"));
  s.policy = args.text_or("--policy", s.policy);
  s.wrk_nice = static_cast<int>(args.integer_or("--wrk-nice", 0, 0, 19));
  s.stream_min_interval_ms =
      static_cast<int>(args.integer_or("--stream-min-interval-ms", s.stream_min_interval_ms, 0, 10000));
  s.api_threads = static_cast<int>(args.integer_or("--api-threads", s.api_threads, 2, 1000));
  s.api_priority.nice = static_cast<int>(args.integer_or("--api-nice", s.api_priority.nice, 0, 19));
  const std::string api_policy = args.text_or("--api-policy", isac::api::worker_policy_name(s.api_priority.policy));
  s.api_priority.cpus =
      isac::cli::parsed_or(args, "--api-cpus", isac::process::CpuList{}, isac::process::allowed_cpu_list);
  s.loop_cpus = isac::cli::parsed_or(args, "--loop-cpus", isac::process::CpuList{}, isac::process::allowed_cpu_list);
  s.wrk_cpus = isac::cli::parsed_or(args, "--wrk-cpus", isac::process::CpuList{}, isac::process::allowed_cpu_list);
  if (s.loop_cpus.empty() && !s.api_priority.cpus.empty())
    s.loop_cpus = isac::process::cpus_other_than(s.api_priority.cpus);
  s.as_json = args.has("--json");
  args.finish();
  try {
    s.api_priority.policy = isac::api::parse_worker_policy(api_policy);
  } catch (const std::invalid_argument& e) {
    throw isac::cli::UsageError(std::string("--api-policy ") + e.what());
  }
  if (s.paths.empty()) throw isac::cli::UsageError("--paths: expected at least one route");
  if (!isac::scripted::is_scripted_policy(s.policy)) {
    throw isac::cli::UsageError("--policy \"" + s.policy + "\": expected " + isac::scripted::scripted_policy_list(""));
  }
  if (!std::filesystem::exists(s.wrk)) {
    throw isac::cli::UsageError("--wrk = " + s.wrk + ": no such program (install it: apt-get install wrk)");
  }
  return s;
}

// Spawns one isac-agent per UAV on `domain`.
std::vector<pid_t> spawn_agents(const Settings& s, int domain) {
  const std::string log = "/tmp/api_bench_agents_" + std::to_string(getpid()) + ".log";
  std::vector<pid_t> agents;
  for (int m = 0; m < s.agents; ++m) {
    agents.push_back(isac::process::spawn_process(
        ISAC_AGENT_EXE,
        {"--policy", s.policy, "--uav", std::to_string(m), "--domain", std::to_string(domain), "--once"}, "/dev/null",
        log, /*append=*/true));
  }
  return agents;
}

// Runs the warm-up, the serialization figures and every phase while the twin steps; the
// summary document (rows and settings).
json measure(isac::twin::Twin& twin, const Rig& rig, const Settings& s, const isac::dds::StopSignal& signals) {
  std::thread loop([&] { twin.run(); });
  // Warm-up: agents joined, discovery and transports settled.
  while (!signals.stopped() && twin.counters().steps() < 50) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const json serialize = serialize_row(twin, s);
  json rows = json::array();
  for (const Phase& p : make_phases(s)) {
    if (signals.stopped()) break;
    rows.push_back(run_phase(p, s, rig));
    if (!s.as_json) {
      // Against the unloaded phase before it (the summary takes the one after it too).
      json shown = rows;
      add_ratios(shown);
      print_row(shown.back());
    }
  }
  twin.stop();
  loop.join();
  add_ratios(rows);
  if (!s.as_json) print_summary(rows);
  return {{"benchmark", "api_bench"},
          {"agents", s.agents},
          {"wrk_threads", s.wrk_threads},
          {"wrk_connections", s.wrk_connections},
          {"wrk_nice", s.wrk_nice},
          {"api_threads", s.api_threads},
          {"api_nice", s.api_priority.nice},
          {"api_policy", isac::api::worker_policy_name(s.api_priority.policy)},
          {"api_cpus", isac::process::cpu_list_text(s.api_priority.cpus)},
          {"loop_cpus", isac::process::cpu_list_text(s.loop_cpus)},
          {"wrk_cpus", isac::process::cpu_list_text(s.wrk_cpus)},
          {"stream_min_interval_ms", s.stream_min_interval_ms},
          {"serialize", serialize},
          {"phases", rows}};
}

}  // namespace

int main(int argc, char** argv) {
  isac::dds::StopForwarder<isac::twin::Twin> forward;
  isac::dds::StopSignal signals([&forward](int) { forward.stop(); });
  return isac::cli::run_with_exit_codes("api_bench", kUsage, [&] {
    const Settings s = parse_settings(argc, argv);
    isac::dds::set_log_identity("api_bench", false);
    // The twin's threads, its DDS participant and the agents spawned below inherit this set
    // (isac-twin --loop-cpus does the same); the API's threads pin themselves to --api-cpus.
    if (const std::string why = isac::process::pin_this_thread(s.loop_cpus); !why.empty()) {
      throw isac::cli::UsageError("--loop-cpus: " + why);
    }
    json doc = isac::scenario::load_validated_config(s.config_path).source;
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
    ao.threads = s.api_threads;
    ao.stream_clients = std::min(ao.stream_clients, s.api_threads - 1);
    ao.worker_priority = s.api_priority;
    isac::api::ApiServer server(api, history, ao, parts);
    const int domain = isac::process::reserve_dds_domain(1, 200);
    OnStateCost cost;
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
    o.on_state = [&api, &cost](const std::shared_ptr<const isac::msg::ScenarioState>& st) {
      const auto t0 = std::chrono::steady_clock::now();
      api.publish_state(st);
      cost.ns += static_cast<uint64_t>(
          std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count());
      ++cost.calls;
    };
    isac::twin::Twin twin(model, o);
    api.attach(&twin, doc, o.seed);
    const std::vector<pid_t> agents = spawn_agents(s, domain);
    json summary;
    {
      isac::dds::StopForwarder<isac::twin::Twin>::Live live(forward, twin);
      summary = measure(twin, Rig{twin, server.port(), agents, cost}, s, signals);
    }
    events.close();
    server.stop();
    api.detach();
    for (pid_t p : agents) {
      ::kill(p, SIGTERM);
      waitpid(p, nullptr, 0);
    }
    const auto c = twin.counters();
    summary["missed_actions"] = c.missed_actions();
    if (s.as_json) {
      std::cout << summary.dump() << "\n";
    } else {
      std::printf("missed actions %llu over %llu steps\n", static_cast<unsigned long long>(c.missed_actions()),
                  static_cast<unsigned long long>(c.steps()));
    }
    return 0;
  });
}
