// A scenario whose run the twin cannot hold is refused before it plays (issue 24): a real
// isac-twin --http under `ulimit -v 3000000` (about 2.9 GiB of address space) with a scripted
// agent. A PUT of the paper scenario with uav.count = 1000 (a run that took 4.4 GiB resident in
// a real run) answers 422 naming the figure and the limit, and the twin keeps stepping; one
// with 10^6 targets (every state 169 MiB) is 422 naming targets.count; the paper scenario is
// accepted. No wall-clock time is asserted: waits only bound a hang.
#include <httplib.h>

#include <chrono>

#include <gtest/gtest.h>

#include "tests/api/twin_http_util.hpp"

namespace {

using namespace std::chrono_literals;
using isac::twin::testing::eventually;
using isac::twin::testing::get_json;
using nlohmann::json;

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

}  // namespace
