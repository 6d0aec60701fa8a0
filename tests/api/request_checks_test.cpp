// The requests the API refuses before any route runs (services/api/request_checks.hpp), against
// a server on 127.0.0.1 with a fake twin: deep nesting (400 naming the limit), invalid UTF-8
// and NUL bytes anywhere (400, never 500), duplicate query parameters (400, titled as a query
// error), bodies that are not application/json (415), a foreign Host (421) or Origin (403), the
// CORS headers of an allowed origin, the bearer scheme in any case. After each refusal the fake
// twin holds no command and the server still answers.
#include "services/api/request_checks.hpp"

#include <httplib.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "services/api/policy_control.hpp"
#include "services/api/server.hpp"
#include "services/sim/json_reader.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A twin that counts what it is told.
class CountingTwin : public isac::api::TwinControl {
 public:
  isac::api::TwinStatus status() const override {
    std::lock_guard<std::mutex> lock(mu);
    return st;
  }
  json scenario() const override { return isac::sim::read_json_file(std::string(ISAC_CONFIG_DIR) + "/paper.json"); }
  std::optional<json> pending_scenario() const override { return std::nullopt; }
  std::optional<isac::api::Refusal> put_scenario(const json&) override {
    std::lock_guard<std::mutex> lock(mu);
    ++puts;
    return std::nullopt;
  }
  json state_json() const override { return {{"step", 1}}; }
  isac::api::TwinMetrics metrics() const override { return {}; }
  std::optional<isac::api::Refusal> submit(const isac::api::Command&) override {
    std::lock_guard<std::mutex> lock(mu);
    ++commands;
    return std::nullopt;
  }
  mutable std::mutex mu;
  isac::api::TwinStatus st{1,     1, isac::api::Mode::kRunning, 0, 0, 5, {0, 2, 3}, "dds", true, "", std::nullopt,
                           false, ""};
  int commands = 0, puts = 0;
};

// A policy part that records activations.
class RecordingPolicy : public isac::api::PolicyControl {
 public:
  std::vector<isac::api::CheckpointInfo> checkpoints() const override { return {}; }
  std::variant<isac::api::PolicyActivation, isac::api::Refusal> activate(const std::string& reference) override {
    activated.push_back(reference);
    return isac::api::PolicyActivation{reference, std::string(64, 'b'), 1, 1};
  }
  std::vector<std::string> activated;
};

class RequestChecksTest : public ::testing::Test {
 protected:
  void start(isac::api::ApiOptions o = {}) {
    web = fs::path(::testing::TempDir()) / ("request_checks_web_" + std::to_string(::getpid()));
    fs::create_directories(web);
    std::ofstream(web / "index.html") << "<html>twin</html>";
    o.web_dir = web.string();
    isac::api::ApiParts parts;
    parts.policy = &policy;
    server = std::make_unique<isac::api::ApiServer>(twin, history, o, parts);
    client = std::make_unique<httplib::Client>("127.0.0.1", server->port());
  }
  void SetUp() override { start(); }
  void TearDown() override {
    server.reset();
    fs::remove_all(web);
  }

  // Asserts `r` is a problem with `status`; returns its document.
  static json problem(const httplib::Result& r, int status) {
    EXPECT_TRUE(r);
    if (!r) return {};
    EXPECT_EQ(r->status, status) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
    EXPECT_TRUE(isac::api::valid_utf8(r->body));
    json p = json::parse(r->body);
    EXPECT_EQ(p.at("status"), status);
    return p;
  }
  // The server still answers and nothing reached the twin.
  void expect_untouched() {
    auto r = client->Get("/livez");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(twin.commands, 0);
    EXPECT_EQ(twin.puts, 0);
    EXPECT_TRUE(policy.activated.empty());
  }
  httplib::Result post(const std::string& path, const std::string& body, const httplib::Headers& headers = {},
                       const std::string& type = "application/json") {
    return client->Post(path.c_str(), headers, body, type.c_str());
  }

  fs::path web;
  CountingTwin twin;
  RecordingPolicy policy;
  isac::api::MemoryRunHistory history;
  std::unique_ptr<isac::api::ApiServer> server;
  std::unique_ptr<httplib::Client> client;
};

// `depth` nested arrays, or objects {"a": ...}, around 1.
std::string nested(size_t depth, bool objects) {
  std::string text;
  for (size_t i = 0; i < depth; ++i) text += objects ? "{\"a\":" : "[";
  text += "1";
  for (size_t i = 0; i < depth; ++i) text += objects ? "}" : "]";
  return text;
}

TEST_F(RequestChecksTest, DeepNestingIs400NamingTheLimitOnEveryBody) {
  for (const bool objects : {false, true}) {
    const std::string deep = nested(100000, objects);
    for (const std::string& body :
         {deep, "{\"command\": " + deep + "}", "{\"checkpoint\": " + deep + "}", std::string(100000, '[')}) {
      for (const char* path : {"/api/v1/control", "/api/v1/policy"}) {
        const json p = problem(post(path, body), 400);
        EXPECT_NE(p["detail"].get<std::string>().find("limit of 64 levels"), std::string::npos) << p;
      }
      const json p = problem(client->Put("/api/v1/scenario", body, "application/json"), 400);
      EXPECT_NE(p["detail"].get<std::string>().find("limit of 64 levels"), std::string::npos) << p;
      expect_untouched();
    }
  }
  // 64 levels are within the limit (a 400 about the command, not the depth).
  const json p = problem(post("/api/v1/control", "{\"command\": " + nested(63, false) + "}"), 400);
  EXPECT_EQ(p["detail"].get<std::string>().find("levels"), std::string::npos) << p;
  EXPECT_THROW(isac::sim::parse_json_text(nested(65, true), "x"), isac::sim::ConfigError);
  EXPECT_NO_THROW(isac::sim::parse_json_text(nested(64, true), "x"));
}

TEST_F(RequestChecksTest, InvalidUtf8AnywhereIs400NotA500) {
  const std::string bad = "\xC3\x28", overlong = "\xC0\xAF", surrogate = "\xED\xA0\x80";
  for (const std::string& b : {bad, overlong, surrogate, std::string("\xF5\x80\x80\x80"), std::string("\xE2\x82")}) {
    // In a body: a string, a key, outside a string.
    for (const std::string& body : {"{\"command\": \"" + b + "\"}", "{\"" + b + "\": 1}", "{" + b + "}"}) {
      const json p = problem(post("/api/v1/control", body), 400);
      EXPECT_EQ(p["detail"].get<std::string>().find("json.exception"), std::string::npos) << p;
    }
    // In a header, the query, the path.
    problem(client->Get("/api/v1/status", {{"X-Name", b}}), 400);
    problem(client->Get(("/api/v1/episodes?format=" + b).c_str()), 400);
    problem(client->Get(("/api/v1/episodes?" + b + "=1").c_str()), 400);
    problem(client->Get(("/api/v1/" + b).c_str()), 400);
    problem(client->Get(("/" + b + ".html").c_str()), 400);
    expect_untouched();
  }
  EXPECT_TRUE(isac::api::valid_utf8("plain \xC3\xA9 \xE2\x82\xAC \xF0\x9F\x9A\x81"));
}

TEST_F(RequestChecksTest, NulBytesAreRefusedInPathsQueriesAndPolicyIds) {
  auto r = client->Get("/index.html");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  problem(client->Get("/index.html%00.txt"), 400);
  problem(client->Get("/api/v1/status%00"), 400);
  problem(client->Get("/api/v1/episodes?format=json%00csv"), 400);
  const json p = problem(post("/api/v1/policy", R"({"checkpoint": "models/paper.pt\u0000.txt"})"), 400);
  EXPECT_EQ(p.value("field", ""), "checkpoint");
  expect_untouched();
}

TEST_F(RequestChecksTest, DuplicateAndUnknownQueryParametersAre400TitledAsSuch) {
  json p = problem(client->Get("/api/v1/episodes?limit=1&limit=2"), 400);
  EXPECT_EQ(p["field"], "limit");
  EXPECT_EQ(p["title"], "invalid query parameter");
  p = problem(client->Get("/api/v1/episodes?limit=0"), 400);
  EXPECT_EQ(p["title"], "invalid query parameter");
  p = problem(client->Get("/api/v1/episodes?format=xml"), 400);
  EXPECT_EQ(p["title"], "invalid query parameter");
  p = problem(client->Get("/api/v1/status?x=1"), 400);
  EXPECT_EQ(p["title"], "invalid query parameter");
  EXPECT_EQ(p["field"], "x");
  auto r = client->Get("/api/v1/episodes?limit=2&offset=1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST_F(RequestChecksTest, MutatingRoutesTakeOnlyJsonBodies) {
  for (const char* type : {"text/plain", "text/plain;charset=UTF-8", "application/x-www-form-urlencoded", ""}) {
    problem(post("/api/v1/control", R"({"command": "pause"})", {}, type), 415);
    problem(client->Put("/api/v1/scenario", twin.scenario().dump(), type), 415);
    problem(post("/api/v1/policy", R"({"checkpoint": "models/paper.pt"})", {}, type), 415);
  }
  problem(post("/api/v1/control", "command=pause", {}, "application/x-www-form-urlencoded"), 415);
  // What an HTML form of another page can send: a multipart body.
  problem(client->Post("/api/v1/control", httplib::MultipartFormDataItems{{"command", "pause", "", ""}}), 415);
  expect_untouched();
  auto r = post("/api/v1/control", R"({"command": "pause"})", {}, "Application/JSON; charset=utf-8");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
}

TEST_F(RequestChecksTest, ForeignHostIs421AndForeignOriginIs403OnEveryRoute) {
  for (const auto& route : isac::api::routes()) {
    const std::string path = std::string(route.path) == "/api/v1/training/{id}"      ? "/api/v1/training/1"
                             : std::string(route.path) == "/api/v1/evaluations/{id}" ? "/api/v1/evaluations/1"
                                                                                     : route.path;
    for (const std::string& method : route.methods) {
      httplib::Request req;
      req.method = method;
      req.path = path;
      req.set_header("Host", "evil.example:" + std::to_string(server->port()));
      if (method != "GET") {
        req.body = R"({"command": "pause"})";
        req.set_header("Content-Type", "application/json");
      }
      problem(client->send(req), 421);
      httplib::Request cross = req;
      cross.headers.clear();
      cross.set_header("Origin", "http://evil.example");
      if (method != "GET") cross.set_header("Content-Type", "application/json");
      auto r = client->send(cross);
      problem(r, 403);
      EXPECT_FALSE(r->has_header("Access-Control-Allow-Origin"));
    }
  }
  problem(client->Get("/index.html", {{"Host", "evil.example"}}), 421);
  expect_untouched();
  // The twin's own names and origin.
  const std::string port = std::to_string(server->port());
  for (const std::string& host :
       {"127.0.0.1:" + port, "localhost:" + port, std::string("LOCALHOST"), "[::1]:" + port}) {
    auto r = client->Get("/api/v1/status", {{"Host", host}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << host;
  }
  auto r = post("/api/v1/control", R"({"command": "pause"})", {{"Origin", "http://127.0.0.1:" + port}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  EXPECT_FALSE(r->has_header("Access-Control-Allow-Origin"));
  problem(post("/api/v1/control", R"({"command": "pause"})", {{"Origin", "null"}}), 403);
  problem(post("/api/v1/control", R"({"command": "pause"})", {{"Origin", "http://127.0.0.1:1"}}), 403);
}

TEST_F(RequestChecksTest, AllowedHostsAndOriginsGetInWithCorsHeaders) {
  isac::api::ApiOptions o;
  o.allowed_hosts = {"Twin.Example"};
  o.allowed_origins = {"http://dash.example:9000"};
  server.reset();
  start(o);
  auto r = client->Get("/api/v1/status", {{"Host", "twin.example:8080"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = post("/api/v1/control", R"({"command": "pause"})", {{"Origin", "http://dash.example:9000"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "http://dash.example:9000");
  // The preflight of a cross-origin JSON POST.
  httplib::Request pre;
  pre.method = "OPTIONS";
  pre.path = "/api/v1/control";
  pre.set_header("Origin", "http://dash.example:9000");
  pre.set_header("Access-Control-Request-Method", "POST");
  r = client->send(pre);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 204);
  EXPECT_EQ(r->get_header_value("Access-Control-Allow-Methods"), "POST");
  EXPECT_NE(r->get_header_value("Access-Control-Allow-Headers").find("Content-Type"), std::string::npos);
  problem(client->Get("/api/v1/status", {{"Host", "other.example"}}), 421);
  problem(client->Get("/api/v1/status", {{"Origin", "http://dash.example:9001"}}), 403);
}

TEST_F(RequestChecksTest, BearerSchemeIsCaseInsensitive) {
  isac::api::ApiOptions o;
  o.token = "s3cret";
  server.reset();
  start(o);
  for (const char* scheme : {"Bearer", "bearer", "BEARER", "bEaReR"}) {
    auto r = post("/api/v1/control", R"({"command": "pause"})", {{"Authorization", std::string(scheme) + " s3cret"}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 202) << scheme;
  }
  problem(post("/api/v1/control", R"({"command": "pause"})", {{"Authorization", "Basic s3cret"}}), 401);
  problem(post("/api/v1/control", R"({"command": "pause"})", {{"Authorization", "Bearers3cret"}}), 401);
  EXPECT_EQ(isac::api::bearer_token("bearer  tok").value_or(""), "tok");
  EXPECT_FALSE(isac::api::bearer_token("Token tok"));
}

TEST_F(RequestChecksTest, ReadyzNamesTheUavsWithoutAMatchedAgent) {
  const json p = problem(client->Get("/readyz"), 503);
  EXPECT_NE(p["detail"].get<std::string>().find("3 of 5"), std::string::npos) << p;
  EXPECT_NE(p["detail"].get<std::string>().find("UAV 1, 4"), std::string::npos) << p;
}

TEST(RequestGate, NamesOfATwinBoundToEveryAddressIncludeTheMachinesOwn) {
  const isac::api::RequestGate gate = isac::api::make_request_gate("0.0.0.0", {}, {});
  EXPECT_NE(std::find(gate.hosts.begin(), gate.hosts.end(), "127.0.0.1"), gate.hosts.end());
  EXPECT_NE(std::find(gate.hosts.begin(), gate.hosts.end(), "localhost"), gate.hosts.end());
  EXPECT_EQ(std::find(gate.hosts.begin(), gate.hosts.end(), "evil.example"), gate.hosts.end());
  EXPECT_EQ(isac::api::host_name_of("[::1]:8080"), "::1");
  EXPECT_EQ(isac::api::host_name_of("LocalHost:80"), "localhost");
  EXPECT_EQ(isac::api::host_name_of("::1"), "::1");
}

}  // namespace
