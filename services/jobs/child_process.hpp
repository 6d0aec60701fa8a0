// ChildProcess: the job runner's child programs (`isac train`, `isac eval`). A child starts
// in a process group of its own (a Ctrl-C at the twin's terminal does not reach it), at a
// lower CPU priority (nice raised by an increment), with stdout and stderr in files, and gets
// SIGTERM when the thread that started it ends (Linux PR_SET_PDEATHSIG), so a twin killed by
// SIGKILL leaves no training running behind it.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <sys/types.h>

namespace isac::jobs {

// How to start a child.
struct ChildSpec {
  // The program (a path, or a name looked up on PATH) and its arguments (argv[0] is the program).
  std::string program;
  std::vector<std::string> args;
  // Files for stdout and stderr (the same file for both is fine); appended to.
  std::string stdout_path, stderr_path;
  // Raises the child's nice value by this much (clamped to 19).
  int nice_increment = 10;
  // CPUs the child runs on (empty: those of the thread that starts it); the twin's --api-cpus.
  std::vector<int> cpus;
};

// Starts the child; returns its pid. Throws std::runtime_error naming the program when it
// cannot fork; a program that cannot be executed exits 127 with the reason in stderr_path.
pid_t start_child(const ChildSpec& spec);

// The exit status of child `pid` once it has exited (128 + the signal when one killed it),
// reaping it; nullopt while it runs.
std::optional<int> poll_child(pid_t pid);

// Sends `signal` to the child's process group (the child and what it started).
void signal_child(pid_t pid, int signal);

// SIGTERM, then SIGKILL when it has not exited after `grace`; waits until it is reaped and
// returns its exit status.
int stop_child(pid_t pid, std::chrono::milliseconds grace);

// Whether process `pid` is alive and its command line mentions `needle` (so it is our child
// left behind by a killed twin, not a process that reused the pid).
bool process_runs_with(int64_t pid, const std::string& needle);

// Ends a process that is not our child (a killed twin's): SIGTERM to its group, SIGKILL after
// the grace; waits (bounded) until it is gone.
void end_orphan(int64_t pid, std::chrono::milliseconds grace);

// "isac train --out 'a b'": the command line as a shell would read it (for logs).
std::string command_line(const ChildSpec& spec);

}  // namespace isac::jobs
