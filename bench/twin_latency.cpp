// twin_latency: the lockstep step latency of the DDS twin, observations published -> every
// action back, with M isac-agent processes on loopback (one UAV each unless
// --uavs-per-agent), for each M of --agents (default 5,20,50); with --uavs, each UAV count of
// it split into contiguous ranges (--uav LOW-HIGH) over each process count of --agents. The twin runs in this
// process (isac_twin_core); the agents are the real isac-agent binary with a scripted
// policy or a checkpoint (--policy FILE.pt), so the number includes their inference. Prints p50/p90/p99 per M
// (from the twin's fixed-bucket histograms: within about 1.2 % of the exact nearest-rank value), plus
// what the twin spends writing the M observations and stepping the world model.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "agents/scripted/scripted.hpp"
#include "bench/proc_stat.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/cli/dds_environment.hpp"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/stop_signal.hpp"
#include "services/process/spawn.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/twin/twin.hpp"

namespace {

// Starts an agent process (output to `log`); returns its pid.
// The --security PKI folder ("" = security off).
std::string security_pki;
// --shm: the twin and the agents add Fast DDS's shared-memory transport (off by default:
// docs/twin.md, "Transport").
bool shared_memory = false;
// The twin's DDS settings (the environment's, with the PKI's twin identity under --security).
isac::dds::DdsSettings dds_settings;

pid_t spawn_agent(std::vector<std::string> args, const std::string& log) {
  if (!security_pki.empty()) {
    args.push_back("--security");
    args.push_back(security_pki + "/agent");
  }
  if (shared_memory) args.push_back("--shm");
  return isac::process::spawn_process(ISAC_AGENT_EXE, args, "/dev/null", log, /*append=*/true);
}

// CPU of the twin (this process) and of all agents at one moment, with the step count and
// the twin's timings then.
struct CpuMark {
  uint64_t steps = 0;
  double twin_ms = 0, agents_ms = 0;
  isac::twin::TwinTimings timings;
};

CpuMark mark(const isac::twin::Twin& twin, const std::vector<pid_t>& agents) {
  CpuMark m;
  m.timings = twin.timings();
  m.steps = twin.counters().steps();
  m.twin_ms = isac::bench::proc_cpu_ms(getpid());
  for (pid_t p : agents) m.agents_ms += isac::bench::proc_cpu_ms(p);
  return m;
}

// The --uav argument of each of `agents` processes sharing `uavs` UAVs: contiguous ranges
// ("0-33", "34-66", "67-99"), the first ones one UAV longer when they do not divide evenly.
std::vector<std::string> split_uavs(int uavs, int agents) {
  std::vector<std::string> ranges;
  int first = 0;
  for (int a = 0; a < agents; ++a) {
    const int count = uavs / agents + (a < uavs % agents ? 1 : 0);
    const int last = first + count - 1;
    ranges.push_back(count == 1 ? std::to_string(first) : std::to_string(first) + "-" + std::to_string(last));
    first = last + 1;
  }
  return ranges;
}

// One cell: `agents` processes serving `uavs` UAVs (split_uavs) for `steps` steps.
nlohmann::json measure(const nlohmann::json& base, int agents, int uavs, int steps, const std::string& policy,
                       bool batched, int domain, const std::string& log,
                       isac::dds::StopForwarder<isac::twin::Twin>& forward) {
  nlohmann::json doc = base;
  doc["uav"]["count"] = uavs;
  const int max_steps = std::min(steps, 100);
  doc["episode"]["max_steps"] = max_steps;
  const isac::sim::Model model = isac::sim::make_model(isac::sim::parse_config(doc));
  isac::twin::TwinOptions o;
  o.domain = domain;
  o.seed = 1;
  o.episodes = (steps + max_steps - 1) / max_steps;
  o.deadline_ms = 10000;
  o.join_timeout_ms = 120000;
  o.batched_samples = batched;
  o.shared_memory = shared_memory;
  o.dds = dds_settings;
  isac::twin::Twin twin(model, o);
  std::vector<pid_t> pids;
  // A policy name ending in ".pt" is a checkpoint: the learned swarm's inference is timed.
  const bool learned = policy.size() > 3 && policy.compare(policy.size() - 3, 3, ".pt") == 0;
  const std::vector<std::string> ranges = split_uavs(uavs, agents);
  for (const std::string& ids : ranges) {
    pids.push_back(spawn_agent(
        {learned ? "--checkpoint" : "--policy", policy, "--uav", ids, "--domain", std::to_string(domain), "--once"},
        log));
  }
  // Steady state: from step 10 (agents started, discovery done, the join wait and the
  // transports' warm-up over) to the end, for the CPU and the timings.
  CpuMark first;
  CpuMark last;
  {
    isac::dds::StopForwarder<isac::twin::Twin>::Live live(forward, twin);
    std::atomic<bool> done{false};
    std::thread sampler([&] {
      while (!done && twin.counters().steps() < 10) std::this_thread::sleep_for(std::chrono::milliseconds(2));
      first = mark(twin, pids);
    });
    twin.run();
    done = true;
    sampler.join();
    last = mark(twin, pids);
  }
  const double steady_steps = static_cast<double>(std::max<uint64_t>(1, last.steps - first.steps));
  for (pid_t p : pids) {
    ::kill(p, SIGTERM);
    waitpid(p, nullptr, 0);
  }
  // The agents' exit lines: "..., N decision batch(es) (...), U us per batch" (all steps).
  double decide_us_sum = 0;
  int decide_reports = 0;
  {
    std::ifstream in(log);
    for (std::string line; std::getline(in, line);) {
      const auto end = line.rfind(" us per batch");
      if (end == std::string::npos) continue;
      const auto start = line.rfind(", ", end);
      if (start == std::string::npos) continue;
      decide_us_sum += std::stod(line.substr(start + 2, end - start - 2));
      ++decide_reports;
    }
  }

  // Quantiles at bucket resolution (isac::twin::DurationHistogram, within about 1.2 %).
  const auto lat = last.timings.step_latency_ms.since(first.timings.step_latency_ms);
  const auto pub = last.timings.publish_ms.since(first.timings.publish_ms);
  const auto world = last.timings.world_step_ms.since(first.timings.world_step_ms);
  const auto c = twin.counters();
  return {{"agents", agents},
          {"uavs", uavs},
          {"uav_ranges", ranges},
          {"policy", policy},
          {"batched_samples", batched},
          {"shared_memory", shared_memory},
          {"steps_measured", lat.count()},
          {"p50_ms", lat.quantile_ms(0.5)},
          {"p90_ms", lat.quantile_ms(0.9)},
          {"p99_ms", lat.quantile_ms(0.99)},
          {"max_ms", lat.quantile_ms(1.0)},
          {"mean_ms", lat.mean_ms()},
          {"publish_observations_p50_ms", pub.quantile_ms(0.5)},
          {"world_step_p50_ms", world.quantile_ms(0.5)},
          {"twin_cpu_ms_per_step", (last.twin_ms - first.twin_ms) / steady_steps},
          {"agents_cpu_ms_per_step", (last.agents_ms - first.agents_ms) / steady_steps},
          {"agent_decision_ms_per_step", decide_reports > 0 ? decide_us_sum / decide_reports / 1000.0 : -1.0},
          {"missed_actions", c.missed_actions()},
          {"rejected", c.rejected_actions() + c.rejected_messages()},
          {"counters", isac::dds::to_json(c)}};
}

// The comma-separated positive integers of `flag` ("5,20,50").
std::vector<int> positive_list(const std::string& flag, const std::string& list) {
  std::vector<int> values;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');) {
    size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size() || v < 1) {
      throw isac::cli::UsageError(flag + " = \"" + list + "\": expected a comma-separated list of positive integers");
    }
    values.push_back(v);
  }
  if (values.empty()) {
    throw isac::cli::UsageError(flag + " = \"" + list + "\": expected a comma-separated list of positive integers");
  }
  return values;
}

}  // namespace

int main(int argc, char** argv) {
  isac::dds::StopForwarder<isac::twin::Twin> forward;
  isac::dds::StopSignal signals([&forward](int) { forward.stop(); });
  const char* const usage =
      "twin_latency [--agents 5,20,50] [--uavs-per-agent K | --uavs 20,50,100] [--steps N]\n"
      "             [--policy NAME|CHECKPOINT.pt] [--config FILE] [--security PKI] [--batched] [--shm] [--json]";
  return isac::cli::run_with_exit_codes("twin_latency", usage, [&] {
    isac::cli::Args args(argc, argv, 1,
                         {"--config", "--policy", "--agents", "--steps", "--uavs-per-agent", "--uavs", "--security"},
                         {"--json", "--batched", "--shm"});
    const std::string config_path = args.text_or("--config", isac::cli::default_config_path());
    const std::string list = args.text_or("--agents", "5,20,50");
    const int per_agent = static_cast<int>(args.integer_or("--uavs-per-agent", 1, 1, 100));
    const bool per_agent_given = !args.text_or("--uavs-per-agent", "").empty();
    const std::string uav_list = args.text_or("--uavs", "");
    const int steps = static_cast<int>(args.integer_or("--steps", 500, 20, 1000000));
    const std::string policy = args.text_or("--policy", "greedy");
    const bool json = args.has("--json");
    // The twin's batched samples (isac-twin --batched): one observation sample per step.
    const bool batched = args.has("--batched");
    // DDS Security: a folder of scripts/make-dds-pki (the twin uses PKI/twin, agents PKI/agent).
    security_pki = args.text_or("--security", "");
    shared_memory = args.has("--shm");
    args.finish();
    // The twin's DDS settings from the environment, with the PKI's twin identity.
    dds_settings = isac::cli::dds_settings_from_environment(security_pki.empty() ? "" : security_pki + "/twin");
    if (!policy.ends_with(".pt") && !isac::scripted::is_scripted_policy(policy))
      throw isac::cli::UsageError("--policy \"" + policy + "\": expected " +
                                  isac::scripted::scripted_policy_list("a checkpoint file (.pt)"));
    isac::dds::set_log_identity("twin_latency", false);
    const nlohmann::json base = isac::scenario::load_validated_config(config_path).source;
    const std::vector<int> counts = positive_list("--agents", list);
    // --uavs: M UAVs split over each --agents process count; otherwise --agents UAV-serving
    // processes of --uavs-per-agent UAVs each.
    if (!uav_list.empty() && per_agent_given) throw isac::cli::UsageError("give --uavs or --uavs-per-agent, not both");
    std::vector<std::pair<int, int>> cells;  // (UAVs, processes)
    if (uav_list.empty()) {
      for (int a : counts) cells.emplace_back(a * per_agent, a);
    } else {
      for (int m : positive_list("--uavs", uav_list)) {
        if (m < 2 || m > isac::sim::kMaxUavCount) {
          throw isac::cli::UsageError("--uavs " + std::to_string(m) + ": expected a UAV count from 2 to " +
                                      std::to_string(isac::sim::kMaxUavCount));
        }
        for (int a : counts) {
          if (a > m) {
            throw isac::cli::UsageError("--agents " + std::to_string(a) + ": expected at most --uavs " +
                                        std::to_string(m) + " processes (each serves at least one UAV)");
          }
          cells.emplace_back(m, a);
        }
      }
    }
    const std::string log = "/tmp/twin_latency_agents_" + std::to_string(getpid()) + ".log";
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& [uavs, agents] : cells) {
      if (signals.stopped()) break;
      const int domain = isac::process::reserve_dds_domain(1, 200);
      const std::string cell_log = log + "." + std::to_string(rows.size());
      std::remove(cell_log.c_str());
      const auto row = measure(base, agents, uavs, steps, policy, batched, domain, cell_log, forward);
      rows.push_back(row);
      if (!json) {
        std::printf(
            "%3d agent processes (%3d UAVs, %s%s): step latency p50 %.3f ms  p90 %.3f ms  p99 %.3f ms  max %.3f ms"
            "  (%d steps; twin writes observations %.3f ms, world step %.3f ms p50; CPU per step: twin %.2f ms,"
            " agents %.2f ms; decision %.3f ms per agent; missed %llu)\n",
            agents, uavs, policy.c_str(),
            batched         ? ", batched"
            : shared_memory ? ", shm"
                            : "",
            row["p50_ms"].get<double>(), row["p90_ms"].get<double>(), row["p99_ms"].get<double>(),
            row["max_ms"].get<double>(), row["steps_measured"].get<int>(),
            row["publish_observations_p50_ms"].get<double>(), row["world_step_p50_ms"].get<double>(),
            row["twin_cpu_ms_per_step"].get<double>(), row["agents_cpu_ms_per_step"].get<double>(),
            row["agent_decision_ms_per_step"].get<double>(),
            static_cast<unsigned long long>(row["missed_actions"].get<uint64_t>()));
        std::fflush(stdout);
      }
    }
    if (json) std::cout << nlohmann::json{{"benchmark", "twin_latency"}, {"results", rows}}.dump() << "\n";
    return 0;
  });
}
