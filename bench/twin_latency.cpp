// twin_latency: the lockstep step latency of the DDS twin, observations published -> every
// action back, with M isac-agent processes on loopback (one UAV each unless
// --uavs-per-agent), for each M of --agents (default 5,20,50). The twin runs in this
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
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/cli/validated_config.hpp"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/security.hpp"
#include "services/dds/stop_signal.hpp"
#include "services/sim/config.hpp"
#include "services/twin/twin.hpp"
#include "tests/support/spawn.hpp"

namespace {

// Starts an agent process (output to `log`); returns its pid.
// The --security PKI folder ("" = security off).
std::string security_pki;

pid_t spawn_agent(std::vector<std::string> args, const std::string& log) {
  if (!security_pki.empty()) {
    args.push_back("--security");
    args.push_back(security_pki + "/agent");
  }
  return isac::test_support::spawn_process(ISAC_AGENT_EXE, args, "/dev/null", log, /*append=*/true);
}

// CPU time (user + system) of process `pid` so far from /proc, in ms (0 when unreadable).
double proc_cpu_ms(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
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
  m.twin_ms = proc_cpu_ms(getpid());
  for (pid_t p : agents) m.agents_ms += proc_cpu_ms(p);
  return m;
}

nlohmann::json measure(const nlohmann::json& base, int agents, int per_agent, int steps, const std::string& policy,
                       int domain, const std::string& log, isac::dds::StopForwarder<isac::twin::Twin>& forward) {
  nlohmann::json doc = base;
  const int uavs = agents * per_agent;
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
  isac::twin::Twin twin(model, o);
  std::vector<pid_t> pids;
  for (int a = 0; a < agents; ++a) {
    std::string ids;
    for (int k = 0; k < per_agent; ++k) {
      if (k) ids += ',';
      ids += std::to_string(a * per_agent + k);
    }
    // A policy name ending in ".pt" is a checkpoint: the learned swarm's inference is timed.
    const bool learned = policy.size() > 3 && policy.compare(policy.size() - 3, 3, ".pt") == 0;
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

  // Quantiles at bucket resolution (isac::twin::DurationHistogram, within about 1.2 %).
  const auto lat = last.timings.step_latency_ms.since(first.timings.step_latency_ms);
  const auto pub = last.timings.publish_ms.since(first.timings.publish_ms);
  const auto world = last.timings.world_step_ms.since(first.timings.world_step_ms);
  const auto c = twin.counters();
  return {{"agents", agents},
          {"uavs", uavs},
          {"policy", policy},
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
          {"missed_actions", c.missed_actions()},
          {"rejected", c.rejected_actions() + c.rejected_messages()},
          {"counters", isac::dds::to_json(c)}};
}

}  // namespace

int main(int argc, char** argv) {
  isac::dds::StopForwarder<isac::twin::Twin> forward;
  isac::dds::StopSignal signals([&forward](int) { forward.stop(); });
  const char* const usage =
      "twin_latency [--agents 5,20,50] [--uavs-per-agent K] [--steps N] [--policy NAME|CHECKPOINT.pt] "
      "[--config FILE] [--security PKI] [--json]";
  return isac::cli::run_with_exit_codes("twin_latency", usage, [&] {
    isac::cli::Args args(argc, argv, 1,
                         {"--config", "--policy", "--agents", "--steps", "--uavs-per-agent", "--security"}, {"--json"});
    const std::string config_path = args.text_or("--config", isac::cli::default_config_path());
    const std::string list = args.text_or("--agents", "5,20,50");
    const int per_agent = static_cast<int>(args.integer_or("--uavs-per-agent", 1, 1, 100));
    const int steps = static_cast<int>(args.integer_or("--steps", 500, 20, 1000000));
    const std::string policy = args.text_or("--policy", "greedy");
    const bool json = args.has("--json");
    // DDS Security: a folder of scripts/make-dds-pki (the twin uses PKI/twin, agents PKI/agent).
    security_pki = args.text_or("--security", "");
    args.finish();
    if (!security_pki.empty()) isac::dds::set_security_dir(security_pki + "/twin");
    if (!policy.ends_with(".pt") && !isac::scripted::is_scripted_policy(policy))
      throw isac::cli::UsageError("--policy \"" + policy + "\": expected " +
                                  isac::scripted::scripted_policy_list("a checkpoint file (.pt)"));
    isac::dds::set_log_identity("twin_latency", false);
    const nlohmann::json base = isac::cli::load_validated_config(config_path).source;
    std::vector<int> counts;
    std::stringstream in(list);
    for (std::string item; std::getline(in, item, ',');) {
      size_t used = 0;
      int m = 0;
      try {
        m = std::stoi(item, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (item.empty() || used != item.size() || m < 1) {
        throw isac::cli::UsageError("--agents = \"" + list +
                                    "\": expected a comma-separated list of positive integers");
      }
      counts.push_back(m);
    }
    const std::string log = "/tmp/twin_latency_agents_" + std::to_string(getpid()) + ".log";
    nlohmann::json rows = nlohmann::json::array();
    for (int m : counts) {
      if (signals.stopped()) break;
      const int domain = isac::test_support::reserve_dds_domain(1, 200);
      const auto row = measure(base, m, per_agent, steps, policy, domain, log, forward);
      rows.push_back(row);
      if (!json) {
        std::printf(
            "M=%3d agents (%3d UAVs, %s): step latency p50 %.3f ms  p90 %.3f ms  p99 %.3f ms  max %.3f ms"
            "  (%d steps; twin writes observations %.3f ms, world step %.3f ms p50; CPU per step: twin %.2f ms,"
            " agents %.2f ms; missed %llu)\n",
            m, row["uavs"].get<int>(), policy.c_str(), row["p50_ms"].get<double>(), row["p90_ms"].get<double>(),
            row["p99_ms"].get<double>(), row["max_ms"].get<double>(), row["steps_measured"].get<int>(),
            row["publish_observations_p50_ms"].get<double>(), row["world_step_p50_ms"].get<double>(),
            row["twin_cpu_ms_per_step"].get<double>(), row["agents_cpu_ms_per_step"].get<double>(),
            static_cast<unsigned long long>(row["missed_actions"].get<uint64_t>()));
        std::fflush(stdout);
      }
    }
    if (json) std::cout << nlohmann::json{{"benchmark", "twin_latency"}, {"results", rows}}.dump() << "\n";
    return 0;
  });
}
