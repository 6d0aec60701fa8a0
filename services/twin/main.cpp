// isac-twin: the lockstep digital twin as a DDS service. Runs until SIGINT/SIGTERM (or a
// CONTROL_STOP, or a stop command over HTTP), or, with --episodes N, plays N episodes with
// whatever agents join and prints the same JSON summary as `isac eval --json`. With --http
// HOST:PORT it serves the HTTP/JSON API (docs/api.md); a scenario PUT there starts a new run
// with that scenario at the next episode; runs, finished episodes and accepted scenario PUTs are
// then kept in the store --data DIR (default runs/twin), so they outlive a restart, and
// training and evaluation jobs run as `isac` child processes (services/jobs; on a clean stop
// their children get SIGTERM and the jobs stay running in the store, so a restart resumes them).
// docs/twin.md describes the contract.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "services/api/event_hub.hpp"
#include "services/api/server.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/cli/validated_config.hpp"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/security.hpp"
#include "services/dds/stop_signal.hpp"
#include "services/jobs/job_runner.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/store/store.hpp"
#include "services/twin/store_history.hpp"
#include "services/twin/twin.hpp"
#include "services/twin/twin_api.hpp"
#include "services/twin/twin_policy.hpp"

namespace {

const char* const kUsage =
    "isac-twin [--config FILE] [--domain N] [--seed S] [--episodes N] [--deadline-ms D] [--realtime]\n"
    "          [--join-timeout-ms T] [--resend-ms T] [--label NAME] [--discovery-ms T] [--statistics]\n"
    "          [--batched] [--http HOST:PORT] [--api-token-file FILE] [--data DIR] [--models DIR] [--web DIR] "
    "[--paused]\n"
    "          [--security DIR] [--verbose] [--allow-origin ORIGIN]... [--allow-host NAME]... [--max-queued-jobs N]";

// The dashboard bundle --web serves by default: the checkout's web/dist (the build's bundle).
#ifndef ISAC_WEB_DIST_DIR
#define ISAC_WEB_DIST_DIR "web/dist"
#endif
const char* const kDefaultWebDir = ISAC_WEB_DIST_DIR;

// The data folder with --http when --data is not given.
const char* const kDefaultDataDir = "runs/twin";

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

int run(int argc, char** argv, const isac::dds::StopSignal& signals,
        isac::dds::StopForwarder<isac::twin::Twin>& forward) {
  isac::cli::Args args(
      argc, argv, 1,
      {"--config", "--domain", "--seed", "--episodes", "--deadline-ms", "--join-timeout-ms", "--resend-ms", "--label",
       "--discovery-ms", "--http", "--api-token-file", "--data", "--models", "--security", "--web", "--max-queued-jobs"},
      {"--realtime", "--statistics", "--verbose", "--paused", "--batched"}, {"--allow-origin", "--allow-host"});
  isac::twin::TwinOptions o;
  const std::string config_path = args.text_or("--config", isac::cli::default_config_path());
  o.domain = static_cast<int>(args.integer_or("--domain", 0, 0, isac::dds::kMaxDomainId));
  o.seed = static_cast<uint64_t>(args.integer_or("--seed", 1, 0, 9223372036854775807L));
  o.episodes = args.integer_or("--episodes", 0, 0, 1000000);
  o.deadline_ms = static_cast<int>(args.integer_or("--deadline-ms", 200, 1, 3600000));
  o.join_timeout_ms = static_cast<int>(args.integer_or("--join-timeout-ms", 10000, 0, 3600000));
  o.resend_ms = static_cast<int>(args.integer_or("--resend-ms", 250, 0, 3600000));
  o.discovery_ms = static_cast<int>(args.integer_or("--discovery-ms", 1000, 0, 60000));
  o.realtime = args.has("--realtime");
  o.statistics = args.has("--statistics");
  o.batched_samples = args.has("--batched");
  o.start_paused = args.has("--paused");
  const bool verbose = args.has("--verbose");
  const std::string label = args.text_or("--label", "dds");
  const std::string http = args.text_or("--http", "");
  const std::string token_file = args.text_or("--api-token-file", "");
  const std::string data_arg = args.text_or("--data", "");
  const bool data_given = !data_arg.empty();
  const std::string data_dir = data_given ? data_arg : kDefaultDataDir;
  const std::string models_arg = args.text_or("--models", "");
  const std::string security = args.text_or("--security", "");
  const std::string web_arg = args.text_or("--web", "");
  // Origins and Host names the API serves besides its own (docs/api.md), and the job queue's cap.
  const std::vector<std::string> allow_origins = args.texts("--allow-origin"), allow_hosts = args.texts("--allow-host");
  const int max_queued_jobs = static_cast<int>(args.integer_or("--max-queued-jobs", 32, 1, 100000));
  o.label = label;
  args.finish();
  isac::dds::set_log_identity("isac-twin", verbose);
  // DDS Security from the identity folder (or $ISAC_DDS_SECURITY); a missing file is named.
  if (!security.empty()) isac::dds::set_security_dir(security);
  if (http.empty() && (o.start_paused || !token_file.empty())) {
    throw isac::cli::UsageError(std::string(o.start_paused ? "--paused" : "--api-token-file") +
                                ": needs --http (nothing else can start or authorize the twin)");
  }
  if (http.empty() && !models_arg.empty()) {
    throw isac::cli::UsageError("--models = " + models_arg + ": needs --http (only the API activates checkpoints)");
  }
  if (http.empty() && !web_arg.empty()) {
    throw isac::cli::UsageError("--web = " + web_arg + ": needs --http (the dashboard is served by the API)");
  }
  if (http.empty() && data_given) {
    throw isac::cli::UsageError("--data = " + data_dir + ": needs --http (only the API's history is stored)");
  }
  isac::sim::Config config = isac::cli::load_validated_config(config_path);
  nlohmann::json config_document = config.source;

  // With --http the history is the store's (opened before anything plays; a store that cannot
  // be opened ends the program with its message); without, it is kept in memory for nobody.
  std::unique_ptr<isac::store::Store> store;
  std::unique_ptr<isac::api::RunHistory> history_owner;
  std::unique_ptr<isac::twin::DataFolderClaim> claim;
  if (!http.empty()) {
    store = isac::store::Store::open(data_dir);
    // Runs a killed twin left open on this folder end now, as aborted at their last episode.
    claim = std::make_unique<isac::twin::DataFolderClaim>(*store, data_dir);
    for (const isac::store::Run& r : claim->closed()) {
      isac::dds::log_line("run " + std::to_string(r.id) + " was never ended (its twin was killed): closed as aborted at " +
                          r.ended_at.value_or("?"));
    }
    if (!claim->held()) isac::dds::log_line("warning: another isac-twin holds " + data_dir + ": open runs are left open");
    history_owner = std::make_unique<isac::twin::StoreRunHistory>(*store);
  } else {
    history_owner = std::make_unique<isac::api::MemoryRunHistory>();
  }
  isac::api::RunHistory& history = *history_owner;
  isac::twin::TwinApi api(history, label);
  if (store) {
    api.set_scenario_recorder([&store](const nlohmann::json& scenario) {
      try {
        store->record_scenario_change(scenario, "api");
      } catch (const isac::store::StoreError& e) {
        if (isac::store::is_disk_full(e)) throw isac::api::StorageFull(e.what());  // 507
        throw;
      }
    });
  }
  std::unique_ptr<isac::twin::TwinPolicy> policy;
  // With --http, the training and evaluation jobs on the store (started with the server).
  std::unique_ptr<isac::jobs::JobRunner> jobs;
  if (store) {
    isac::jobs::JobRunnerOptions jo;
    jo.data_dir = data_dir;
    jo.isac_program = isac::jobs::default_isac_program();
    jo.checkpoint_folders = {models_arg.empty() ? "models" : models_arg};
    jo.max_queued = max_queued_jobs;
    // The twin's scenario now; before the first run attaches, the one it starts with.
    jo.scenario = [&api, first = config_document] {
      nlohmann::json now = api.scenario();
      return now.is_object() ? now : first;
    };
    jobs = std::make_unique<isac::jobs::JobRunner>(*store, jo);
  }
  // The live events of GET /api/v1/stream (with --http).
  std::unique_ptr<isac::api::EventHub> events;
  std::unique_ptr<isac::api::ApiServer> server;
  // Printed once the first run takes commands.
  std::string http_line;
  if (!http.empty()) {
    isac::api::ApiOptions ao = http_options(http);
    if (!token_file.empty()) ao.token = isac::api::read_token_file(token_file);
    ao.web_dir = web_arg.empty() ? kDefaultWebDir : web_arg;
    ao.allowed_origins = allow_origins;
    ao.allowed_hosts = allow_hosts;
    const bool loopback = ao.host == "127.0.0.1" || ao.host == "localhost" || ao.host == "::1";
    if (!loopback && ao.token.empty()) {
      isac::dds::log_line(
          "warning: --http " + ao.host +
          " is not loopback and no --api-token-file is set: anyone who reaches it can control the twin");
    }
    isac::twin::TwinPolicyOptions po;
    po.models_dir = models_arg.empty() ? "models" : models_arg;
    po.data_dir = data_dir;
    po.isac_program = isac::jobs::default_isac_program();
    policy = std::make_unique<isac::twin::TwinPolicy>(api, po);
    // Activations are stored before they are offered; the newest is offered again after a restart.
    policy->set_recorder([&store](const isac::api::PolicyActivation& a, const std::string& path) {
      store->record_policy_activation({0, "", a.checkpoint, path, a.sha256, a.run_id, a.from_episode});
    });
    if (const auto stored = store->latest_policy_activation()) {
      std::string why;
      if (auto checkpoint = policy->reload(stored->checkpoint, stored->sha256, why)) {
        isac::dds::log_line("offering again policy " + stored->checkpoint + " (activated " + stored->at + ")");
        api.restore_policy(std::move(checkpoint));
      } else {
        isac::dds::log_line("warning: not offering again policy " + stored->checkpoint + " (activated " + stored->at +
                            "): " + why);
      }
    }
    events = std::make_unique<isac::api::EventHub>();
    api.set_events(events.get());
    // Job progress goes out on the stream as `event: training`.
    jobs->set_progress_listener([hub = events.get()](const nlohmann::json& job) { hub->publish("training", job); });
    isac::api::ApiParts parts;
    parts.events = events.get();
    parts.jobs = jobs.get();
    parts.policy = policy.get();
    server = std::make_unique<isac::api::ApiServer>(api, history, ao, parts);
    jobs->start();
    http_line =
        "HTTP API on " + server->url() + (ao.token.empty() ? "" : " (mutating routes and the stream need the token)");
    std::error_code web_error;
    isac::dds::log_line(std::filesystem::is_regular_file(ao.web_dir + "/index.html", web_error)
                            ? "dashboard at " + server->url() + "/ (from " + ao.web_dir + ")"
                            : "no dashboard: " + ao.web_dir +
                                  " has no index.html (build it with scripts/build, which needs node and npm)");
    o.keep_state = true;
    o.on_episode = [&api](const isac::twin::FinishedEpisode& e) { api.record(e); };
    o.on_state = [&api](const std::shared_ptr<const isac::msg::ScenarioState>& s) { api.publish_state(s); };
  }
  const bool summary = o.episodes > 0;
  std::vector<isac::sim::EpisodeResult> results;
  for (;;) {
    const isac::sim::Model model = isac::sim::make_model(config);
    // A checkpoint activated over HTTP plays on in the runs that follow.
    o.policy = api.active_policy();
    isac::twin::Twin twin(model, o);
    api.attach(&twin, config_document, o.seed);
    if (!http_line.empty()) {
      isac::dds::log_line(http_line);
      http_line.clear();
    }
    std::vector<isac::sim::EpisodeResult> played;
    {
      isac::dds::StopForwarder<isac::twin::Twin>::Live live(forward, twin);
      played = twin.run();
    }
    api.detach();
    results.insert(results.end(), played.begin(), played.end());
    isac::dds::log_line("counters " + isac::dds::to_json(twin.counters()).dump());
    const isac::twin::TwinTimings timings = twin.timings();
    if (timings.step_latency_ms.count() > 0) {
      const auto& h = timings.step_latency_ms;
      isac::dds::log_line("step latency " + nlohmann::json{{"steps", h.count()},
                                                           {"p50_ms", h.quantile_ms(0.5)},
                                                           {"p90_ms", h.quantile_ms(0.9)},
                                                           {"p99_ms", h.quantile_ms(0.99)},
                                                           {"mean_ms", h.mean_ms()}}
                                                .dump());
    }
    if (!server || signals.stopped() || api.stop_requested()) break;
    if (o.episodes > 0 && static_cast<long>(results.size()) >= o.episodes) break;
    std::optional<nlohmann::json> pending = api.take_pending_scenario();
    if (!pending) break;
    // Validated by the API when it was put; a new run plays it.
    config = isac::sim::parse_config(*pending);
    config_document = *pending;
    o.seed = api.take_reset_seed().value_or(o.seed);
    if (o.episodes > 0) o.episodes -= static_cast<long>(played.size());
    o.start_paused = twin.snapshot().paused;
    isac::dds::log_line("starting a new run with the scenario put over HTTP");
  }
  // Streams end with the hub (a clean end of their bodies), then the server stops.
  if (events) events->close();
  if (server) server->stop();
  // A clean stop: the children end, their jobs stay running in the store (a restart resumes them).
  if (jobs) jobs->stop();
  if (summary) {
    std::cout << isac::sim::summarize_episodes(label, results).dump() << std::endl;
  }
  if (signals.stopped()) isac::dds::log_line("stopped by signal " + std::to_string(signals.signal()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  isac::dds::StopForwarder<isac::twin::Twin> forward;
  isac::dds::StopSignal signals([&forward](int) { forward.stop(); });
  const std::string usage = std::string(kUsage) + "\n" + isac::cli::kDefaultConfigHelp + ".";
  return isac::cli::run_with_exit_codes("isac-twin", usage, [&] { return run(argc, argv, signals, forward); });
}
