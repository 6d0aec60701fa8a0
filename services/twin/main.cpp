// isac-twin: the lockstep digital twin as a DDS service. Runs until SIGINT/SIGTERM (or a
// CONTROL_STOP), or, with --episodes N, plays N episodes with whatever agents join and
// prints the same JSON summary as `isac eval --json`. docs/twin.md describes the contract.
#include <iostream>
#include <string>

#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/cli/validated_config.hpp"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/stop_signal.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/twin/twin.hpp"

namespace {

const char* const kUsage =
    "isac-twin [--config FILE] [--domain N] [--seed S] [--episodes N] [--deadline-ms D] [--realtime]\n"
    "          [--join-timeout-ms T] [--resend-ms T] [--label NAME] [--discovery-ms T] [--statistics]\n"
    "          [--verbose]";

int run(int argc, char** argv, const isac::dds::StopSignal& signals,
        isac::dds::StopForwarder<isac::twin::Twin>& forward) {
  isac::cli::Args args(argc, argv, 1,
                       {"--config", "--domain", "--seed", "--episodes", "--deadline-ms", "--join-timeout-ms",
                        "--resend-ms", "--label", "--discovery-ms"},
                       {"--realtime", "--statistics", "--verbose"});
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
  const bool verbose = args.has("--verbose");
  const std::string label = args.text_or("--label", "dds");
  o.label = label;
  args.finish();
  isac::dds::set_log_identity("isac-twin", verbose);
  const isac::sim::Model model = isac::sim::make_model(isac::cli::load_validated_config(config_path));
  isac::twin::Twin twin(model, o);
  std::vector<isac::sim::EpisodeResult> results;
  {
    isac::dds::StopForwarder<isac::twin::Twin>::Live live(forward, twin);
    results = twin.run();
  }
  isac::dds::log_line("counters " + isac::dds::to_json(twin.counters()).dump());
  if (o.episodes > 0) std::cout << isac::sim::summarize_episodes(label, results).dump() << std::endl;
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
