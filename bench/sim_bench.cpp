// sim_bench: env-steps/s of the world model on one thread. Args are (envs, uavs, targets).
// A step: every UAV moved, all M*K*q sensing links and M*(M-1) radio links evaluated, the
// observations and adapted messages built.
#include <benchmark/benchmark.h>

#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/throughput.hpp"
#include "services/sim/world.hpp"

namespace {

void BM_WorldStep(benchmark::State& bm) {
  isac::sim::Config config = isac::scenario::load_validated_config(isac::cli::default_config_path());
  const int envs = static_cast<int>(bm.range(0));
  config.uav.count = static_cast<int>(bm.range(1));
  config.targets.count = static_cast<int>(bm.range(2));
  const isac::sim::Model model = isac::sim::make_model(config);
  auto state = isac::sim::make_batch_state(model, envs);
  auto actions = isac::sim::make_batch_actions(model, envs);
  isac::sim::Rng rng(7);
  isac::sim::reset_all(model, state, 7);
  long episode = envs;
  for (auto _ : bm) {
    isac::sim::randomize_actions(model, actions, rng);
    isac::sim::step(model, state, actions);
    for (int e = 0; e < envs; ++e)
      if (state.done[e]) isac::sim::reset_env(model, state, e, isac::sim::episode_world_seed(7, episode++));
  }
  bm.counters["env_steps_per_s"] =
      benchmark::Counter(static_cast<double>(bm.iterations()) * envs, benchmark::Counter::kIsRate);
}

}  // namespace

// The paper's scenario (M=5, K=4, q=100) with 1 and 64 environments.
BENCHMARK(BM_WorldStep)->Args({1, 5, 100})->Args({64, 5, 100});
// Growth with the number of targets.
BENCHMARK(BM_WorldStep)->Args({1, 5, 10})->Args({1, 5, 1000});
// Growth with the number of UAVs.
BENCHMARK(BM_WorldStep)->Args({1, 20, 100})->Args({1, 100, 100});

BENCHMARK_MAIN();
