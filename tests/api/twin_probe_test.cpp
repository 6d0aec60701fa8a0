// The probes of issue 24 against a real isac-twin --http (a scripted agent on a reserved DDS
// domain, loopback only), one bounded loop: each hostile request (100,000 nested brackets on
// every JSON route, invalid UTF-8 in body, header, query and path, NUL bytes in a policy id and
// a static path, duplicate query parameters, foreign Host and Origin, text/plain and form
// bodies) gets its 4xx, and after each one the twin
// is alive (/livez) and still stepping (its step count grows). No wall-clock time is asserted:
// waits only bound a hang.
#include <httplib.h>

#include <chrono>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/api/twin_http_util.hpp"

namespace {

using namespace std::chrono_literals;
using isac::twin::testing::eventually;
using isac::twin::testing::get_json;
using nlohmann::json;

// One hostile request and the status it must get.
struct Probe {
  std::string name, method, path, body, type;
  httplib::Headers headers;
  int status;
};

// The probes (deep nesting, bytes, headers, bodies).
std::vector<Probe> probes() {
  const std::string deep_arrays = std::string(100000, '[') + std::string(100000, ']');
  std::string deep_objects;
  for (int i = 0; i < 100000; ++i) deep_objects += "{\"a\":";
  deep_objects += '1';
  deep_objects.append(100000, '}');
  const std::string j = "application/json";
  std::vector<Probe> list;
  for (const std::string* deep : std::vector<const std::string*>{&deep_arrays, &deep_objects}) {
    const std::string kind = deep == &deep_arrays ? " (arrays)" : " (objects)";
    list.push_back({"control body" + kind, "POST", "/api/v1/control", *deep, j, {}, 400});
    list.push_back({"scenario PUT" + kind, "PUT", "/api/v1/scenario", *deep, j, {}, 400});
    list.push_back(
        {"training config" + kind, "POST", "/api/v1/training", "{\"epochs\":1,\"config\":" + *deep + "}", j, {}, 400});
    list.push_back(
        {"policy checkpoint" + kind, "POST", "/api/v1/policy", "{\"checkpoint\":" + *deep + "}", j, {}, 400});
    list.push_back({"evaluation" + kind, "POST", "/api/v1/evaluations", "{\"policy\":" + *deep + "}", j, {}, 400});
  }
  list.push_back({"invalid UTF-8 body", "POST", "/api/v1/control", "{\"command\":\"\xC3\x28\"}", j, {}, 400});
  list.push_back({"invalid UTF-8 header", "GET", "/api/v1/status", "", "", {{"X-Probe", "\xC3\x28"}}, 400});
  list.push_back({"invalid UTF-8 query", "GET", "/api/v1/episodes?format=%C3%28", "", "", {}, 400});
  list.push_back({"invalid UTF-8 path", "GET", "/api/v1/%C3%28", "", "", {}, 400});
  list.push_back(
      {"NUL in a policy id", "POST", "/api/v1/policy", R"({"checkpoint":"models/paper.pt\u0000.txt"})", j, {}, 400});
  list.push_back({"NUL in a static path", "GET", "/index.html%00.txt", "", "", {}, 400});
  list.push_back({"duplicate query parameter", "GET", "/api/v1/episodes?limit=1&limit=2", "", "", {}, 400});
  list.push_back({"foreign Host", "GET", "/api/v1/status", "", "", {{"Host", "evil.example"}}, 421});
  list.push_back({"foreign Origin",
                  "POST",
                  "/api/v1/control",
                  R"({"command":"pause"})",
                  j,
                  {{"Origin", "http://evil.example"}},
                  403});
  list.push_back({"text/plain body", "POST", "/api/v1/control", R"({"command":"pause"})", "text/plain", {}, 415});
  list.push_back(
      {"form body", "POST", "/api/v1/control", "command=pause", "application/x-www-form-urlencoded", {}, 415});
  return list;
}

// The twin's step count (-1 when it does not answer).
int64_t steps_of(httplib::Client& client) {
  const json m = get_json(client, "/api/v1/metrics");
  return m.is_object() ? m.value("steps", int64_t{-1}) : -1;
}

TEST(TwinProbeTest, NoHostileRequestStopsTheLoopOrTheApi) {
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  auto twin = isac::twin::testing::start_twin({"--config", isac::twin::testing::paper_config_path(), "--domain", domain,
                                               "--http", "127.0.0.1:0", "--deadline-ms", "10000", "--join-timeout-ms",
                                               "60000", "--data", isac::twin::testing::temp_path("probe-data")});
  const int port = isac::twin::testing::wait_for_http_port(*twin);
  ASSERT_GT(port, 0) << twin->err();
  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(60s);
  ASSERT_TRUE(eventually([&] { return steps_of(client) > 0; }, 120s)) << twin->err();
  for (const Probe& p : probes()) {
    httplib::Request req;
    req.method = p.method;
    req.path = p.path;
    req.headers = p.headers;
    req.body = p.body;
    if (!p.type.empty()) req.headers.emplace("Content-Type", p.type);
    const int64_t before = steps_of(client);
    auto r = client.send(req);
    ASSERT_TRUE(r) << p.name << ": no answer; " << twin->err().substr(0, 2000);
    EXPECT_EQ(r->status, p.status) << p.name << ": " << r->body.substr(0, 300);
    EXPECT_EQ(r->body.find("json.exception"), std::string::npos) << p.name;
    auto live = client.Get("/livez");
    ASSERT_TRUE(live && live->status == 200) << p.name << ": the API stopped";
    ASSERT_TRUE(eventually([&] { return steps_of(client) > before; }, 60s))
        << p.name << ": the twin stopped stepping; " << twin->err().substr(0, 2000);
  }
  auto stop = client.Post("/api/v1/control", R"({"command":"stop"})", "application/json");
  ASSERT_TRUE(stop);
  EXPECT_EQ(stop->status, 202);
  EXPECT_EQ(twin->wait(60s), 0) << twin->err();
}

}  // namespace
