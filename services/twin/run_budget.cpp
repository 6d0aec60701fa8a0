#include "services/twin/run_budget.hpp"

#include <fstream>
#include <string>

#include <sys/resource.h>

#include "services/api/twin_control.hpp"
#include "services/sim/memory_budget.hpp"
#include "services/sim/world.hpp"

namespace isac::twin {

namespace {

// The fit of the twin's peak resident memory over M (bytes): a + b M + c M^2, through
// M = 100, 300, 1000 (384 MB, 1,130 MB, 4,044 MB).
constexpr double kBaseBytes = 27.0e6, kBytesPerUav = 3.6165e6, kBytesPerUavPair = 498.0;
// The fit of the address space a run adds over M (bytes): VmPeak at M = 5, 100, 300, 1000
// (441, 856, 1,757, 5,240 MB) less the 35.6 MiB the process maps before its first run.
constexpr double kAddressBaseBytes = 392.7e6, kAddressBytesPerUav = 4.4032e6, kAddressBytesPerUavPair = 533.0;

// The smallest of the address-space and data-segment limits (ulimit -v, -d); 0: none.
sim::MemoryLimit address_space_limit() {
  sim::MemoryLimit limit;
  for (const auto& [resource, name] :
       {std::pair{RLIMIT_AS, "RLIMIT_AS (ulimit -v)"}, std::pair{RLIMIT_DATA, "RLIMIT_DATA (ulimit -d)"}}) {
    rlimit r{};
    if (getrlimit(resource, &r) != 0 || r.rlim_cur == RLIM_INFINITY) continue;
    const double bytes = static_cast<double>(r.rlim_cur);
    if (limit.bytes == 0 || bytes < limit.bytes) limit = {bytes, name};
  }
  return limit;
}

// Throws ScenarioTooLarge: "uav.count = 300: a twin run needs about 1.1 GiB of memory (...) on top
// of the 52.0 MiB this process holds; it may use ...".
[[noreturn]] void refuse(const sim::Model& model, double need, double held, const std::string& what,
                         const sim::MemoryLimit& limit) {
  throw api::ScenarioTooLarge("uav.count = " + std::to_string(model.num_uavs) + ": a twin run needs about " +
                              sim::format_bytes(need) + " of " + what + " (DDS endpoints, samples and histories of " +
                              std::to_string(model.num_uavs) + " UAVs, and the world's arrays) on top of the " +
                              sim::format_bytes(held) + " this process holds; it may use " +
                              sim::format_bytes(limit.bytes) + " (" + limit.source + ")");
}

// Throws ScenarioTooLarge when process_address_bytes(model) exceeds the address-space limit.
void check_address_space(const sim::Model& model) {
  const sim::MemoryLimit limit = address_space_limit();
  if (limit.bytes > 0 && process_address_bytes(model) > limit.bytes) {
    const double base = base_address_space_bytes();
    refuse(model, process_address_bytes(model) - base, base, "address space", limit);
  }
}

}  // namespace

double state_bytes(const sim::Model& model) { return 2807.0 + 177.2 * model.num_targets; }

double twin_run_bytes(const sim::Model& model) {
  const double m = model.num_uavs;
  return kBaseBytes + kBytesPerUav * m + kBytesPerUavPair * m * m + sim::batch_state_bytes(model, 1);
}

double twin_run_address_bytes(const sim::Model& model) {
  const double m = model.num_uavs;
  return kAddressBaseBytes + kAddressBytesPerUav * m + kAddressBytesPerUavPair * m * m +
         sim::batch_state_bytes(model, 1);
}

ProcessMemory process_memory() {
  ProcessMemory memory;
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    const auto kilobytes = [&line] { return std::stod(line.substr(line.find(':') + 1)) * 1024.0; };
    if (line.rfind("VmRSS:", 0) == 0) memory.resident_bytes = kilobytes();
    if (line.rfind("VmSize:", 0) == 0) memory.address_space_bytes = kilobytes();
  }
  return memory;
}

void check_twin_run_fits(const sim::Model& model) {
  if (state_bytes(model) > kMaxStateBytes) {
    throw api::ScenarioTooLarge("targets.count = " + std::to_string(model.num_targets) +
                                ": every state would be about " + sim::format_bytes(state_bytes(model)) +
                                ", over the " + sim::format_bytes(kMaxStateBytes) +
                                " one answer or stream event may carry");
  }
  check_address_space(model);
  const double need = twin_run_bytes(model);
  const sim::MemoryLimit limit = sim::memory_limit();
  if (need <= limit.bytes) return;
  throw api::ScenarioTooLarge("uav.count = " + std::to_string(model.num_uavs) + ": a twin run needs about " +
                              sim::format_bytes(need) + " (DDS endpoints, samples and histories of " +
                              std::to_string(model.num_uavs) + " UAVs, and the world's arrays); this process may use " +
                              sim::format_bytes(limit.bytes) + " (" + limit.source + ")");
}

double base_address_space_bytes() {
  static const double base = process_memory().address_space_bytes;
  return base;
}

double process_address_bytes(const sim::Model& model) {
  // Four of glibc's 64 MiB malloc arenas: what the runs with --http measured above the fit.
  const double arenas_bytes = 4 * 64.0 * 1024 * 1024;
  return base_address_space_bytes() + twin_run_address_bytes(model) + arenas_bytes;
}

void check_twin_run_fits_now(const sim::Model& model) {
  const ProcessMemory held = process_memory();
  // twin_run_bytes counts the process's own base, which `held` holds already.
  const double resident = twin_run_bytes(model) - kBaseBytes;
  const sim::MemoryLimit limit = sim::memory_limit();
  if (held.resident_bytes + resident > limit.bytes) refuse(model, resident, held.resident_bytes, "memory", limit);
  check_address_space(model);
}

}  // namespace isac::twin
