// DomainLock (services/twin/domain_lock.hpp): one twin per domain on a host, whatever the
// load. A second claim of the same domain is refused at once, naming the holder; another
// domain or another folder is free; the claim ends with its holder, also when the holder
// process is SIGKILLed.
#include "services/twin/domain_lock.hpp"

#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>

namespace isac::twin {
namespace {

// A fresh folder for the test's lock files.
std::string lock_folder(const std::string& name) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("isac-lock-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

TEST(DomainLockTest, ASecondClaimIsRefusedNamingTheHolder) {
  const std::string dir = lock_folder("second");
  DomainLock first(dir, 17, "run 42 (label first, seed 7), isac-twin pid 1");
  try {
    DomainLock second(dir, 17, "run 43 (label second, seed 9), isac-twin pid 2");
    ADD_FAILURE() << "a second claim of domain 17 was accepted";
  } catch (const std::runtime_error& e) {
    const std::string why = e.what();
    EXPECT_NE(why.find("domain 17 already has another twin's run 42 (label first, seed 7)"), std::string::npos) << why;
    EXPECT_NE(why.find(domain_lock_path(dir, 17)), std::string::npos) << why;
    EXPECT_NE(why.find("another --domain"), std::string::npos) << why;
  }
  // Another domain, or the same domain in another folder (another host's), is free.
  DomainLock other_domain(dir, 18, "run 44");
  const std::string elsewhere = lock_folder("elsewhere");
  DomainLock other_folder(elsewhere, 17, "run 45");
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(elsewhere);
}

TEST(DomainLockTest, TheClaimEndsWithItsHolder) {
  const std::string dir = lock_folder("ends");
  { DomainLock first(dir, 3, "run 1"); }
  DomainLock again(dir, 3, "run 2");
  std::filesystem::remove_all(dir);
}

TEST(DomainLockTest, AKilledHoldersClaimEnds) {
  const std::string dir = lock_folder("killed");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    DomainLock held(dir, 5, "run 9 (label doomed, seed 1), isac-twin pid child");
    const char byte = 1;
    if (::write(ready[1], &byte, 1) != 1) ::_exit(2);
    ::pause();
    ::_exit(0);
  }
  char byte = 0;
  ASSERT_EQ(::read(ready[0], &byte, 1), 1);
  EXPECT_THROW(DomainLock(dir, 5, "run 10"), std::runtime_error);
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  DomainLock after(dir, 5, "run 11");
  ::close(ready[0]);
  ::close(ready[1]);
  std::filesystem::remove_all(dir);
}

TEST(DomainLockTest, AnUnwritableFolderIsNamed) {
  try {
    DomainLock lock("/nonexistent-isac-folder", 1, "run 1");
    ADD_FAILURE() << "accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-isac-folder/isac-twin-domain-1.lock"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace isac::twin
