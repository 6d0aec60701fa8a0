// isac-agent: serves one or more UAVs of the twin over DDS with a policy backend until
// SIGINT/SIGTERM. The twin is found by discovery (no configuration); a restarted twin is
// served as a new run. docs/twin.md describes the contract.
#include <iostream>
#include <string>

#ifdef ISAC_AGENT_WITH_POLICY
#include "agents/policy/process_settings.hpp"
#endif
#include "agents/scripted/scripted.hpp"
#include "agents/uav/agent.hpp"
#include "services/cli/args.hpp"
#include "services/cli/dds_environment.hpp"
#include "services/dds/health.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/stop_signal.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

namespace {

const std::string kUsage = "isac-agent (--policy " + isac::scripted::scripted_policy_choices() +
                           " | --checkpoint FILE) --uav ID|LOW-HIGH[,...] [--domain N]\n"
                           "           [--actions sampled|argmax] [--config FILE] [--security DIR] [--once]\n"
                           "           [--statistics] [--shm] [--verbose]";

int run(int argc, char** argv, isac::dds::StopForwarder<isac::uav::Agent>& forward) {
#ifdef ISAC_AGENT_WITH_POLICY
  // Before any Torch operation: the learned policy's sigmoid on AVX-512 where the CPU has it.
  isac::policy::prefer_avx512_kernels();
#endif
  isac::cli::Args args(argc, argv, 1,
                       {"--policy", "--checkpoint", "--domain", "--uav", "--config", "--security", "--actions"},
                       {"--once", "--statistics", "--verbose", "--shm"});
  isac::uav::AgentOptions o;
  o.backend.policy = args.text_or("--policy", "");
  o.backend.checkpoint = args.text_or("--checkpoint", "");
  o.backend.actions = args.text_or("--actions", "sampled");
  o.domain = static_cast<int>(args.integer_or("--domain", 0, 0, isac::dds::kMaxDomainId));
  const std::string uavs = args.text("--uav");
  o.config_path = args.text_or("--config", "");
  o.once = args.has("--once");
  o.statistics = args.has("--statistics");
  o.shared_memory = args.has("--shm");
  const bool verbose = args.has("--verbose");
  const std::string security = args.text_or("--security", "");
  args.finish();
  // The deployment's DDS settings (ISAC_DDS_*, ROS_DISCOVERY_SERVER) and DDS Security from the
  // identity folder (or $ISAC_DDS_SECURITY); a bad value or a missing file is named.
  o.dds = isac::cli::dds_settings_from_environment(security);
  if (o.backend.policy.empty() == o.backend.checkpoint.empty()) {
    throw isac::cli::UsageError("give exactly one of --policy and --checkpoint");
  }
  if (o.backend.actions != "sampled" && o.backend.actions != "argmax") {
    throw isac::cli::UsageError("--actions \"" + o.backend.actions + "\": expected sampled or argmax");
  }
  if (o.backend.checkpoint.empty() && o.backend.actions != "sampled") {
    throw isac::cli::UsageError("--actions applies to a learned policy (--checkpoint FILE) only");
  }
  if (o.backend.checkpoint.empty()) {
    if (!isac::scripted::is_scripted_policy(o.backend.policy))
      throw isac::cli::UsageError("--policy \"" + o.backend.policy + "\": expected " +
                                  isac::scripted::scripted_policy_list());
  }
  try {
    o.uav_ids = isac::uav::parse_uav_ids(uavs);
  } catch (const std::invalid_argument& e) {
    throw isac::cli::UsageError(std::string("--uav ") + e.what());
  }
  // The whole --config file (policy and train sections too), before any DDS endpoint exists.
  if (!o.config_path.empty()) isac::scenario::load_validated_config(o.config_path);
  isac::dds::set_log_identity("isac-agent[" + uavs + "]", verbose);
  isac::uav::Agent agent(o);
  {
    isac::dds::StopForwarder<isac::uav::Agent>::Live live(forward, agent);
    agent.run();
  }
  const auto c = agent.counters();
  isac::dds::log_line("answered " + std::to_string(c.answered) + " steps, " + std::to_string(c.resets) +
                      " episode starts, " + std::to_string(c.runs) + " run(s); rejected " +
                      std::to_string(c.rejected_observations) + ", stale " + std::to_string(c.stale_observations) +
                      " observations; " + std::to_string(c.dds_faults) + " DDS faults; " +
                      std::to_string(c.foreign_observations) + " observations of other runs ignored; " +
                      std::to_string(c.batches) + " decision batch(es) (one per step with all served UAVs in), " +
                      std::to_string(c.batches > 0 ? c.decide_ns / 1000 / c.batches : 0) + " us per batch");
  // With --once, a run in which a given UAV went unserved is a failure.
  return o.once && c.unserved_runs > 0 ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  isac::dds::StopForwarder<isac::uav::Agent> forward;
  isac::dds::StopSignal signals([&forward](int) { forward.stop(); });
  return isac::cli::run_with_exit_codes("isac-agent", kUsage, [&] { return run(argc, argv, forward); });
}
