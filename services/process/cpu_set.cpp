#include "services/process/cpu_set.hpp"

#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace isac::process {

namespace {

// The largest CPU id a list may name (a cpu_set_t holds 1024).
constexpr int kMaxCpu = CPU_SETSIZE - 1;

// The CPU id `text` holds, or throws naming `list`.
int cpu_id(const std::string& text, const std::string& list) {
  const auto bad = [&] {
    return std::invalid_argument("CPU list \"" + list + "\": \"" + text + "\" is not a CPU id in [0, " +
                                 std::to_string(kMaxCpu) + "] (expected ids and ranges such as 0,2 or 1-3)");
  };
  if (text.empty() || text.size() > 4 || text.find_first_not_of("0123456789") != std::string::npos) throw bad();
  const int id = std::stoi(text);
  if (id > kMaxCpu) throw bad();
  return id;
}

}  // namespace

CpuList parse_cpu_list(const std::string& text) {
  if (text.empty()) throw std::invalid_argument("CPU list \"\": expected ids and ranges such as 0,2 or 1-3");
  CpuList cpus;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    const std::string part = text.substr(start, comma - start);
    const size_t dash = part.find('-');
    const int first = cpu_id(dash == std::string::npos ? part : part.substr(0, dash), text);
    const int last = dash == std::string::npos ? first : cpu_id(part.substr(dash + 1), text);
    if (last < first) {
      throw std::invalid_argument("CPU list \"" + text + "\": range \"" + part + "\" ends before it starts");
    }
    for (int id = first; id <= last; ++id) cpus.push_back(id);
    start = comma + 1;
  }
  std::sort(cpus.begin(), cpus.end());
  cpus.erase(std::unique(cpus.begin(), cpus.end()), cpus.end());
  return cpus;
}

std::string cpu_list_text(const CpuList& cpus) {
  std::string out;
  for (size_t i = 0; i < cpus.size();) {
    size_t j = i;
    while (j + 1 < cpus.size() && cpus[j + 1] == cpus[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += std::to_string(cpus[i]);
    if (j > i) {
      out += '-';
      out += std::to_string(cpus[j]);
    }
    i = j + 1;
  }
  return out;
}

CpuList thread_cpus(pid_t tid) {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(tid, sizeof set, &set) != 0) return {};
  CpuList cpus;
  for (int id = 0; id <= kMaxCpu; ++id)
    if (CPU_ISSET(id, &set)) cpus.push_back(id);
  return cpus;
}

void check_cpus_allowed(const CpuList& cpus) {
  const CpuList allowed = thread_cpus();
  CpuList outside;
  for (int id : cpus)
    if (!std::binary_search(allowed.begin(), allowed.end(), id)) outside.push_back(id);
  if (!outside.empty()) {
    throw std::invalid_argument("CPU " + cpu_list_text(outside) +
                                " is not one this process may run on (allowed: " + cpu_list_text(allowed) + ")");
  }
}

CpuList allowed_cpu_list(const std::string& text) {
  CpuList cpus = parse_cpu_list(text);
  check_cpus_allowed(cpus);
  return cpus;
}

std::string pin_this_thread(const CpuList& cpus) {
  if (cpus.empty()) return "";
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int id : cpus) CPU_SET(id, &set);
  // pid 0 = the calling thread (Linux schedules threads, not processes).
  if (sched_setaffinity(0, sizeof set, &set) != 0) {
    return "sched_setaffinity(" + cpu_list_text(cpus) + "): " + std::strerror(errno);
  }
  return "";
}

CpuList cpus_other_than(const CpuList& taken) {
  CpuList left;
  for (int id : thread_cpus())
    if (!std::binary_search(taken.begin(), taken.end(), id)) left.push_back(id);
  return left;
}

}  // namespace isac::process
