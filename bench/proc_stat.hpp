// proc_stat: what the benchmarks read of a process from /proc (header-only, Linux).
#pragma once

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

namespace isac::bench {

// Reads a whole file ("" when missing).
inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// CPU time (user + system) of process `pid` so far from /proc, in ms (0 when unreadable).
inline double proc_cpu_ms(pid_t pid) {
  const std::string text = read_file("/proc/" + std::to_string(pid) + "/stat");
  const auto close = text.rfind(')');
  if (close == std::string::npos) return 0;
  std::stringstream fields(text.substr(close + 2));
  std::string f;
  double utime = 0, stime = 0;
  // After "pid (comm) ": state is field 3; utime and stime are fields 14 and 15.
  for (int i = 3; i <= 15 && fields >> f; ++i) {
    if (i == 14) utime = std::stod(f);
    if (i == 15) stime = std::stod(f);
  }
  return (utime + stime) * 1e3 / static_cast<double>(sysconf(_SC_CLK_TCK));
}

}  // namespace isac::bench
