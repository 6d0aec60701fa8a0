// MemoryBudget: what a batch of environments will allocate, and whether this process can be
// given that much. make_batch_state checks before allocating, so a scenario whose arrays do
// not fit (e.g. 10,000 base stations x 10^6 targets) is refused with the memory it would need
// and the fields that size it, never ends in std::bad_alloc.
#pragma once

#include <string>

namespace isac::sim {

struct Model;

// Bytes the arrays of make_batch_state(model, num_envs) and make_batch_actions(model,
// num_envs) allocate (double: no overflow at the validator's maxima).
double batch_state_bytes(const Model& model, int num_envs);

// The memory this process may use and what sets it.
struct MemoryLimit {
  // Bytes.
  double bytes = 0;
  // "physical memory", "cgroup memory.max", "RLIMIT_AS" or "RLIMIT_DATA": the smallest one.
  std::string source;
};

// Physical memory (sysconf(_SC_PHYS_PAGES) * page size), lowered by the cgroup's memory
// limit (v2 memory.max, v1 memory.limit_in_bytes) and the address-space and data-segment
// limits (ulimit -v, -d) where these are set.
MemoryLimit memory_limit();

// Throws ConfigError when batch_state_bytes(model, num_envs) exceeds memory_limit():
// "uav.count = M, base_stations = K, targets.count = q, uav.q_max = Q, comm.message_size = s:
// the world's arrays need 149.0 GiB for 1 environment; this process may use 23.4 GiB
// (physical memory)".
void check_batch_state_fits(const Model& model, int num_envs);

// "23.4 GiB", "512.0 MiB", "880 B": binary units, one decimal.
std::string format_bytes(double bytes);

}  // namespace isac::sim
