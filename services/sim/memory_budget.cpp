// Follows make_batch_state and make_batch_actions (world.cpp) array by array.
#include "services/sim/memory_budget.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>

#include <sys/resource.h>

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
  const double N = num_envs, M = model.num_uavs, K = model.num_bs, q = model.num_targets, qm = model.q_max;
  const BatchState s;
  const BatchActions a;
  double per_env = element_bytes(s.step) + element_bytes(s.done) + element_bytes(s.rng);
  per_env += M * 3 * element_bytes(s.uav_xyz);
  per_env += q * 3 * element_bytes(s.target_xyz) + q * 2 * element_bytes(s.target_waypoint_xy);
  if (model.targets_move) {
    per_env += q * (element_bytes(s.target_speed_mps) + element_bytes(s.target_pause_s) + element_bytes(s.target_rng));
  }
  per_env += q * (element_bytes(s.target_model) + element_bytes(s.target_rcs_dbsm) + element_bytes(s.covered) +
                  element_bytes(s.target_sensed_now));
  per_env += K * q * element_bytes(s.bs_target_gain);
  per_env += M * qm * (element_bytes(s.sensed_link) + element_bytes(s.sensed_snr_db));
  per_env += M * (element_bytes(s.sensed_count) + element_bytes(s.tx_power_dbm) + element_bytes(s.transmits));
  per_env += M * M * (element_bytes(s.sinr_db) + element_bytes(s.shadowing_db) + element_bytes(s.link_status));
  per_env += static_cast<double>(radio_scratch_doubles(model.num_uavs)) * element_bytes(s.scratch_rx_mw);
  per_env += M * model.obs_size * element_bytes(s.obs);
  per_env += M * model.num_message_slots * model.adapted_size * element_bytes(s.adapted);
  if (model.num_message_slots < model.num_uavs - 1) per_env += M * element_bytes(s.scratch_senders);
  per_env += element_bytes(s.metrics);
  per_env += (K * q + 5 * q) * element_bytes(s.scratch_snr);
  per_env += M * (element_bytes(a.move) + element_bytes(a.power) + model.message_size * element_bytes(a.message));
  return N * per_env;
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
