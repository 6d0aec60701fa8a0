// isac: the project's command line. `isac help` lists the subcommands; docs/cli.md has them all.
#include <cstring>
#include <iostream>
#include <string>

#include "agents/scripted/scripted.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "tools/isac/commands.hpp"

namespace {

struct Subcommand {
  const char* name;
  std::string usage;
  int (*run)(int, char**, int);
};

const Subcommand kSubcommands[] = {
    {"snapshot", "isac snapshot --input FILE [--config FILE]", isac::cli::run_snapshot},
    {"eval",
     "isac eval --policy " + isac::scripted::scripted_policy_choices() +
         "|CHECKPOINT [--comm channel|none|perfect] "
         "[--power learned|max] [--actions sampled|argmax] [--config FILE] [--episodes N] [--seed S] [--json]",
     isac::cli::run_eval},
    {"bench",
     "isac bench sim [--envs N] [--uavs M] [--targets q] [--steps S] [--json] [--config FILE]\n"
     "  isac bench train [--envs N] [--updates N] [--threads N] [--rollout-threads N] [--seed S] [--json]\n"
     "                   [--config FILE]  (threads: default every core)",
     isac::cli::run_bench},
#ifdef ISAC_WITH_DDS
    {"monitor",
     "isac monitor [--domain N] [--uav ID] [--field NAME] [--count N] [--events] [--agents] [--mode] [--statistics]\n"
     "               [--security DIR]",
     isac::cli::run_monitor},
#endif
#ifdef ISAC_HAVE_TORCH
    {"train",
     "isac train --config FILE --out DIR [--seed N] [--epochs N] [--resume DIR]\n"
     "             [--world-size N --rank R --master HOST:PORT] [--dist-timeout-s S]\n"
     "             (defaults: WORLD_SIZE, RANK, MASTER_ADDR, MASTER_PORT; docs/scale.md)",
     isac::cli::run_train},
    {"checkpoint", "isac checkpoint FILE [--config FILE] [--json]", isac::cli::run_checkpoint},
    {"figures",
     "isac figures --out DIR [--config FILE] [--moving-config FILE] [--clusters-config FILE]\n"
     "             [--corridors-config FILE] [--only paper,moving,clusters,corridors] [--epochs N] [--seeds N]\n"
     "             [--episodes-per-epoch N] [--eval-seeds N] [--eval-episodes N] [--jobs N] [--quick]",
     isac::cli::run_figures},
#endif
};

void print_help(std::ostream& out) {
  out << "isac: UAV-swarm bistatic ISAC digital twin\n\nusage:\n";
  for (const auto& c : kSubcommands) out << "  " << c.usage << "\n";
  out << "\n" << isac::cli::kDefaultConfigHelp << ".\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "help") || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    print_help(argc < 2 ? std::cerr : std::cout);
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : kSubcommands) {
    if (c.name != std::string(argv[1])) continue;
    const std::string usage = c.usage + "\n" + isac::cli::kDefaultConfigHelp + ".";
    return isac::cli::run_with_exit_codes(std::string("isac ") + c.name, usage, [&] { return c.run(argc, argv, 2); });
  }
  std::cerr << "isac: unknown subcommand \"" << argv[1] << "\"\n";
  print_help(std::cerr);
  return 2;
}
