#include "services/twin/domain_lock.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <sys/file.h>

namespace isac::twin {

namespace {

// The holder text of an open lock file (empty when unreadable or not written yet).
std::string read_holder(int fd) {
  std::string text;
  char buffer[512];
  ssize_t n = 0;
  off_t at = 0;
  while ((n = ::pread(fd, buffer, sizeof buffer, at)) > 0 && text.size() < 4096) {
    text.append(buffer, static_cast<size_t>(n));
    at += n;
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

}  // namespace

std::string domain_lock_path(const std::string& dir, int domain) {
  return dir + "/isac-twin-domain-" + std::to_string(domain) + ".lock";
}

DomainLock::DomainLock(const std::string& dir, int domain, const std::string& holder)
    : path_(domain_lock_path(dir, domain)) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd_ < 0) {
    throw std::runtime_error("cannot open the domain lock " + path_ + ": " + std::strerror(errno));
  }
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    const std::string other = read_holder(fd_);
    ::close(fd_);
    fd_ = -1;
    if (error != EWOULDBLOCK) {
      throw std::runtime_error("cannot lock " + path_ + ": " + std::strerror(error));
    }
    throw std::runtime_error("domain " + std::to_string(domain) + " already has another twin's " +
                             (other.empty() ? std::string("run") : other) + " (it holds " + path_ +
                             " on this host): two twins on one domain corrupt both runs; start this one with "
                             "another --domain");
  }
  // A file left by an earlier holder is rewritten whole.
  if (::ftruncate(fd_, 0) == 0) {
    const std::string text = holder + "\n";
    if (::pwrite(fd_, text.data(), text.size(), 0) < 0) {
      // The claim holds without the text; a refusal then names no holder.
    }
  }
}

DomainLock::~DomainLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace isac::twin
