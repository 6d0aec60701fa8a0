// services/process: spawn_process writes the child's stdout and stderr to the given files
// (appended to or truncated), and reserve_dds_domain never hands out an id that this or
// another process holds.
#include "services/process/spawn.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>

namespace isac::process {
namespace {

// The text of the file at `path`.
std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs `script` under /bin/sh with its output in `out` and `err`; returns its exit status.
int run_sh(const std::string& script, const std::string& out, const std::string& err, bool append) {
  const pid_t pid = spawn_process("/bin/sh", {"-c", script}, out, err, append);
  int status = 0;
  EXPECT_EQ(waitpid(pid, &status, 0), pid);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(SpawnProcess, WritesTheChildsOutputToItsFilesAppendingOrTruncating) {
  const std::string base = ::testing::TempDir() + "/spawn_test_" + std::to_string(getpid());
  const std::string out = base + ".out", err = base + ".err";
  EXPECT_EQ(run_sh("echo one; echo bad >&2; exit 3", out, err, false), 3);
  EXPECT_EQ(read_text(out), "one\n");
  EXPECT_EQ(read_text(err), "bad\n");
  EXPECT_EQ(run_sh("echo two", out, err, true), 0);
  EXPECT_EQ(read_text(out), "one\ntwo\n");
  EXPECT_EQ(read_text(err), "bad\n");
  EXPECT_EQ(run_sh("echo three", out, err, false), 0);
  EXPECT_EQ(read_text(out), "three\n");
  EXPECT_EQ(read_text(err), "");
  std::remove(out.c_str());
  std::remove(err.c_str());
}

TEST(SpawnProcess, AProgramThatCannotStartThrows) {
  const std::string base = ::testing::TempDir() + "/spawn_test_missing_" + std::to_string(getpid());
  EXPECT_THROW(spawn_process("/nonexistent/program", {}, base + ".out", base + ".err", false), std::runtime_error);
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
}

TEST(ReserveDdsDomain, AHeldIdIsNeverHandedOutAgain) {
  const int a = reserve_dds_domain(1, 200);
  EXPECT_GE(a, 1);
  EXPECT_LE(a, 200);
  const int b = reserve_dds_domain(1, 200);
  EXPECT_NE(a, b);
  // Every id of [a, a] is held (by this process): refused, not handed out twice.
  EXPECT_THROW(reserve_dds_domain(a, a), std::runtime_error);
}

}  // namespace
}  // namespace isac::process
