// isac-twin: the lockstep digital twin as a DDS service. Runs until SIGINT/SIGTERM (or a
// CONTROL_STOP, or a stop command over HTTP), or, with --episodes N, plays N episodes with
// whatever agents join and prints the same JSON summary as `isac eval --json`. With --http
// HOST:PORT it serves the HTTP/JSON API (docs/api.md); a scenario PUT there starts a new run
// with that scenario at the next episode; runs, finished episodes and accepted scenario PUTs are
// then kept in the store --data DIR (default runs/twin), so they outlive a restart, and
// training and evaluation jobs run as `isac` child processes (services/jobs; on a clean stop
// their children get SIGTERM and the jobs stay running in the store, so a restart resumes them).
// docs/twin.md describes the contract. This file is wiring: the options (defaults from
// twin::TwinOptions), the HTTP side, and the loop over runs.
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "services/api/event_hub.hpp"
#include "services/api/run_history.hpp"
#include "services/api/server.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/cli/dds_environment.hpp"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/stop_signal.hpp"
#include "services/jobs/job_runner.hpp"
#include "services/process/cpu_set.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/memory_budget.hpp"
#include "services/store/store.hpp"
#include "services/twin/run_budget.hpp"
#include "services/twin/store_history.hpp"
#include "services/twin/twin.hpp"
#include "services/twin/twin_api.hpp"
#include "services/twin/twin_policy.hpp"

namespace {

// The folder of the host-wide domain locks (twin::DomainLock) when --lock-dir is not given.
const char* const kDefaultLockDir = "/tmp";

// The dashboard bundle --web serves by default: the checkout's web/dist (the build's bundle).
#ifndef ISAC_WEB_DIST_DIR
#define ISAC_WEB_DIST_DIR "web/dist"
#endif
const char* const kDefaultWebDir = ISAC_WEB_DIST_DIR;

// The training and evaluation jobs that may wait in the queue when --max-queued-jobs is not given.
constexpr int kDefaultMaxQueuedJobs = 32;

// The data folder with --http when --data is not given.
const char* const kDefaultDataDir = "runs/twin";

// The usage text, with the defaults of TwinOptions (the one place they are written).
std::string usage() {
  const isac::twin::TwinOptions d;
  const auto n = [](auto v) { return std::to_string(v); };
  return "isac-twin [--config FILE] [--domain N (" + n(d.domain) + ")] [--seed S (" + n(d.seed) +
         ")] [--episodes N (0: until stopped)]\n"
         "          [--deadline-ms D (" +
         n(d.deadline_ms) + ")] [--join-timeout-ms T (" + n(d.join_timeout_ms) + ")] [--resend-ms T (" +
         n(d.resend_ms) +
         ")] [--realtime]\n"
         "          [--label NAME (" +
         d.label + ")] [--discovery-ms T (" + n(d.discovery_ms) +
         "; 0: no one-twin-per-domain check)] [--lock-dir DIR (" + kDefaultLockDir +
         ")]\n"
         "          [--statistics] [--batched] [--shm] [--http HOST:PORT] [--api-token-file FILE] [--data DIR (" +
         kDefaultDataDir +
         ")]\n"
         "          [--models DIR (models)] [--web DIR] [--paused] [--security DIR] [--verbose]\n"
         "          [--allow-origin ORIGIN]... [--allow-host NAME]... [--max-queued-jobs N (" +
         n(kDefaultMaxQueuedJobs) +
         ")]\n"
         "          [--api-cpus LIST] [--loop-cpus LIST (the CPUs not in --api-cpus)]\n" +
         isac::cli::kDefaultConfigHelp + ".";
}

// Splits "HOST:PORT" (port 0 = a free one); throws a UsageError naming the option.
isac::api::ApiOptions http_options(const std::string& text) {
  const size_t colon = text.rfind(':');
  const std::string port = colon == std::string::npos ? "" : text.substr(colon + 1);
  std::string host = colon == std::string::npos ? "" : text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host.empty() || port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(port) > 65535) {
    throw isac::cli::UsageError("--http = " + text + ": expected HOST:PORT with PORT in [0, 65535] (0 = a free port)");
  }
  isac::api::ApiOptions o;
  o.host = host;
  o.port = std::stoi(port);
  return o;
}

// Everything the command line says: the twin's options and the program's own.
struct ProgramOptions {
  isac::twin::TwinOptions twin;
  std::string config_path, http, token_file, data_dir, models_arg, web_arg;
  bool data_given = false, verbose = false;
  // Origins and Host names the API serves besides its own (docs/api.md), and the job queue's cap.
  std::vector<std::string> allow_origins, allow_hosts;
  int max_queued_jobs = kDefaultMaxQueuedJobs;
  // CPUs of the API's threads and its jobs, and of everything else (the loop, DDS); empty: not
  // pinned (docs/api.md, "Options of isac-twin" and "Benchmark").
  isac::process::CpuList api_cpus, loop_cpus;
};

// Reads the command line (defaults from TwinOptions); throws a UsageError naming a bad option.
ProgramOptions parse_options(int argc, char** argv) {
  isac::cli::Args args(argc, argv, 1,
                       {"--config", "--domain", "--seed", "--episodes", "--deadline-ms", "--join-timeout-ms",
                        "--resend-ms", "--label", "--discovery-ms", "--http", "--api-token-file", "--data", "--models",
                        "--security", "--web", "--lock-dir", "--max-queued-jobs", "--api-cpus", "--loop-cpus"},
                       {"--realtime", "--statistics", "--verbose", "--paused", "--batched", "--shm"},
                       {"--allow-origin", "--allow-host"});
  ProgramOptions p;
  isac::twin::TwinOptions& o = p.twin;
  const isac::twin::TwinOptions d;
  p.config_path = args.text_or("--config", isac::cli::default_config_path());
  o.domain = static_cast<int>(args.integer_or("--domain", d.domain, 0, isac::dds::kMaxDomainId));
  o.seed = static_cast<uint64_t>(args.integer_or("--seed", static_cast<long>(d.seed), 0, 9223372036854775807L));
  o.episodes = args.integer_or("--episodes", d.episodes, 0, 1000000);
  o.deadline_ms = static_cast<int>(args.integer_or("--deadline-ms", d.deadline_ms, 1, 3600000));
  o.join_timeout_ms = static_cast<int>(args.integer_or("--join-timeout-ms", d.join_timeout_ms, 0, 3600000));
  o.resend_ms = static_cast<int>(args.integer_or("--resend-ms", d.resend_ms, 0, 3600000));
  o.discovery_ms = static_cast<int>(args.integer_or("--discovery-ms", d.discovery_ms, 0, 60000));
  o.realtime = args.has("--realtime");
  o.statistics = args.has("--statistics");
  o.batched_samples = args.has("--batched");
  o.start_paused = args.has("--paused");
  o.shared_memory = args.has("--shm");
  o.lock_dir = args.text_or("--lock-dir", kDefaultLockDir);
  o.label = args.text_or("--label", d.label);
  p.verbose = args.has("--verbose");
  p.http = args.text_or("--http", "");
  p.token_file = args.text_or("--api-token-file", "");
  const std::string data_arg = args.text_or("--data", "");
  p.data_given = !data_arg.empty();
  p.data_dir = p.data_given ? data_arg : kDefaultDataDir;
  p.models_arg = args.text_or("--models", "");
  const std::string security = args.text_or("--security", "");
  p.web_arg = args.text_or("--web", "");
  p.allow_origins = args.texts("--allow-origin");
  p.allow_hosts = args.texts("--allow-host");
  p.max_queued_jobs = static_cast<int>(args.integer_or("--max-queued-jobs", kDefaultMaxQueuedJobs, 1, 100000));
  p.api_cpus = isac::cli::parsed_or(args, "--api-cpus", isac::process::CpuList{}, isac::process::allowed_cpu_list);
  p.loop_cpus = isac::cli::parsed_or(args, "--loop-cpus", isac::process::CpuList{}, isac::process::allowed_cpu_list);
  args.finish();
  // The deployment's DDS settings (ISAC_DDS_*, ROS_DISCOVERY_SERVER) and DDS Security from the
  // identity folder (or $ISAC_DDS_SECURITY); a bad value or a missing file is named.
  o.dds = isac::cli::dds_settings_from_environment(security);
  if (p.http.empty() && (o.start_paused || !p.token_file.empty())) {
    throw isac::cli::UsageError(std::string(o.start_paused ? "--paused" : "--api-token-file") +
                                ": needs --http (nothing else can start or authorize the twin)");
  }
  if (p.http.empty() && !p.models_arg.empty()) {
    throw isac::cli::UsageError("--models = " + p.models_arg + ": needs --http (only the API activates checkpoints)");
  }
  if (p.http.empty() && !p.web_arg.empty()) {
    throw isac::cli::UsageError("--web = " + p.web_arg + ": needs --http (the dashboard is served by the API)");
  }
  if (p.http.empty() && !p.api_cpus.empty()) {
    throw isac::cli::UsageError("--api-cpus = " + isac::process::cpu_list_text(p.api_cpus) +
                                ": needs --http (it places the HTTP API's threads)");
  }
  if (p.http.empty() && p.data_given) {
    throw isac::cli::UsageError("--data = " + p.data_dir + ": needs --http (only the API's history is stored)");
  }
  return p;
}

// The HTTP side of the twin (with --http): the store and its history, the policy, the jobs,
// the live events and the server, made in this order and stopped in reverse.
struct HttpSide {
  std::unique_ptr<isac::store::Store> store;
  // This process's claim of the data folder (only the folder's sole twin closes runs).
  std::unique_ptr<isac::twin::DataFolderClaim> claim;
  std::unique_ptr<isac::twin::TwinPolicy> policy;
  std::unique_ptr<isac::jobs::JobRunner> jobs;
  std::unique_ptr<isac::api::EventHub> events;
  std::unique_ptr<isac::api::ApiServer> server;
  // Printed once the first run takes commands.
  std::string http_line;
};

// Opens the store of --data (a store that cannot be opened ends the program with its message)
// and claims the folder: runs a killed twin left open on it end now, as aborted at their
// last episode.
void open_store(const ProgramOptions& p, HttpSide& h) {
  if (p.http.empty()) return;
  h.store = isac::store::Store::open(p.data_dir);
  h.claim = std::make_unique<isac::twin::DataFolderClaim>(*h.store, p.data_dir);
  for (const isac::store::Run& r : h.claim->closed()) {
    isac::dds::log_line("run " + std::to_string(r.id) +
                        " was never ended (its twin was killed): closed as aborted at " + r.ended_at.value_or("?"));
  }
  if (!h.claim->held())
    isac::dds::log_line("warning: another isac-twin holds " + p.data_dir + ": open runs are left open");
}

// The live policy: activations are stored before they are offered; the newest is offered
// again after a restart.
std::unique_ptr<isac::twin::TwinPolicy> make_policy(const ProgramOptions& p, isac::twin::TwinApi& api,
                                                    isac::store::Store& store) {
  isac::twin::TwinPolicyOptions po;
  po.models_dir = p.models_arg.empty() ? "models" : p.models_arg;
  po.data_dir = p.data_dir;
  po.isac_program = isac::jobs::default_isac_program();
  auto policy = std::make_unique<isac::twin::TwinPolicy>(api, po);
  policy->set_recorder([&store](const isac::api::PolicyActivation& a, const std::string& path) {
    store.record_policy_activation({0, "", a.checkpoint, path, a.sha256, a.run_id, a.from_episode});
  });
  if (const auto stored = store.latest_policy_activation()) {
    std::string why;
    if (auto checkpoint = policy->reload(stored->checkpoint, stored->sha256, why)) {
      isac::dds::log_line("offering again policy " + stored->checkpoint + " (activated " + stored->at + ")");
      api.restore_policy(std::move(checkpoint));
    } else {
      isac::dds::log_line("warning: not offering again policy " + stored->checkpoint + " (activated " + stored->at +
                          "): " + why);
    }
  }
  return policy;
}

// Starts the jobs, the policy, the events and the server on `store` (with --http); the twin
// then keeps its state for the API and records its episodes there.
void start_http(const ProgramOptions& p, const nlohmann::json& first_scenario, isac::twin::TwinApi& api,
                isac::api::RunHistory& history, HttpSide& h) {
  api.set_scenario_recorder([store = h.store.get()](const nlohmann::json& scenario) {
    try {
      store->record_scenario_change(scenario, "api");
    } catch (const isac::store::StoreError& e) {
      if (isac::store::is_disk_full(e)) throw isac::api::StorageFull(e.what());  // 507
      throw;
    }
  });
  isac::jobs::JobRunnerOptions jo;
  jo.data_dir = p.data_dir;
  jo.isac_program = isac::jobs::default_isac_program();
  jo.checkpoint_folders = {p.models_arg.empty() ? "models" : p.models_arg};
  jo.max_queued = p.max_queued_jobs;
  jo.cpus = p.api_cpus;
  // The twin's scenario now; before the first run attaches, the one it starts with.
  jo.scenario = [&api, first = first_scenario] {
    nlohmann::json now = api.scenario();
    return now.is_object() ? now : first;
  };
  h.jobs = std::make_unique<isac::jobs::JobRunner>(*h.store, jo);
  isac::api::ApiOptions ao = http_options(p.http);
  if (!p.token_file.empty()) ao.token = isac::api::read_token_file(p.token_file);
  ao.web_dir = p.web_arg.empty() ? kDefaultWebDir : p.web_arg;
  ao.allowed_origins = p.allow_origins;
  ao.allowed_hosts = p.allow_hosts;
  ao.worker_priority.cpus = p.api_cpus;
  const bool loopback = ao.host == "127.0.0.1" || ao.host == "localhost" || ao.host == "::1";
  if (!loopback && ao.token.empty()) {
    isac::dds::log_line("warning: --http " + ao.host +
                        " is not loopback and no --api-token-file is set: anyone who reaches it can control the twin");
  }
  h.policy = make_policy(p, api, *h.store);
  h.events = std::make_unique<isac::api::EventHub>();
  api.set_events(h.events.get());
  // Job progress goes out on the stream as `event: training`.
  h.jobs->set_progress_listener([hub = h.events.get()](const nlohmann::json& job) { hub->publish("training", job); });
  isac::api::ApiParts parts;
  parts.events = h.events.get();
  parts.jobs = h.jobs.get();
  parts.policy = h.policy.get();
  h.server = std::make_unique<isac::api::ApiServer>(api, history, ao, parts);
  h.jobs->start();
  h.http_line =
      "HTTP API on " + h.server->url() + (ao.token.empty() ? "" : " (mutating routes and the stream need the token)");
  std::error_code web_error;
  isac::dds::log_line(std::filesystem::is_regular_file(ao.web_dir + "/index.html", web_error)
                          ? "dashboard at " + h.server->url() + "/ (from " + ao.web_dir + ")"
                          : "no dashboard: " + ao.web_dir +
                                " has no index.html (build it with scripts/build, which needs node and npm)");
}

// Logs a finished run's counters and step latency.
void log_run_totals(const isac::twin::Twin& twin) {
  isac::dds::log_line("counters " + isac::dds::to_json(twin.counters()).dump());
  const isac::twin::TwinTimings timings = twin.timings();
  if (timings.step_latency_ms.count() == 0) return;
  const auto& h = timings.step_latency_ms;
  isac::dds::log_line("step latency " + nlohmann::json{{"steps", h.count()},
                                                       {"p50_ms", h.quantile_ms(0.5)},
                                                       {"p90_ms", h.quantile_ms(0.9)},
                                                       {"p99_ms", h.quantile_ms(0.99)},
                                                       {"mean_ms", h.mean_ms()}}
                                            .dump());
}

// "uav.count = 300, targets.count = 100": the size of a scenario, for messages.
std::string scenario_size(const isac::sim::Config& config) {
  return "uav.count = " + std::to_string(config.uav.count) +
         ", targets.count = " + std::to_string(config.targets.count);
}

// Notes (log, status's last_run_error) that the run of `failed` could not start or went out of
// memory, and that the twin goes back to the scenario before it.
void note_run_failure(isac::twin::TwinApi& api, const isac::sim::Config& failed, const std::string& what) {
  const std::string message = isac::api::utc_now_rfc3339() + ": the run of the scenario put over HTTP (" +
                              scenario_size(failed) + ") could not go on: " + what +
                              "; playing the scenario before it again";
  isac::dds::log_line("error: " + message);
  api.note_run_failure(message);
}

// Plays runs until the last one ends: a scenario PUT over HTTP ends a run and starts the next
// with that scenario; returns every finished episode. A run that cannot be built (a failed
// allocation, DDS refusing an endpoint) or runs out of memory ends with an error, and the twin
// plays the scenario of the run before it again; the process ends only when there is none to
// go back to (the first run) or going back fails too.
std::vector<isac::sim::EpisodeResult> play_runs(isac::twin::TwinOptions o, isac::sim::Config config,
                                                const isac::dds::StopSignal& signals,
                                                isac::dds::StopForwarder<isac::twin::Twin>& forward,
                                                isac::twin::TwinApi& api, HttpSide& h) {
  // The scenarios of the last run that started and of the run before it.
  std::optional<isac::sim::Config> last_started, before_last;
  int failures_in_a_row = 0;
  std::vector<isac::sim::EpisodeResult> results;
  for (;;) {
    // A checkpoint activated over HTTP plays on in the runs that follow.
    o.policy = api.active_policy();
    std::unique_ptr<isac::twin::Twin> twin;
    try {
      const isac::sim::Model model = isac::sim::make_model(config);
      isac::twin::base_address_space_bytes();  // taken before the first run
      const isac::twin::ProcessMemory held = isac::twin::process_memory();
      if (isac::dds::log_verbose()) {
        isac::dds::log_line("before the run: " + isac::sim::format_bytes(held.resident_bytes) + " resident, " +
                            isac::sim::format_bytes(held.address_space_bytes) + " address space");
      }
      // Refused here rather than met half-built: Fast DDS terminates the process when it
      // cannot create a thread.
      isac::twin::check_twin_run_fits_now(model);
      twin = std::make_unique<isac::twin::Twin>(model, o);
    } catch (const std::exception& e) {
      if (!last_started || failures_in_a_row > 0) throw;  // nothing (left) to go back to
      note_run_failure(api, config, std::string("starting it failed: ") + e.what());
      ++failures_in_a_row;
      config = *last_started;
      continue;
    }
    before_last = last_started;
    last_started = config;
    api.attach(twin.get(), config.source, o.seed);
    if (!h.http_line.empty()) {
      isac::dds::log_line(h.http_line);
      h.http_line.clear();
    }
    std::vector<isac::sim::EpisodeResult> played;
    bool out_of_memory = false;
    try {
      isac::dds::StopForwarder<isac::twin::Twin>::Live live(forward, *twin);
      played = twin->run();
      failures_in_a_row = 0;
    } catch (const std::bad_alloc& e) {
      // Its finished episodes are in the store already (on_episode); the run ends here.
      if (!before_last || failures_in_a_row > 0) throw;
      note_run_failure(api, config, std::string("it ran out of memory: ") + e.what());
      ++failures_in_a_row;
      out_of_memory = true;
    }
    api.detach();
    results.insert(results.end(), played.begin(), played.end());
    log_run_totals(*twin);
    o.start_paused = twin->snapshot().paused;
    twin.reset();
    if (!h.server || signals.stopped() || api.stop_requested()) break;
    if (o.episodes > 0 && static_cast<long>(played.size()) >= o.episodes) break;
    std::optional<nlohmann::json> pending = api.take_pending_scenario();
    if (out_of_memory && !pending) {
      config = *before_last;
      continue;
    }
    if (!pending) break;
    // Validated by the API when it was put; a new run plays it.
    config = isac::sim::parse_config(*pending);
    o.seed = api.take_reset_seed().value_or(o.seed);
    if (o.episodes > 0) o.episodes -= static_cast<long>(played.size());
    isac::dds::log_line("starting a new run with the scenario put over HTTP");
  }
  return results;
}

// Pins this thread, and so every thread and DDS participant made after it, to --loop-cpus (by
// default the CPUs --api-cpus leaves); the API's threads and jobs pin themselves to --api-cpus.
void place_threads(ProgramOptions& p) {
  if (p.loop_cpus.empty() && !p.api_cpus.empty()) p.loop_cpus = isac::process::cpus_other_than(p.api_cpus);
  if (const std::string why = isac::process::pin_this_thread(p.loop_cpus); !why.empty()) {
    throw isac::cli::UsageError("--loop-cpus = " + isac::process::cpu_list_text(p.loop_cpus) + ": " + why);
  }
  if (p.loop_cpus.empty() && p.api_cpus.empty()) return;
  const auto where = [](const isac::process::CpuList& cpus) {
    return cpus.empty() ? std::string("every CPU of the process") : "CPU " + isac::process::cpu_list_text(cpus);
  };
  isac::dds::log_line("loop and DDS on " + where(p.loop_cpus) + "; HTTP API and jobs on " + where(p.api_cpus));
}

int run(int argc, char** argv, const isac::dds::StopSignal& signals,
        isac::dds::StopForwarder<isac::twin::Twin>& forward) {
  ProgramOptions p = parse_options(argc, argv);
  isac::dds::set_log_identity("isac-twin", p.verbose);
  place_threads(p);
  const isac::sim::Config config = isac::scenario::load_validated_config(p.config_path);
  // With --http the history is the store's (opened before anything plays); without, it is
  // kept in memory for nobody.
  HttpSide h;
  open_store(p, h);
  std::unique_ptr<isac::api::RunHistory> history;
  if (h.store) {
    history = std::make_unique<isac::twin::StoreRunHistory>(*h.store);
  } else {
    history = std::make_unique<isac::api::MemoryRunHistory>();
  }
  isac::twin::TwinApi api(*history, p.twin.label);
  if (h.store) {
    start_http(p, config.source, api, *history, h);
    p.twin.keep_state = true;
    p.twin.on_episode = [&api](const isac::twin::FinishedEpisode& e) { api.record(e); };
    p.twin.on_state = [&api](const std::shared_ptr<const isac::msg::ScenarioState>& s) { api.publish_state(s); };
  }
  // A start-up scenario whose states the API could not carry, or that does not fit, is refused at once.
  if (h.store) isac::twin::check_twin_run_fits(isac::sim::make_model(config));
  const std::vector<isac::sim::EpisodeResult> results = play_runs(p.twin, config, signals, forward, api, h);
  // Streams end with the hub (a clean end of their bodies), then the server stops.
  if (h.events) h.events->close();
  if (h.server) h.server->stop();
  // A clean stop: the children end, their jobs stay running in the store (a restart resumes them).
  if (h.jobs) h.jobs->stop();
  if (p.twin.episodes > 0) std::cout << isac::sim::summarize_episodes(p.twin.label, results).dump() << std::endl;
  if (signals.stopped()) isac::dds::log_line("stopped by signal " + std::to_string(signals.signal()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  isac::dds::StopForwarder<isac::twin::Twin> forward;
  isac::dds::StopSignal signals([&forward](int) { forward.stop(); });
  return isac::cli::run_with_exit_codes("isac-twin", usage(), [&] { return run(argc, argv, signals, forward); });
}
