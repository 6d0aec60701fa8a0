// DomainLock: a host-wide claim of a DDS domain by one twin, an flock on
// <dir>/isac-twin-domain-<domain>.lock held for the twin's life. It holds whatever the load:
// a second twin on the same host is refused at once, not after a discovery window, and the
// kernel drops the claim of a killed twin. The file names the holder (its run, label, seed
// and pid), so the refusal can say whom it met. Twins on other hosts are found over DDS
// (isac/twin_mode, see Twin).
#pragma once

#include <string>

namespace isac::twin {

class DomainLock {
 public:
  // Takes the lock of `domain` in `dir` and writes `holder` into it; throws
  // std::runtime_error naming the holder when another process has it, or naming the file
  // when it cannot be opened.
  DomainLock(const std::string& dir, int domain, const std::string& holder);
  ~DomainLock();
  DomainLock(const DomainLock&) = delete;
  DomainLock& operator=(const DomainLock&) = delete;

  // The lock file's path.
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

// The lock file of `domain` in `dir`.
std::string domain_lock_path(const std::string& dir, int domain);

}  // namespace isac::twin
