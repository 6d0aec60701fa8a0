// RunBudget: the memory a twin run takes, DDS side included (endpoints, samples, histories of
// every UAV's topics, the agents' answers), so that a scenario the twin cannot hold is refused
// (PUT /api/v1/scenario: 422 naming the figure and the limit) instead of ending the process in
// std::bad_alloc. The per-UAV cost is a fit to the twin's peak resident memory in real runs
// (isac-twin --episodes 1 with greedy agents, paper scenario, this build): M = 100: 390 MB,
// M = 300: 1,181 MB, M = 1000: 4,662 MB (docs/scale.md).
#pragma once

#include <string>

namespace isac::sim {
struct Model;
}

namespace isac::twin {

// Peak resident bytes of a twin run of `model`: 28 MB + 3.50 MB x M + 1.13 kB x M^2 (the fit
// above; M^2: every UAV's sample carries the others' messages) plus the world's arrays.
double twin_run_bytes(const sim::Model& model);

// Most bytes one state (GET /api/v1/state, one stream event) may have: 16 MiB.
inline constexpr double kMaxStateBytes = 16.0 * 1024 * 1024;

// Bytes of one state's JSON text: 2.8 kB + 177 B per target (measured at M = 5: q = 100:
// 20,527 B, q = 10,000: 1,774,618 B; the per-UAV part is not in it).
double state_bytes(const sim::Model& model);

// Throws api::ScenarioTooLarge naming targets.count when state_bytes(model) exceeds
// kMaxStateBytes (q = 10^6 made every state 179 MB), else when twin_run_bytes(model) exceeds sim::memory_limit():
// "uav.count = 1000: a twin run needs about 4.3 GiB (DDS endpoints, samples and histories of 1000 UAVs, and the world's
// arrays); this process may use 2.0 GiB (RLIMIT_AS)".
void check_twin_run_fits(const sim::Model& model);

}  // namespace isac::twin
