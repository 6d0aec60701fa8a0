// The isac subcommands. Each takes the argument vector after its own name and returns the
// process exit code; UsageError and ConfigError are reported by main.
#pragma once

#include <string>

namespace isac::cli {

// isac snapshot --input FILE [--config FILE]
int run_snapshot(int argc, char** argv, int first);
// isac eval --config FILE --policy NAME|CHECKPOINT [--comm MODE] [--power MODE] --episodes N --seed S [--json]
int run_eval(int argc, char** argv, int first);
// isac bench sim|train ... (train only with LibTorch)
int run_bench(int argc, char** argv, int first);
// isac train --config FILE --out DIR [--seed N] [--epochs N] [--resume DIR] (LibTorch builds)
int run_train(int argc, char** argv, int first);
// isac bench train [--envs N] [--updates N] [--json] [--config FILE] (LibTorch builds)
int run_bench_train(int argc, char** argv, int first);
// isac checkpoint FILE [--config FILE] [--json] (LibTorch builds)
int run_checkpoint(int argc, char** argv, int first);
// isac figures --out DIR [...] (LibTorch builds)
int run_figures(int argc, char** argv, int first);
// isac monitor [--domain N] [--uav ID] [--field NAME] [--count N] [--events] [--statistics] (DDS builds)
int run_monitor(int argc, char** argv, int first);

}  // namespace isac::cli
