#include "services/jobs/child_process.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <thread>

#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>

namespace isac::jobs {

namespace {

// Writes `text` to fd 2 (async-signal-safe; for the forked child before exec).
void child_message(const char* text) {
  const ssize_t ignored = ::write(2, text, std::strlen(text));
  (void)ignored;
}

}  // namespace

pid_t start_child(const ChildSpec& spec) {
  // Everything the child needs is prepared before fork: after it only async-signal-safe calls.
  std::vector<std::string> all{spec.program};
  all.insert(all.end(), spec.args.begin(), spec.args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  errno = 0;
  const int current_nice = ::getpriority(PRIO_PROCESS, 0);
  const int target_nice = std::min(19, (errno == 0 ? current_nice : 0) + std::max(0, spec.nice_increment));
  cpu_set_t cpus;
  CPU_ZERO(&cpus);
  for (int id : spec.cpus)
    if (id >= 0 && id < CPU_SETSIZE) CPU_SET(id, &cpus);
  const pid_t parent = ::getpid();
  const std::string exec_failed = "isac-twin: cannot execute " + spec.program + ": ";
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("cannot start " + spec.program + ": fork: " + std::strerror(errno));
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(143);  // the parent died before prctl took effect
    ::setpriority(PRIO_PROCESS, 0, target_nice);
    if (!spec.cpus.empty()) ::sched_setaffinity(0, sizeof cpus, &cpus);  // refused: where the twin runs
    const int flags = O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC;
    const int out = ::open(spec.stdout_path.c_str(), flags, 0644);
    const int err = spec.stderr_path == spec.stdout_path ? out : ::open(spec.stderr_path.c_str(), flags, 0644);
    if (out < 0 || err < 0) ::_exit(126);
    ::dup2(out, 1);
    ::dup2(err, 2);
    const int null = ::open("/dev/null", O_RDONLY);
    if (null >= 0) ::dup2(null, 0);
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::execvp(argv[0], argv.data());
    const int error = errno;
    child_message(exec_failed.c_str());
    child_message(std::strerror(error));
    child_message("\n");
    ::_exit(127);
  }
  // Also from the parent, so a signal to the group cannot race the child's own setpgid.
  ::setpgid(pid, pid);
  return pid;
}

std::optional<int> poll_child(pid_t pid) {
  int status = 0;
  const pid_t r = ::waitpid(pid, &status, WNOHANG);
  if (r == 0) return std::nullopt;
  if (r < 0) return errno == ECHILD ? std::optional<int>(-1) : std::nullopt;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

void signal_child(pid_t pid, int signal) {
  if (::kill(-pid, signal) != 0) ::kill(pid, signal);
}

int stop_child(pid_t pid, std::chrono::milliseconds grace) {
  signal_child(pid, SIGTERM);
  const auto until = std::chrono::steady_clock::now() + grace;
  for (;;) {
    if (const std::optional<int> code = poll_child(pid)) return *code;
    if (std::chrono::steady_clock::now() >= until) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  signal_child(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string command_line(const ChildSpec& spec) {
  std::string line;
  std::vector<std::string> all{spec.program};
  all.insert(all.end(), spec.args.begin(), spec.args.end());
  for (const std::string& a : all) {
    const bool plain = !a.empty() && a.find_first_not_of(
                                         "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                                         "-_./=:,+@") == std::string::npos;
    if (!line.empty()) line.push_back(' ');
    if (plain) {
      line.append(a);
      continue;
    }
    line.push_back('\'');
    for (char c : a) {
      if (c == '\'') {
        line.append("'\\''");
      } else {
        line.push_back(c);
      }
    }
    line.push_back('\'');
  }
  return line;
}

bool process_runs_with(int64_t pid, const std::string& needle) {
  if (pid <= 0 || ::kill(static_cast<pid_t>(pid), 0) != 0) return false;
  std::ifstream in("/proc/" + std::to_string(pid) + "/cmdline", std::ios::binary);
  std::string command((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::replace(command.begin(), command.end(), '\0', ' ');
  return command.find(needle) != std::string::npos;
}

void end_orphan(int64_t pid, std::chrono::milliseconds grace) {
  const pid_t p = static_cast<pid_t>(pid);
  signal_child(p, SIGTERM);
  const auto until = std::chrono::steady_clock::now() + grace;
  while (::kill(p, 0) == 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (::kill(p, 0) == 0) signal_child(p, SIGKILL);
  for (int i = 0; i < 200 && ::kill(p, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

}  // namespace isac::jobs
