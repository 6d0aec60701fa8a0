// Spawn: starts a child program with its output in files, and reserves a DDS domain id for
// it, for the benchmarks and tests that run isac-twin and isac-agent as real processes
// (bench/twin_latency, bench/api_bench, tests/twin, tests/api ...). POSIX only: no DDS, no sim.
#pragma once

#include <string>
#include <vector>

#include <sys/types.h>

namespace isac::process {

// Starts `exe` with `args` (argv[0] is `exe`), stdout and stderr written to the given files
// (appended to with `append`, else truncated), every signal unblocked in the child. Returns
// its pid; throws std::runtime_error when it cannot be started.
pid_t spawn_process(const std::string& exe, const std::vector<std::string>& args, const std::string& stdout_path,
                    const std::string& stderr_path, bool append);

// A random DDS domain id in [first, last] that no other process on this machine holds: keeps
// an exclusive flock on /tmp/isac-dds-domain-<id>.lock until this process exits (each call
// reserves another id; bench/restart_soak.sh takes the same locks). Without it, two test runs
// at once, or a soak beside a test run, share a domain now and then, and an agent serves
// another run's twin. Throws std::runtime_error when every id in the range is held.
int reserve_dds_domain(int first = 1, int last = 200);

}  // namespace isac::process
