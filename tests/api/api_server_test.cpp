// The API server against a fake twin: every route with good and bad input, the problem+json
// errors (400 naming the field, 401, 404, 405 with Allow, 413), and the OpenAPI document
// walked both ways (every listed route answers, every server route is listed).
#include <httplib.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "services/api/event_hub.hpp"
#include "services/api/policy_control.hpp"
#include "services/api/problem.hpp"
#include "services/api/server.hpp"
#include "services/sim/json_reader.hpp"
#include "tests/support/json_schema.hpp"

namespace {

using isac::api::Command;
using nlohmann::json;

// A twin that records what it is told.
class FakeTwin : public isac::api::TwinControl {
 public:
  isac::api::TwinStatus status() const override {
    std::lock_guard<std::mutex> lock(mu);
    return st;
  }
  json scenario() const override { return isac::sim::read_json_file(std::string(ISAC_CONFIG_DIR) + "/paper.json"); }
  std::optional<json> pending_scenario() const override {
    std::lock_guard<std::mutex> lock(mu);
    return pending;
  }
  std::optional<isac::api::Refusal> put_scenario(const json& document) override {
    std::lock_guard<std::mutex> lock(mu);
    pending = document;
    return std::nullopt;
  }
  json state_json() const override {
    std::lock_guard<std::mutex> lock(mu);
    return state;
  }
  isac::api::TwinMetrics metrics() const override {
    isac::api::TwinMetrics m;
    m.steps = 12;
    m.counters = {{"steps", "steps taken", 12}, {"missed_actions", "UAV-steps missed", 3}};
    m.step_latency.upper_bounds_s = {0.001, 0.01};
    m.step_latency.cumulative = {4, 10};
    m.step_latency.count = 11;
    m.step_latency.sum_s = 0.05;
    m.last_step = isac::api::StepMetrics{0.5, 0.25, 1.5, 0.75};
    return m;
  }
  std::optional<isac::api::Refusal> submit(const Command& c) override {
    std::lock_guard<std::mutex> lock(mu);
    if (c.kind == Command::Kind::kStep && st.mode != isac::api::Mode::kPaused) {
      return isac::api::Refusal{"step needs a paused twin (mode is running)"};
    }
    commands.push_back(c);
    return std::nullopt;
  }

  mutable std::mutex mu;
  isac::api::TwinStatus st{42,    7, isac::api::Mode::kRunning, 1, 5, 3, {0, 1, 2}, "dds", true, "", std::nullopt,
                           false, ""};
  std::optional<json> pending;
  json state = nullptr;
  std::vector<Command> commands;
};

// Checkpoints and activations, recorded.
class FakePolicy : public isac::api::PolicyControl {
 public:
  std::vector<isac::api::CheckpointInfo> checkpoints() const override {
    isac::api::CheckpointInfo c;
    c.id = "models/paper.pt";
    c.path = "/x/models/paper.pt";
    c.bytes = 195325;
    c.modified = "2026-12-14T21:54:00Z";
    c.sha256 = std::string(64, 'a');
    return {c};
  }
  std::variant<isac::api::PolicyActivation, isac::api::Refusal> activate(const std::string& reference) override {
    std::lock_guard<std::mutex> lock(mu);
    activated.push_back(reference);
    if (reference.find("..") != std::string::npos) {
      throw isac::sim::ConfigError("checkpoint = \"" + reference +
                                   "\": expected a checkpoint inside the models folder");
    }
    if (reference == "models/missing.pt") throw std::out_of_range("no checkpoint models/missing.pt");
    if (reference == "models/misfit.pt") {
      return isac::api::Refusal{
          "checkpoint models/misfit.pt does not fit the scenario: policy.obs_size = 38: the "
          "scenario has 62"};
    }
    return isac::api::PolicyActivation{reference, std::string(64, 'b'), 42, 2};
  }
  mutable std::mutex mu;
  std::vector<std::string> activated;
};

class ApiServerTest : public ::testing::Test {
 protected:
  void start(const std::string& token = "", size_t limit = 1 << 20) {
    isac::api::ApiOptions o;
    o.token = token;
    o.body_limit_bytes = limit;
    isac::api::ApiParts parts;
    parts.policy = &policy;
    parts.events = &events;
    server = std::make_unique<isac::api::ApiServer>(twin, history, o, parts);
    client = std::make_unique<httplib::Client>("127.0.0.1", server->port());
  }
  void SetUp() override { start(); }

  // Asserts `r` is a problem with `status` (and `field` when given); returns its document.
  static json problem(const httplib::Result& r, int status, const std::string& field = "") {
    EXPECT_TRUE(r);
    if (!r) return {};
    EXPECT_EQ(r->status, status) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
    json p = json::parse(r->body);
    EXPECT_EQ(p.at("status"), status);
    EXPECT_TRUE(p.at("title").is_string());
    EXPECT_TRUE(p.at("detail").is_string());
    EXPECT_TRUE(p.at("type").is_string());
    if (!field.empty()) {
      EXPECT_EQ(p.value("field", ""), field) << r->body;
    }
    return p;
  }

  httplib::Result post(const std::string& path, const std::string& body, const httplib::Headers& headers = {}) {
    return client->Post(path.c_str(), headers, body, "application/json");
  }

  // Expects `r` to be an answer docs/openapi.json documents for `method` on `path` (its path
  // key), with a body that validates against the documented schema.
  static void expect_documented(const httplib::Result& r, const std::string& path, const std::string& method) {
    ASSERT_TRUE(r) << method << " " << path;
    const std::string type = r->get_header_value("Content-Type");
    // A JSON body is checked as JSON; text (Prometheus, CSV) as a string.
    const json body = type.find("json") != std::string::npos ? json::parse(r->body) : json(r->body);
    const auto errors =
        isac::testing::response_schema_errors(isac::api::openapi_document(), path, method, r->status, type, body);
    for (const std::string& e : errors) ADD_FAILURE() << e << "\n" << r->body.substr(0, 400);
  }

  FakeTwin twin;
  FakePolicy policy;
  isac::api::MemoryRunHistory history;
  isac::api::EventHub events;
  std::unique_ptr<isac::api::ApiServer> server;
  std::unique_ptr<httplib::Client> client;
};

TEST_F(ApiServerTest, LivezAndReadyz) {
  auto r = client->Get("/livez");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(json::parse(r->body)["status"], "alive");
  r = client->Get("/readyz");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  twin.st.matched_uavs = {0, 2};
  const json p = problem(client->Get("/readyz"), 503);
  EXPECT_NE(p["detail"].get<std::string>().find("2 of 3"), std::string::npos);
}

TEST_F(ApiServerTest, StatusNamesModeEpisodeStepAndMatchedUavs) {
  twin.st.mode = isac::api::Mode::kPaused;
  auto r = client->Get("/api/v1/status");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json s = json::parse(r->body);
  EXPECT_EQ(s["run_id"], 42);
  EXPECT_EQ(s["mode"], "paused");
  EXPECT_EQ(s["episode"], 1);
  EXPECT_EQ(s["step"], 5);
  EXPECT_EQ(s["matched_uavs"], json::array({0, 1, 2}));
  EXPECT_EQ(s["policy"], "dds");
}

TEST_F(ApiServerTest, UnknownRoute404WrongMethod405WithAllow) {
  problem(client->Get("/api/v1/nope"), 404);
  problem(client->Get("/api/v1/status/"), 404);
  auto r = client->Delete("/api/v1/scenario");
  problem(r, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET, HEAD, PUT");
  r = client->Get("/api/v1/control");
  problem(r, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "POST");
  problem(post("/api/v1/status", "{}"), 405);
}

TEST_F(ApiServerTest, ControlAcceptsEveryCommand) {
  for (const char* c : {"start", "pause", "resume", "stop", "reset"}) {
    auto r = post("/api/v1/control", json{{"command", c}}.dump());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 202) << c << ": " << r->body;
  }
  auto r = post("/api/v1/control", R"({"command": "reset", "seed": 9223372036854775807})");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  twin.st.mode = isac::api::Mode::kPaused;
  r = post("/api/v1/control", R"({"command": "step", "steps": 3})");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  ASSERT_EQ(twin.commands.size(), 7u);
  EXPECT_EQ(twin.commands[5].seed.value(), 9223372036854775807ULL);
  EXPECT_EQ(twin.commands[6].kind, Command::Kind::kStep);
  EXPECT_EQ(twin.commands[6].steps, 3u);
}

TEST_F(ApiServerTest, ControlRejectsBadBodiesNamingTheField) {
  problem(post("/api/v1/control", ""), 400);
  problem(post("/api/v1/control", "{\"command\": "), 400);
  problem(post("/api/v1/control", "[1]"), 400);
  problem(post("/api/v1/control", "{}"), 400, "command");
  const json p = problem(post("/api/v1/control", R"({"command": "jump"})"), 400, "command");
  EXPECT_NE(p.value("allowed", "").find("pause"), std::string::npos);
  problem(post("/api/v1/control", R"({"command": 3})"), 400, "command");
  problem(post("/api/v1/control", R"({"command": "pause", "speed": 2})"), 400, "speed");
  problem(post("/api/v1/control", R"({"command": "step", "steps": 0})"), 400, "steps");
  problem(post("/api/v1/control", R"({"command": "step", "steps": "3"})"), 400, "steps");
  problem(post("/api/v1/control", R"({"command": "step", "steps": 1.5})"), 400, "steps");
  problem(post("/api/v1/control", R"({"command": "step", "steps": 1e300})"), 400, "steps");
  problem(post("/api/v1/control", R"({"command": "step", "steps": 1e999})"), 400);
  problem(post("/api/v1/control", R"({"command": "reset", "seed": -1})"), 400, "seed");
  problem(post("/api/v1/control", R"({"command": "reset", "seed": 18446744073709551615})"), 400, "seed");
  problem(post("/api/v1/control", R"({"command": "reset", "seed": 99999999999999999999999})"), 400, "seed");
  problem(post("/api/v1/control", R"({"command": "pause", "seed": 1})"), 400, "seed");
  problem(post("/api/v1/control", R"({"command": "pause"} {})"), 400);
  EXPECT_TRUE(twin.commands.empty());
  // A command the twin cannot apply now: 409.
  problem(post("/api/v1/control", R"({"command": "step", "steps": 2})"), 409);
}

TEST_F(ApiServerTest, OversizedBodyIs413) {
  server.reset();
  start("", 1000);
  const std::string big = "{\"command\": \"pause\", \"pad\": \"" + std::string(5000, 'x') + "\"}";
  problem(post("/api/v1/control", big), 413);
  EXPECT_TRUE(twin.commands.empty());
}

TEST_F(ApiServerTest, MutatingRoutesNeedTheBearerToken) {
  server.reset();
  start("s3cret-token");
  const json p = problem(post("/api/v1/control", R"({"command": "pause"})"), 401);
  EXPECT_EQ(p["detail"].get<std::string>().find("s3cret"), std::string::npos);
  problem(post("/api/v1/control", R"({"command": "pause"})", {{"Authorization", "Bearer wrong"}}), 401);
  problem(post("/api/v1/control", R"({"command": "pause"})", {{"Authorization", "Bearer s3cret-token2"}}), 401);
  problem(post("/api/v1/control", R"({"command": "pause"})", {{"Authorization", "s3cret-token"}}), 401);
  auto r = client->Put("/api/v1/scenario", {{"Authorization", "Bearer nope"}}, "{}", "application/json");
  problem(r, 401);
  EXPECT_TRUE(twin.commands.empty());
  r = post("/api/v1/control", R"({"command": "pause"})", {{"Authorization", "Bearer s3cret-token"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202);
  EXPECT_EQ(twin.commands.size(), 1u);
  // Reads need none.
  r = client->Get("/api/v1/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST_F(ApiServerTest, ScenarioGetAndValidatedPut) {
  auto r = client->Get("/api/v1/scenario");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  json config = json::parse(r->body)["config"];
  EXPECT_TRUE(json::parse(r->body)["pending"].is_null());
  config["episode"]["max_steps"] = 7;
  r = client->Put("/api/v1/scenario", config.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  ASSERT_TRUE(twin.pending);
  EXPECT_EQ((*twin.pending)["episode"]["max_steps"], 7);
  r = client->Get("/api/v1/scenario");
  EXPECT_EQ(json::parse(r->body)["pending"]["episode"]["max_steps"], 7);

  twin.pending.reset();
  json bad = config;
  bad["episode"]["max_steps"] = 0;
  json p = problem(client->Put("/api/v1/scenario", bad.dump(), "application/json"), 400, "episode.max_steps");
  EXPECT_FALSE(p.value("allowed", "").empty());
  bad = config;
  bad["episode"]["max_stepz"] = 5;
  problem(client->Put("/api/v1/scenario", bad.dump(), "application/json"), 400, "episode.max_stepz");
  bad = config;
  bad["uav"] = "fast";
  problem(client->Put("/api/v1/scenario", bad.dump(), "application/json"), 400, "uav");
  bad = config;
  bad["train"]["learning_rate"] = -1;
  problem(client->Put("/api/v1/scenario", bad.dump(), "application/json"), 400, "train.learning_rate");
  problem(client->Put("/api/v1/scenario", "", "application/json"), 400);
  problem(client->Put("/api/v1/scenario", "{\"area\":", "application/json"), 400);
  EXPECT_FALSE(twin.pending);
}

TEST_F(ApiServerTest, StateIs503UntilPublished) {
  problem(client->Get("/api/v1/state"), 503);
  twin.state = {{"episode", 2}, {"step", 4}};
  auto r = client->Get("/api/v1/state");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(json::parse(r->body)["step"], 4);
}

TEST_F(ApiServerTest, EpisodesPagesFiltersAndCsv) {
  history.begin_run({42, 7, "dds", json::object(), "t0", "", 0});
  history.begin_run({43, 8, "dds", json::object(), "t1", "", 0});
  for (uint64_t e = 0; e < 5; ++e) history.add_episode({42, e, 7, 100 + e, 40, 0.1 * e, 0, 0, 0, 0, 0, "t"});
  history.add_episode({43, 0, 8, 200, 40, 0.9, 0, 0, 0, 0, 0, "t"});
  auto r = client->Get("/api/v1/episodes?run=42&limit=2&offset=1");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  json page = json::parse(r->body);
  EXPECT_EQ(page["total"], 5);
  ASSERT_EQ(page["episodes"].size(), 2u);
  EXPECT_EQ(page["episodes"][0]["episode"], 1);
  EXPECT_EQ(page["episodes"][1]["world_seed"], 102);
  r = client->Get("/api/v1/episodes");
  EXPECT_EQ(json::parse(r->body)["total"], 6);
  r = client->Get("/api/v1/episodes?run=43&format=csv");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type").rfind("text/csv", 0), 0u);
  EXPECT_EQ(std::count(r->body.begin(), r->body.end(), '\n'), 2);
  EXPECT_NE(r->body.find("43,0,8,200,40,0.9"), std::string::npos) << r->body;
  problem(client->Get("/api/v1/episodes?limit=0"), 400, "limit");
  problem(client->Get("/api/v1/episodes?limit=abc"), 400, "limit");
  problem(client->Get("/api/v1/episodes?offset=-1"), 400, "offset");
  problem(client->Get("/api/v1/episodes?run=99999999999999999999999"), 400, "run");
  problem(client->Get("/api/v1/episodes?format=xml"), 400, "format");
  problem(client->Get("/api/v1/episodes?page=2"), 400, "page");
  problem(client->Get("/api/v1/status?verbose=1"), 400, "verbose");
  r = client->Get("/api/v1/runs");
  ASSERT_TRUE(r);
  const json runs = json::parse(r->body)["runs"];
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0]["episodes"], 5);
  EXPECT_TRUE(runs[0]["ended_at"].is_null());
}

TEST_F(ApiServerTest, MetricsJsonAndPrometheusText) {
  auto r = client->Get("/api/v1/metrics");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json m = json::parse(r->body);
  EXPECT_EQ(m["counters"]["missed_actions"], 3);
  EXPECT_EQ(m["last_step"]["coverage"], 0.5);
  problem(client->Get("/nope"), 404);
  r = client->Get("/metrics");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type").rfind("text/plain; version=0.0.4", 0), 0u);
  const std::string& t = r->body;
  for (const char* line :
       {"isac_twin_missed_actions_total 3\n", "isac_twin_steps_total 12\n",
        "# TYPE isac_step_latency_seconds histogram\n", "isac_step_latency_seconds_bucket{le=\"0.001\"} 4\n",
        "isac_step_latency_seconds_bucket{le=\"+Inf\"} 11\n", "isac_step_latency_seconds_count 11\n",
        "isac_step_coverage_ratio 0.5\n", "isac_step_instant_coverage_ratio 0.25\n", "isac_step_reward 1.5\n",
        "isac_step_efficiency_ratio 0.75\n", "isac_episode_coverage_ratio 0\n",
        "isac_http_requests_total{route=\"other\",status=\"404\"} 1\n",
        "isac_http_requests_total{route=\"/api/v1/metrics\",status=\"200\"} 1\n"}) {
    EXPECT_NE(t.find(line), std::string::npos) << "missing " << line << " in\n" << t;
  }
  // Every sample line is "name{labels} value" with an isac_ name.
  std::istringstream lines(t);
  for (std::string line; std::getline(lines, line);) {
    if (line.empty() || line[0] == '#') continue;
    EXPECT_EQ(line.rfind("isac_", 0), 0u) << line;
  }
}

TEST(ProblemTest, FieldAndAllowedFromValidatorMessages) {
  auto p =
      isac::api::bad_field_problem("request body: episode.max_steps = 0: expected an integer in [1, 100000], got 0");
  EXPECT_EQ(p.field, "episode.max_steps");
  EXPECT_EQ(p.allowed, "an integer in [1, 100000]");
  p = isac::api::bad_field_problem("policy.x: unknown key (expected one of a, b)");
  EXPECT_EQ(p.field, "policy.x");
  EXPECT_EQ(p.allowed, "one of a, b");
  p = isac::api::bad_field_problem("episode.max_steps = 0 is out of range [1, 1e+06]");
  EXPECT_EQ(p.field, "episode.max_steps");
  EXPECT_EQ(p.allowed, "[1, 1e+06]");
  p = isac::api::bad_field_problem("request body: parse error at line 1");
  EXPECT_EQ(p.field, "");
  EXPECT_EQ(p.status, 400);
}

// The OpenAPI document lists exactly the server's routes and methods, and every listed GET answers.
TEST_F(ApiServerTest, OpenApiListsEveryRouteAndEveryListedRouteAnswers) {
  auto r = client->Get("/api/v1/openapi.json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json doc = json::parse(r->body);
  EXPECT_EQ(doc["openapi"], "3.1.0");
  std::set<std::string> listed, served;
  for (const auto& [path, item] : doc["paths"].items()) {
    for (const auto& [method, op] : item.items()) {
      std::string m = method;
      std::transform(m.begin(), m.end(), m.begin(), ::toupper);
      listed.insert(m + " " + path);
      EXPECT_TRUE(op.contains("responses")) << m << " " << path;
    }
  }
  for (const auto& route : isac::api::routes()) {
    for (const std::string& m : route.methods) served.insert(m + " " + route.path);
  }
  EXPECT_EQ(listed, served);
  twin.state = {{"step", 0}};
  twin.st.mode = isac::api::Mode::kPaused;
  // A good request body per mutating route (the others get "{}": a documented 4xx at least).
  const std::map<std::string, std::string> bodies = {
      {"POST /api/v1/control", R"({"command": "pause"})"},
      {"PUT /api/v1/scenario", twin.scenario().dump()},
      {"POST /api/v1/policy", R"({"checkpoint": "models/paper.pt"})"},
  };
  for (const std::string& entry : listed) {
    const std::string method = entry.substr(0, entry.find(' ')), path = entry.substr(entry.find(' ') + 1);
    // The job routes need a JobControl: tests/api/job_routes_test.cpp walks them.
    if (path.rfind("/api/v1/training", 0) == 0 || path.rfind("/api/v1/evaluations", 0) == 0) continue;
    if (path == "/api/v1/stream") {
      // An endless body: its status and content type, then the client leaves.
      int status = 0;
      std::string type;
      client->Get(
          path.c_str(),
          [&](const httplib::Response& head) {
            status = head.status;
            type = head.get_header_value("Content-Type");
            return false;
          },
          [](const char*, size_t) { return false; });
      EXPECT_EQ(status, 200) << entry;
      EXPECT_EQ(type, "text/event-stream") << entry;
      EXPECT_TRUE(doc["paths"][path]["get"]["responses"].contains(std::to_string(status))) << entry;
      continue;
    }
    // A path with {id} segments is asked for id 1.
    const std::string concrete = std::regex_replace(path, std::regex("\\{[a-z_]+\\}"), "1");
    const auto body = bodies.find(entry);
    const std::string text = body == bodies.end() ? "{}" : body->second;
    httplib::Result res = method == "GET"      ? client->Get(concrete.c_str())
                          : method == "POST"   ? post(concrete, text)
                          : method == "DELETE" ? client->Delete(concrete.c_str())
                                               : client->Put(concrete.c_str(), text, "application/json");
    ASSERT_TRUE(res) << entry;
    if (body != bodies.end() || (method == "GET" && concrete == path)) {
      EXPECT_LT(res->status, 300) << entry << ": " << res->body;
    }
    // Each answer's status is one the document lists, and its body validates against the schema.
    std::string m = method;
    std::transform(m.begin(), m.end(), m.begin(), ::tolower);
    expect_documented(res, path, m);
  }
}

TEST_F(ApiServerTest, CheckpointsAreListedAndPolicyActivationIsCheckedAndAnswered) {
  auto r = client->Get("/api/v1/checkpoints");
  expect_documented(r, "/api/v1/checkpoints", "get");
  EXPECT_EQ(json::parse(r->body)["checkpoints"][0]["id"], "models/paper.pt");
  r = post("/api/v1/policy", R"({"checkpoint": "models/paper.pt"})");
  expect_documented(r, "/api/v1/policy", "post");
  ASSERT_EQ(r->status, 202) << r->body;
  EXPECT_EQ(json::parse(r->body)["from_episode"], 2);
  // A training job's id as an integer names its checkpoint.
  r = post("/api/v1/policy", R"({"checkpoint": 3})");
  ASSERT_EQ(r->status, 202) << r->body;
  EXPECT_EQ(policy.activated.back(), "jobs/3");
  // Bad bodies: missing, wrong types, empty, unknown keys, huge or negative ids, not JSON.
  for (const std::string& bad :
       {std::string(R"({})"), std::string(R"({"checkpoint": ""})"), std::string(R"({"checkpoint": true})"),
        std::string(R"({"checkpoint": ["models/paper.pt"]})"), std::string(R"({"checkpoint": null})"),
        std::string(R"({"checkpoint": -1})"), std::string(R"({"checkpoint": 0})"),
        std::string(R"({"checkpoint": 99999999999999999999999})"), std::string(R"({"checkpoint": 1.5})"),
        std::string(R"({"checkpoint": "models/paper.pt", "force": true})"), std::string(R"("models/paper.pt")"),
        std::string(R"({"checkpoint": "models/paper.pt")")}) {
    const auto res = post("/api/v1/policy", bad);
    expect_documented(res, "/api/v1/policy", "post");
    const json p = problem(res, 400);
    if (bad != R"({"checkpoint": "models/paper.pt")" && bad != R"("models/paper.pt")") {
      EXPECT_TRUE(p.value("field", "") == "checkpoint" || p.value("field", "") == "force") << bad << " " << p;
    }
  }
  EXPECT_EQ(problem(client->Post("/api/v1/policy", "", "application/json"), 400)["status"], 400);
  // Traversal is refused naming the field (the twin confines paths; the fake refuses "..").
  problem(post("/api/v1/policy", R"({"checkpoint": "models/../../etc/passwd"})"), 400, "checkpoint");
  problem(post("/api/v1/policy", R"({"checkpoint": "models/missing.pt"})"), 404);
  const json misfit = problem(post("/api/v1/policy", R"({"checkpoint": "models/misfit.pt"})"), 409, "checkpoint");
  EXPECT_NE(misfit["detail"].get<std::string>().find("policy.obs_size = 38: the scenario has 62"), std::string::npos);
  problem(client->Get("/api/v1/policy"), 405);
}

TEST_F(ApiServerTest, PolicyNeedsTheBearerTokenAndIs503WithoutThePart) {
  start("s3cret");
  problem(post("/api/v1/policy", R"({"checkpoint": "models/paper.pt"})"), 401);
  const auto ok = post("/api/v1/policy", R"({"checkpoint": "models/paper.pt"})", {{"Authorization", "Bearer s3cret"}});
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 202);
  // A server without the policy part.
  server = std::make_unique<isac::api::ApiServer>(twin, history, isac::api::ApiOptions{});
  client = std::make_unique<httplib::Client>("127.0.0.1", server->port());
  problem(client->Get("/api/v1/checkpoints"), 503);
}

}  // namespace
