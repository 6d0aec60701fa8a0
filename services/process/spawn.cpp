#include "services/process/spawn.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <unistd.h>

#include <random>
#include <stdexcept>
#include <string>

#include <sys/file.h>

extern char** environ;

namespace isac::process {

pid_t spawn_process(const std::string& exe, const std::vector<std::string>& args, const std::string& stdout_path,
                    const std::string& stderr_path, bool append) {
  std::vector<std::string> all{exe};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int flags = O_WRONLY | O_CREAT | (append ? O_APPEND : O_TRUNC);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, stdout_path.c_str(), flags, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, stderr_path.c_str(), flags, 0644);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) throw std::runtime_error("cannot start " + exe);
  return pid;
}

int reserve_dds_domain(int first, int last) {
  static std::mt19937 rng(std::random_device{}());
  std::uniform_int_distribution<int> pick(first, last);
  for (int attempt = 0; attempt < 20 * (last - first + 1); ++attempt) {
    const int domain = pick(rng);
    const std::string path = "/tmp/isac-dds-domain-" + std::to_string(domain) + ".lock";
    const int fd = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    // A lock belongs to an open file: one held by an earlier call of this process blocks too.
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return domain;  // fd stays open, and so the lock
    ::close(fd);
  }
  throw std::runtime_error("no free DDS domain id in [" + std::to_string(first) + ", " + std::to_string(last) +
                           "]: every one is locked by another process (/tmp/isac-dds-domain-*.lock)");
}

}  // namespace isac::process
