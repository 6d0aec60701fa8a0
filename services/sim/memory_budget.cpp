// Counts the arrays of make_batch_state and make_batch_actions from their table (batch_buffers.hpp).
#include "services/sim/memory_budget.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>

#include <sys/resource.h>

#include "services/sim/batch_buffers.hpp"
#include "services/sim/json_reader.hpp"
#include "services/sim/world.hpp"

namespace isac::sim {

namespace {

// Bytes of one element of a vector member.
template <typename Vector>
constexpr double element_bytes(const Vector&) {
  return static_cast<double>(sizeof(typename Vector::value_type));
}

// The first number in a cgroup limit file ("max" or a missing file: none, 0).
double cgroup_limit_bytes(const char* path) {
  std::ifstream in(path);
  double value = 0;
  if (!(in >> value)) return 0;
  return value;
}

}  // namespace

double batch_state_bytes(const Model& model, int num_envs) {
  double per_env = 0;
  const auto count = [&per_env](const char*, const auto& buffer, size_t per_env_count, const auto&) {
    per_env += static_cast<double>(per_env_count) * element_bytes(buffer);
  };
  const BatchState state;
  const BatchActions actions;
  for_each_batch_buffer(model, state, count);
  for_each_action_buffer(model, actions, count);
  return static_cast<double>(num_envs) * per_env;
}

MemoryLimit memory_limit() {
  MemoryLimit limit;
  const long pages = sysconf(_SC_PHYS_PAGES), page_size = sysconf(_SC_PAGE_SIZE);
  limit.bytes = pages > 0 && page_size > 0 ? static_cast<double>(pages) * static_cast<double>(page_size) : 1e30;
  limit.source = "physical memory";
  const auto lower = [&limit](double bytes, const char* source) {
    if (bytes > 0 && bytes < limit.bytes) {
      limit.bytes = bytes;
      limit.source = source;
    }
  };
  lower(cgroup_limit_bytes("/sys/fs/cgroup/memory.max"), "cgroup memory.max");
  lower(cgroup_limit_bytes("/sys/fs/cgroup/memory/memory.limit_in_bytes"), "cgroup memory.limit_in_bytes");
  for (const auto& [resource, name] :
       {std::pair{RLIMIT_AS, "RLIMIT_AS (ulimit -v)"}, std::pair{RLIMIT_DATA, "RLIMIT_DATA (ulimit -d)"}}) {
    rlimit r{};
    if (getrlimit(resource, &r) == 0 && r.rlim_cur != RLIM_INFINITY) lower(static_cast<double>(r.rlim_cur), name);
  }
  return limit;
}

std::string format_bytes(double bytes) {
  const char* const units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  int unit = 0;
  while (bytes >= 1024 && unit < 6) {
    bytes /= 1024;
    ++unit;
  }
  char text[64];
  std::snprintf(text, sizeof text, unit == 0 ? "%.0f %s" : "%.1f %s", bytes, units[unit]);
  return text;
}

void check_batch_state_fits(const Model& model, int num_envs) {
  const double need = batch_state_bytes(model, num_envs);
  const MemoryLimit limit = memory_limit();
  if (need <= limit.bytes) return;
  std::string message = "uav.count = " + std::to_string(model.num_uavs);
  message += ", base_stations = " + std::to_string(model.num_bs) + " entries";
  message += ", targets.count = " + std::to_string(model.num_targets);
  message += ", uav.q_max = " + std::to_string(model.q_max);
  message += ", comm.message_size = " + std::to_string(model.message_size);
  message += ": the world's arrays need " + format_bytes(need) + " for " + std::to_string(num_envs) +
             (num_envs == 1 ? " environment" : " environments");
  message += "; this process may use " + format_bytes(limit.bytes) + " (" + limit.source + ")";
  throw ConfigError(message);
}

}  // namespace isac::sim
