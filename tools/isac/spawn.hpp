// Spawn: starts a child program with its output in files, for the tools and tests that run
// isac-twin and isac-agent as real processes (bench/twin_latency, tests/twin).
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace isac::cli {

// Starts `exe` with `args` (argv[0] is `exe`), stdout and stderr written to the given files
// (appended to with `append`, else truncated), every signal unblocked in the child. Returns
// its pid; throws std::runtime_error when it cannot be started.
pid_t spawn_process(const std::string& exe, const std::vector<std::string>& args, const std::string& stdout_path,
                    const std::string& stderr_path, bool append);

}  // namespace isac::cli
