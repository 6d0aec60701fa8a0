// A scenario whose run the twin cannot hold is refused before it plays (issue 24): a real
// isac-twin --http under `ulimit -v 3000000` (about 2.9 GiB of address space) with a scripted
// agent. A PUT of the paper scenario with uav.count = 1000 (a run that took 4.4 GiB resident in
// a real run) answers 422 naming the figure and the limit, and the twin keeps stepping; one
// with 10^6 targets (every state 169 MiB) is 422 naming targets.count; the paper scenario is
// accepted. And a run that no longer fits when it is about to start (the test lowers the
// twin's RLIMIT_AS to what it holds between the PUT and the run's start) ends with an error
// before anything is allocated (a half-built Fast DDS participant terminates the process): the
// twin plays the scenario before it again, status says why, and the process lives.
// No wall-clock time is asserted: waits only bound a hang.
#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <sys/resource.h>

#include "tests/api/twin_http_util.hpp"

namespace {

using namespace std::chrono_literals;
using isac::twin::testing::eventually;
using isac::twin::testing::get_json;
using nlohmann::json;

// The address space process `pid` holds now (VmSize), bytes; 0 when unreadable.
double address_space_bytes(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmSize:", 0) == 0) return std::stod(line.substr(7)) * 1024.0;
  }
  return 0;
}

// Sets process `pid`'s soft address-space limit (the hard one stays, so that it can be raised
// again without privileges); true when it took.
bool set_address_space_limit(pid_t pid, rlim_t bytes) {
  rlimit limit{};
  if (prlimit(pid, RLIMIT_AS, nullptr, &limit) != 0) return false;
  limit.rlim_cur = std::min(bytes, limit.rlim_max);
  return prlimit(pid, RLIMIT_AS, &limit, nullptr) == 0;
}

TEST(TwinMemoryRefusalTest, AScenarioThatDoesNotFitIs422AndTheTwinStepsOn) {
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  const std::string command = "ulimit -v 3000000 && exec " + std::string(ISAC_TWIN_EXE) + " --config " +
                              isac::twin::testing::paper_config_path() + " --domain " + domain +
                              " --http 127.0.0.1:0 --deadline-ms 10000 --join-timeout-ms 60000 --data " +
                              isac::twin::testing::temp_path("memory-data");
  isac::twin::testing::Process twin("/bin/sh", {"-c", command}, "twin-ulimit");
  const int port = isac::twin::testing::wait_for_http_port(twin);
  ASSERT_GT(port, 0) << twin.err();
  httplib::Client client("127.0.0.1", port);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/metrics").value("steps", 0) > 0; }, 120s))
      << twin.err();
  json scenario = get_json(client, "/api/v1/scenario")["config"];
  scenario["uav"]["count"] = 1000;
  auto r = client.Put("/api/v1/scenario", scenario.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  const json p = json::parse(r->body);
  EXPECT_EQ(p.value("field", ""), "uav.count");
  const std::string detail = p.value("detail", "");
  EXPECT_NE(detail.find("a twin run needs about"), std::string::npos) << detail;
  EXPECT_NE(detail.find("RLIMIT_AS"), std::string::npos) << detail;
  EXPECT_TRUE(get_json(client, "/api/v1/scenario")["pending"].is_null());
  const int64_t steps = get_json(client, "/api/v1/metrics").value("steps", int64_t{0});
  EXPECT_TRUE(eventually([&] { return get_json(client, "/api/v1/metrics").value("steps", int64_t{0}) > steps; }, 60s));
  // A state of 10^6 targets would be about 169 MiB per step: over what one answer may carry.
  scenario["uav"]["count"] = 5;
  scenario["targets"]["count"] = 1000000;
  r = client.Put("/api/v1/scenario", scenario.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(json::parse(r->body).value("field", ""), "targets.count") << r->body;
  scenario["targets"]["count"] = 100;
  r = client.Put("/api/v1/scenario", scenario.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  auto stop = client.Post("/api/v1/control", R"({"command": "stop"})", "application/json");
  ASSERT_TRUE(stop);
  EXPECT_EQ(twin.wait(60s), 0) << twin.err();
}

TEST(TwinMemoryRefusalTest, ARunThatNoLongerFitsEndsWithAnErrorAndTheTwinGoesBack) {
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  isac::twin::testing::Process twin(ISAC_TWIN_EXE,
                                    {"--config", isac::twin::testing::paper_config_path(), "--domain", domain, "--http",
                                     "127.0.0.1:0", "--deadline-ms", "10000", "--join-timeout-ms", "60000", "--data",
                                     isac::twin::testing::temp_path("alloc-failure-data")},
                                    "twin-alloc-failure");
  const int port = isac::twin::testing::wait_for_http_port(twin);
  ASSERT_GT(port, 0) << twin.err();
  httplib::Client client("127.0.0.1", port);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/metrics").value("steps", 0) > 0; }, 120s))
      << twin.err();
  const auto control = [&](const std::string& body) {
    auto r = client.Post("/api/v1/control", body, "application/json");
    return r ? r->status : -1;
  };
  ASSERT_EQ(control(R"({"command": "pause"})"), 202);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/status").value("mode", "") == "paused"; }));
  const json before = get_json(client, "/api/v1/status");
  EXPECT_TRUE(before["last_run_error"].is_null()) << before.dump();
  // 300 UAVs fit this machine (the check lets the PUT through), but not the limit set below.
  json scenario = get_json(client, "/api/v1/scenario")["config"];
  scenario["uav"]["count"] = 300;
  auto r = client.Put("/api/v1/scenario", scenario.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  // From now on the twin may map only 800 MiB more than it holds: the run of 300 UAVs (about
  // 1.8 GB of address space) does not fit; the run of 5 fits in what the old one frees.
  const double held = address_space_bytes(twin.pid());
  ASSERT_GT(held, 0);
  ASSERT_TRUE(set_address_space_limit(twin.pid(), static_cast<rlim_t>(held + 800.0 * 1024 * 1024)));
  ASSERT_EQ(control(R"({"command": "reset"})"), 202);  // starts the queued scenario's run at once
  json after;
  const bool went_back = eventually(
      [&] {
        after = get_json(client, "/api/v1/status");
        return after["last_run_error"].is_string() && after.value("run_id", uint64_t{0}) != 0 &&
               after["run_id"] != before["run_id"];
      },
      120s);
  ASSERT_TRUE(set_address_space_limit(twin.pid(), RLIM_INFINITY)) << "the twin ended: " << twin.err();
  ASSERT_TRUE(went_back) << after.dump() << "\n" << twin.err();
  const std::string why = after["last_run_error"];
  EXPECT_NE(why.find("uav.count = 300"), std::string::npos) << why;
  EXPECT_NE(why.find("could not go on"), std::string::npos) << why;
  EXPECT_NE(why.find("RLIMIT_AS"), std::string::npos) << why;
  EXPECT_EQ(after.value("num_uavs", 0), 5) << after.dump();
  EXPECT_EQ(get_json(client, "/api/v1/scenario")["config"]["uav"]["count"], 5);
  EXPECT_NE(twin.err().find("error: "), std::string::npos) << twin.err();
  // The run of the scenario before plays (paused, as the twin was): one step, then on.
  ASSERT_EQ(control(R"({"command": "resume"})"), 202);
  const int64_t steps = get_json(client, "/api/v1/metrics").value("steps", int64_t{0});
  EXPECT_TRUE(eventually([&] { return get_json(client, "/api/v1/metrics").value("steps", int64_t{0}) > steps; }, 60s))
      << twin.err();
  ASSERT_EQ(control(R"({"command": "stop"})"), 202);
  EXPECT_EQ(twin.wait(60s), 0) << twin.err();
}

// A start-up scenario that does not fit is refused before anything plays: exit 1 naming
// uav.count, the figure and the limit.
TEST(TwinMemoryRefusalTest, AStartUpScenarioThatDoesNotFitIsRefused) {
  const std::string config = isac::twin::testing::write_config({{"uav", {{"count", 1000}}}});
  const std::string command = "ulimit -v 3000000 && exec " + std::string(ISAC_TWIN_EXE) + " --config " + config +
                              " --domain " + std::to_string(isac::twin::testing::random_domain()) +
                              " --http 127.0.0.1:0 --data " + isac::twin::testing::temp_path("startup-data");
  isac::twin::testing::Process twin("/bin/sh", {"-c", command}, "twin-startup-too-large");
  EXPECT_EQ(twin.wait(60s), 1) << twin.err();
  EXPECT_NE(twin.err().find("uav.count = 1000: a twin run needs about"), std::string::npos) << twin.err();
  EXPECT_NE(twin.err().find("RLIMIT_AS"), std::string::npos) << twin.err();
}

}  // namespace
