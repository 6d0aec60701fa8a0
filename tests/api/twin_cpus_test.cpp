// isac-twin --api-cpus puts the HTTP API where the loop is not (docs/api.md, "Options of isac-twin"): a real
// isac-twin --http with a scripted agent, --api-cpus naming the last CPU this process may run on.
// Its API threads (api-worker, api-gate, api-accept, as /proc names them) run on that CPU, its
// main thread (the loop; the DDS threads inherit its set) on the others, the log says so, and
// the twin steps and answers. No wall-clock time is asserted: waits only bound a hang.
#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "services/process/cpu_set.hpp"
#include "tests/api/twin_http_util.hpp"

namespace {

using namespace std::chrono_literals;
using isac::twin::testing::eventually;
using isac::twin::testing::get_json;

// "Cpus_allowed_list" of each thread of process `pid`, by the thread's name (the last thread
// of a name wins) and as "main" for the thread whose id is the pid.
std::map<std::string, std::string> thread_cpus_by_name(pid_t pid) {
  std::map<std::string, std::string> out;
  const std::filesystem::path tasks = "/proc/" + std::to_string(pid) + "/task";
  for (const auto& task : std::filesystem::directory_iterator(tasks)) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    std::getline(comm, name);
    if (task.path().filename() == std::to_string(pid)) name = "main";
    std::ifstream status(task.path() / "status");
    for (std::string line; std::getline(status, line);) {
      if (line.rfind("Cpus_allowed_list:", 0) == 0) out[name] = line.substr(line.find_first_not_of(" \t", 18));
    }
  }
  return out;
}

TEST(TwinCpusTest, TheApiRunsOnApiCpusAndTheLoopOnTheOthers) {
  const isac::process::CpuList mine = isac::process::thread_cpus();
  ASSERT_FALSE(mine.empty());
  const isac::process::CpuList api{mine.back()};
  isac::process::CpuList loop = isac::process::cpus_other_than(api);
  if (loop.empty()) loop = mine;  // one CPU: nothing is left for the loop to be kept to
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  isac::twin::testing::Process twin(
      ISAC_TWIN_EXE,
      {"--config", isac::twin::testing::paper_config_path(), "--domain", domain, "--http", "127.0.0.1:0",
       "--deadline-ms", "10000", "--join-timeout-ms", "60000", "--data", isac::twin::testing::temp_path("cpus-data"),
       "--api-cpus", isac::process::cpu_list_text(api)},
      "twin-cpus");
  const int port = isac::twin::testing::wait_for_http_port(twin);
  ASSERT_GT(port, 0) << twin.err();
  httplib::Client client("127.0.0.1", port);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/metrics").value("steps", 0) > 0; }, 120s))
      << twin.err();
  const std::map<std::string, std::string> cpus = thread_cpus_by_name(twin.pid());
  for (const char* name : {"api-worker", "api-gate", "api-accept"}) {
    ASSERT_TRUE(cpus.count(name)) << name;
    EXPECT_EQ(cpus.at(name), isac::process::cpu_list_text(api)) << name;
  }
  EXPECT_EQ(cpus.at("main"), isac::process::cpu_list_text(loop));
  EXPECT_NE(twin.err().find("loop and DDS on CPU " + isac::process::cpu_list_text(loop) +
                            "; HTTP API and jobs on CPU " + isac::process::cpu_list_text(api)),
            std::string::npos)
      << twin.err();
  // Still stepping and answering.
  const long steps = get_json(client, "/api/v1/metrics").value("steps", 0L);
  EXPECT_TRUE(eventually([&] { return get_json(client, "/api/v1/metrics").value("steps", 0L) > steps; }, 60s));
}

TEST(TwinCpusTest, CpuListsOutsideTheProcessOrWithoutHttpAreRefusedByName) {
  const std::string allowed = isac::process::cpu_list_text(isac::process::thread_cpus());
  isac::twin::testing::Process outside(ISAC_TWIN_EXE, {"--http", "127.0.0.1:0", "--api-cpus", "1023"},
                                       "twin-cpus-1023");
  EXPECT_EQ(outside.wait(60s), 2);
  EXPECT_NE(
      outside.err().find("--api-cpus = 1023: CPU 1023 is not one this process may run on (allowed: " + allowed + ")"),
      std::string::npos)
      << outside.err();
  isac::twin::testing::Process bad(ISAC_TWIN_EXE, {"--http", "127.0.0.1:0", "--loop-cpus", "0-x"}, "twin-cpus-bad");
  EXPECT_EQ(bad.wait(60s), 2);
  EXPECT_NE(bad.err().find("--loop-cpus = 0-x: CPU list \"0-x\": \"x\" is not a CPU id"), std::string::npos)
      << bad.err();
  isac::twin::testing::Process no_http(ISAC_TWIN_EXE, {"--api-cpus", "0"}, "twin-cpus-no-http");
  EXPECT_EQ(no_http.wait(60s), 2);
  EXPECT_NE(no_http.err().find("--api-cpus = 0: needs --http"), std::string::npos) << no_http.err();
}

}  // namespace
