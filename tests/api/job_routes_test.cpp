// The job routes (/api/v1/training..., /api/v1/evaluations...) of the API server, with a real
// JobRunner and a fake `isac` (tests/jobs/fake_isac.hpp): good requests (202, the job and its
// url, progress to finished, cancel, the evaluation's result), bad input of every kind
// (malformed JSON, empty, wrong types, unknown fields, out-of-range and huge numbers, bad
// overrides, path traversal, oversized bodies, bad tokens, bad ids), 404 / 409 / 503, the
// jobs' metrics, and the OpenAPI document walked for these routes, every answer validated
// against its schema. No wall-clock time is asserted: waits only bound a hang.
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "services/api/server.hpp"
#include "services/jobs/job_control.hpp"
#include "services/jobs/job_runner.hpp"
#include "services/sim/json_reader.hpp"
#include "tests/jobs/fake_isac.hpp"
#include "tests/support/eventually.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;

// Polls `done` every 10 ms for up to `limit`; true when it held.
template <class Pred>
bool eventually(Pred done, std::chrono::milliseconds limit = 30s) {
  return isac::test_support::eventually(done, limit, std::chrono::milliseconds(10));
}

// The paper scenario's document.
json paper() { return isac::sim::read_json_file(std::string(ISAC_CONFIG_DIR) + "/paper.json"); }

// A twin that only has a scenario (the job routes read nothing else).
class ScenarioOnlyTwin : public isac::api::TwinControl {
 public:
  isac::api::TwinStatus status() const override { return {}; }
  json scenario() const override { return paper(); }
  std::optional<json> pending_scenario() const override { return std::nullopt; }
  std::optional<isac::api::Refusal> put_scenario(const json&) override { return std::nullopt; }
  json state_json() const override { return nullptr; }
  isac::api::TwinMetrics metrics() const override { return {}; }
  std::optional<isac::api::Refusal> submit(const isac::api::Command&) override { return std::nullopt; }
};

// Where `value` breaks `schema` (a JSON Schema subset: $ref, type (one or a list), required,
// properties, additionalProperties false, items, enum, const, minimum, maximum); "" when it fits.
std::string schema_violation(const json& value, const json& schema, const json& doc, const std::string& at = "$") {
  if (schema.contains("$ref")) {
    std::string ref = schema["$ref"];
    json target = doc;
    for (size_t start = 2, slash; start < ref.size(); start = slash + 1) {
      slash = ref.find('/', start);
      if (slash == std::string::npos) slash = ref.size();
      target = target[ref.substr(start, slash - start)];
    }
    return schema_violation(value, target, doc, at);
  }
  if (schema.contains("type")) {
    const json types = schema["type"].is_array() ? schema["type"] : json::array({schema["type"]});
    bool ok = false;
    for (const json& t : types) {
      const std::string name = t;
      ok = ok || (name == "object" && value.is_object()) || (name == "array" && value.is_array()) ||
           (name == "string" && value.is_string()) || (name == "integer" && value.is_number_integer()) ||
           (name == "number" && value.is_number()) || (name == "boolean" && value.is_boolean()) ||
           (name == "null" && value.is_null());
    }
    if (!ok) return at + ": " + value.dump().substr(0, 80) + " is not " + types.dump();
  }
  if (schema.contains("const") && value != schema["const"]) return at + ": expected " + schema["const"].dump();
  if (schema.contains("enum") &&
      std::find(schema["enum"].begin(), schema["enum"].end(), value) == schema["enum"].end()) {
    return at + ": " + value.dump() + " not in " + schema["enum"].dump();
  }
  if (value.is_number() && schema.contains("minimum") && value.get<double>() < schema["minimum"].get<double>()) {
    return at + ": below the minimum";
  }
  if (value.is_number() && schema.contains("maximum") && value.get<double>() > schema["maximum"].get<double>()) {
    return at + ": above the maximum";
  }
  if (value.is_object()) {
    for (const json& key : schema.value("required", json::array())) {
      if (!value.contains(key.get<std::string>())) return at + ": missing " + key.get<std::string>();
    }
    const json properties = schema.value("properties", json::object());
    for (const auto& [key, item] : value.items()) {
      if (properties.contains(key)) {
        const std::string inner = schema_violation(item, properties[key], doc, at + "." + key);
        if (!inner.empty()) return inner;
      } else if (schema.contains("additionalProperties") && schema["additionalProperties"] == false) {
        return at + ": unexpected " + key;
      }
    }
  }
  if (value.is_array() && schema.contains("items")) {
    for (size_t i = 0; i < value.size(); ++i) {
      const std::string inner = schema_violation(value[i], schema["items"], doc, at + "[" + std::to_string(i) + "]");
      if (!inner.empty()) return inner;
    }
  }
  return "";
}

class JobRoutesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static int counter = 0;
    root =
        fs::path(::testing::TempDir()) / ("job_routes_" + std::to_string(::getpid()) + "_" + std::to_string(++counter));
    fs::remove_all(root);
    fs::create_directories(root / "models");
    store = isac::store::Store::open(root / "data");
  }
  void TearDown() override {
    server.reset();
    runner.reset();
    store.reset();
    fs::remove_all(root);
  }

  // Starts a runner with fake `f` (unless `with_jobs` is false) and a server with `token`.
  void start(const isac::jobs::testing::FakeIsac& f = {}, const std::string& token = "", bool with_jobs = true) {
    if (with_jobs) {
      isac::jobs::JobRunnerOptions o;
      o.data_dir = root / "data";
      o.isac_program = isac::jobs::testing::write_fake_isac((root / "isac").string(), f);
      o.scenario = [this] { return twin.scenario(); };
      o.checkpoint_folders = {root / "models"};
      o.poll_interval = 10ms;
      o.max_queued = max_queued;
      runner = std::make_unique<isac::jobs::JobRunner>(*store, o);
      runner->start();
    }
    isac::api::ApiOptions ao;
    ao.token = token;
    ao.body_limit_bytes = 64 * 1024;
    isac::api::ApiParts parts;
    parts.jobs = runner.get();
    server = std::make_unique<isac::api::ApiServer>(twin, history, ao, parts);
    client = std::make_unique<httplib::Client>("127.0.0.1", server->port());
  }

  // The OpenAPI schema of the answer to `method` `route` with `status` (null when not listed).
  static json response_schema(const std::string& method, const std::string& route, int status,
                              const std::string& type) {
    const json& doc = isac::api::openapi_document();
    const json op = doc["paths"].value(route, json::object()).value(method, json::object());
    const json response = op.value("responses", json::object()).value(std::to_string(status), json(nullptr));
    if (response.is_null()) return nullptr;
    return response["content"][type]["schema"];
  }

  // Asserts `r` answers `status`, listed for the route with a schema the body fits; returns the body.
  static json checked(const httplib::Result& r, const std::string& method, const std::string& route, int status) {
    EXPECT_TRUE(r) << method << " " << route;
    if (!r) return nullptr;
    EXPECT_EQ(r->status, status) << method << " " << route << ": " << r->body;
    const std::string type = r->status < 300 ? "application/json" : "application/problem+json";
    EXPECT_EQ(r->get_header_value("Content-Type"), type);
    const json body = json::parse(r->body);
    const json schema = response_schema(method, route, r->status, type);
    EXPECT_FALSE(schema.is_null()) << method << " " << route << " does not list " << r->status;
    if (!schema.is_null()) {
      EXPECT_EQ(schema_violation(body, schema, isac::api::openapi_document()), "") << body.dump();
    }
    return body;
  }

  httplib::Result post(const std::string& path, const std::string& body, const httplib::Headers& headers = {}) {
    return client->Post(path.c_str(), headers, body, "application/json");
  }
  // A 400 of POST `path` with `body`, naming `field`.
  void expect_bad(const std::string& path, const std::string& body, const std::string& field) {
    const json p = checked(post(path, body), "post", path, 400);
    EXPECT_EQ(p.value("field", ""), field) << body << " -> " << p.dump();
  }
  // GET `path` as JSON (null unless 200).
  json get_json(const std::string& path) {
    auto r = client->Get(path.c_str());
    return r && r->status == 200 ? json::parse(r->body) : json(nullptr);
  }

  fs::path root;
  // The runner's queue cap (JobRunnerOptions::max_queued).
  int max_queued = 32;
  ScenarioOnlyTwin twin;
  isac::api::MemoryRunHistory history;
  std::unique_ptr<isac::store::Store> store;
  std::unique_ptr<isac::jobs::JobRunner> runner;
  std::unique_ptr<isac::api::ApiServer> server;
  std::unique_ptr<httplib::Client> client;
};

TEST_F(JobRoutesTest, TrainingJobIsAcceptedWatchedToFinishedAndListed) {
  start();
  const json body = {{"config", {{"train", {{"learning_rate", 0.0005}}}}}, {"epochs", 3}, {"seed", 4}};
  const json job = checked(post("/api/v1/training", body.dump()), "post", "/api/v1/training", 202);
  const int64_t id = job["id"];
  EXPECT_EQ(job["url"], "/api/v1/training/" + std::to_string(id));
  EXPECT_TRUE(job["state"] == "queued" || job["state"] == "running") << job.dump();
  json now;
  ASSERT_TRUE(eventually([&] {
    now = get_json(job["url"]);
    return now.is_object() && now["state"] == "finished";
  })) << now.dump();
  checked(client->Get(job["url"].get<std::string>().c_str()), "get", "/api/v1/training/{id}", 200);
  EXPECT_EQ(now["epoch"], 3);
  EXPECT_EQ(now["epochs"], 3);
  EXPECT_EQ(now["seed"], 4);
  EXPECT_EQ(now["config"], body["config"]);
  EXPECT_EQ(now["curve"].size(), 3u);
  EXPECT_EQ(now["curve"][2]["coverage"], 0.3);
  EXPECT_TRUE(now["checkpoint"].is_string());
  EXPECT_TRUE(now["eta_s"].is_null());
  const json list = checked(client->Get("/api/v1/training"), "get", "/api/v1/training", 200);
  ASSERT_EQ(list["jobs"].size(), 1u);
  EXPECT_EQ(list["jobs"][0]["id"], id);
  EXPECT_FALSE(list["jobs"][0].contains("curve"));
  // Ended: a cancel is a 409.
  checked(client->Delete(job["url"].get<std::string>().c_str()), "delete", "/api/v1/training/{id}", 409);
  // The metrics count it.
  auto text = client->Get("/metrics");
  ASSERT_TRUE(text);
  EXPECT_NE(text->body.find("isac_training_jobs{state=\"finished\"} 1\n"), std::string::npos) << text->body;
  EXPECT_NE(text->body.find("isac_training_jobs{state=\"running\"} 0\n"), std::string::npos);
  EXPECT_NE(text->body.find("isac_training_epoch 0\n"), std::string::npos);
  EXPECT_NE(text->body.find("isac_training_coverage_ratio 0\n"), std::string::npos);
  const json metrics = get_json("/api/v1/metrics");
  EXPECT_EQ(metrics["training"]["jobs"]["finished"], 1);
  // No job runs: 0, as docs/api.md and the Prometheus text say.
  EXPECT_EQ(metrics["training"]["running_epoch"], 0);
  EXPECT_EQ(metrics["training"]["running_coverage"], 0.0);
}

TEST_F(JobRoutesTest, RunningJobShowsEpochEtaAndMetricsAndIsCancelledByDelete) {
  isac::jobs::testing::FakeIsac f;
  f.stall_after = 2;
  f.epoch_s = 1.5;
  start(f);
  const json job = checked(post("/api/v1/training", R"({"epochs": 5})"), "post", "/api/v1/training", 202);
  const std::string url = job["url"];
  json now;
  ASSERT_TRUE(eventually([&] {
    now = get_json(url);
    return now.is_object() && now["epoch"] == 2 && now["checkpoint"].is_string();
  })) << now.dump();
  EXPECT_EQ(now["state"], "running");
  EXPECT_EQ(now["eta_s"], 1.5 * 3);
  ASSERT_TRUE(eventually([&] {
    auto r = client->Get("/metrics");
    return r && r->body.find("isac_training_epoch 2\n") != std::string::npos;
  }));
  auto text = client->Get("/metrics");
  EXPECT_NE(text->body.find("isac_training_coverage_ratio 0.2\n"), std::string::npos) << text->body;
  EXPECT_NE(text->body.find("isac_training_jobs{state=\"running\"} 1\n"), std::string::npos);
  const json cancelled = checked(client->Delete(url.c_str()), "delete", "/api/v1/training/{id}", 200);
  EXPECT_EQ(cancelled["state"], "cancelled");
  EXPECT_EQ(get_json(url)["state"], "cancelled");
  checked(client->Delete(url.c_str()), "delete", "/api/v1/training/{id}", 409);
}

TEST_F(JobRoutesTest, TrainingBadInputIs400NamingTheField) {
  start();
  const std::string path = "/api/v1/training";
  expect_bad(path, "{", "");
  expect_bad(path, "", "");
  expect_bad(path, "[1, 2]", "");
  expect_bad(path, "{}", "epochs");
  expect_bad(path, R"({"epochs": "3"})", "epochs");
  expect_bad(path, R"({"epochs": 1.5})", "epochs");
  expect_bad(path, R"({"epochs": 0})", "epochs");
  expect_bad(path, R"({"epochs": -1})", "epochs");
  expect_bad(path, R"({"epochs": 1000001})", "epochs");
  expect_bad(path, R"({"epochs": 1e300})", "epochs");
  expect_bad(path, R"({"epochs": 123456789012345678901234567890})", "epochs");
  expect_bad(path, R"({"epochs": 2, "seed": 9223372036854775808})", "seed");
  expect_bad(path, R"({"epochs": 2, "seed": -5})", "seed");
  expect_bad(path, R"({"epochs": 2, "seed": null})", "seed");
  expect_bad(path, R"({"epochs": 2, "speed": 1})", "speed");
  expect_bad(path, R"({"epochs": 2, "config": [1]})", "config");
  expect_bad(path, R"({"epochs": 2, "config": "paper.json"})", "config");
  expect_bad(path, R"({"epochs": 2, "config": {"nope": 1}})", "config.nope");
  expect_bad(path, R"({"epochs": 2, "config": {"train": {"learning_rate": -1}}})", "config.train.learning_rate");
  expect_bad(path, R"({"epochs": 2, "config": {"episode": {"max_steps": "ten"}}})", "config.episode.max_steps");
  const json p = checked(post(path, R"({"epochs": 0})"), "post", path, 400);
  EXPECT_EQ(p["allowed"], "an integer in [1, 1000000]");
  // Oversized: 413 before any parsing.
  const std::string huge = R"({"epochs": 2, "config": {"label": ")" + std::string(100 * 1024, 'x') + "\"}}";
  checked(post(path, huge), "post", path, 413);
  EXPECT_TRUE(store->list_jobs().empty()) << "no refused request stored a job";
  // Bad ids and unknown jobs.
  checked(client->Get("/api/v1/training/abc"), "get", "/api/v1/training/{id}", 400);
  checked(client->Get("/api/v1/training/0"), "get", "/api/v1/training/{id}", 400);
  checked(client->Get("/api/v1/training/99999999999999999999999"), "get", "/api/v1/training/{id}", 400);
  checked(client->Get("/api/v1/training/42"), "get", "/api/v1/training/{id}", 404);
  checked(client->Delete("/api/v1/training/42"), "delete", "/api/v1/training/{id}", 404);
  checked(client->Get("/api/v1/evaluations/42"), "get", "/api/v1/evaluations/{id}", 404);
  // Wrong method: 405 with Allow.
  auto r = client->Put(path.c_str(), "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET, HEAD, POST");
  r = client->Get("/api/v1/evaluations");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
}

TEST_F(JobRoutesTest, EvaluationRunsAndBadPoliciesAre400) {
  start();
  const std::string path = "/api/v1/evaluations";
  const json accepted = checked(post(path, R"({"policy": "lawnmower", "episodes": 2, "seed": 3})"), "post", path, 202);
  const std::string url = accepted["url"];
  json now;
  ASSERT_TRUE(eventually([&] {
    now = get_json(url);
    return now.is_object() && now["state"] == "finished";
  })) << now.dump();
  const json got = checked(client->Get(url.c_str()), "get", "/api/v1/evaluations/{id}", 200);
  EXPECT_EQ(got["result"]["policy"], "lawnmower");
  EXPECT_EQ(got["result"]["episodes"], 2);
  EXPECT_EQ(got["comm"], "channel");
  expect_bad(path, "{", "");
  expect_bad(path, "", "");
  expect_bad(path, "{}", "policy");
  expect_bad(path, R"({"policy": 3})", "policy");
  expect_bad(path, R"({"policy": ""})", "policy");
  expect_bad(path, R"({"policy": "../x.pt"})", "policy");
  expect_bad(path, R"({"policy": "models/../../etc/passwd"})", "policy");
  expect_bad(path, R"({"policy": "/etc/passwd"})", "policy");
  std::ofstream(root / "models" / "a.pt") << "weights";
  expect_bad(path, json{{"policy", (root / "models" / "a.pt").string() + std::string(1, '\0') + "x"}}.dump(), "policy");
  expect_bad(path, R"({"policy": "greedy", "episodes": 0})", "episodes");
  expect_bad(path, R"({"policy": "greedy", "episodes": 1e9})", "episodes");
  expect_bad(path, R"({"policy": "greedy", "episodes": 18446744073709551616})", "episodes");
  expect_bad(path, R"({"policy": "greedy", "seed": "7"})", "seed");
  expect_bad(path, R"({"policy": "greedy", "comm": "radio"})", "comm");
  expect_bad(path, R"({"policy": "greedy", "comm": "none"})", "comm");
  expect_bad(path, R"({"policy": "greedy", "power": 1})", "power");
  expect_bad(path, R"({"policy": "greedy", "power": "max"})", "power");
  expect_bad(path, R"({"policy": "greedy", "json": true})", "json");
  checked(post(path, R"({"policy": ")" + std::string(100 * 1024, 'x') + "\"}"), "post", path, 413);
  EXPECT_EQ(store->list_evaluations().size(), 1u) << "no refused request stored an evaluation";
}

TEST_F(JobRoutesTest, MutatingJobRoutesNeedTheToken) {
  start({}, "s3cret");
  checked(post("/api/v1/training", R"({"epochs": 1})"), "post", "/api/v1/training", 401);
  checked(post("/api/v1/training", R"({"epochs": 1})", {{"Authorization", "Bearer wrong"}}), "post", "/api/v1/training",
          401);
  checked(post("/api/v1/evaluations", R"({"policy": "greedy"})"), "post", "/api/v1/evaluations", 401);
  checked(client->Delete("/api/v1/training/1"), "delete", "/api/v1/training/{id}", 401);
  EXPECT_TRUE(store->list_jobs().empty());
  const json job = checked(post("/api/v1/training", R"({"epochs": 1})", {{"Authorization", "Bearer s3cret"}}), "post",
                           "/api/v1/training", 202);
  checked(client->Get(job["url"].get<std::string>().c_str()), "get", "/api/v1/training/{id}", 200);
}

TEST_F(JobRoutesTest, WithoutAJobRunnerEveryJobRouteIs503) {
  start({}, "", /*with_jobs=*/false);
  checked(client->Get("/api/v1/training"), "get", "/api/v1/training", 503);
  checked(post("/api/v1/training", R"({"epochs": 1})"), "post", "/api/v1/training", 503);
  checked(client->Get("/api/v1/training/1"), "get", "/api/v1/training/{id}", 503);
  checked(client->Delete("/api/v1/training/1"), "delete", "/api/v1/training/{id}", 503);
  checked(post("/api/v1/evaluations", R"({"policy": "greedy"})"), "post", "/api/v1/evaluations", 503);
  checked(client->Get("/api/v1/evaluations/1"), "get", "/api/v1/evaluations/{id}", 503);
  auto text = client->Get("/metrics");
  ASSERT_TRUE(text);
  EXPECT_EQ(text->body.find("isac_training_jobs"), std::string::npos);
}

// Every job route the document lists answers a status it lists, with a body that fits its schema.
TEST_F(JobRoutesTest, OpenApiJobRoutesAnswerWhatTheyList) {
  start();
  const json& doc = isac::api::openapi_document();
  const json job = checked(post("/api/v1/training", R"({"epochs": 1})"), "post", "/api/v1/training", 202);
  const json evaluation =
      checked(post("/api/v1/evaluations", R"({"policy": "random"})"), "post", "/api/v1/evaluations", 202);
  int walked = 0;
  for (const auto& [route, item] : doc["paths"].items()) {
    if (route.rfind("/api/v1/training", 0) != 0 && route.rfind("/api/v1/evaluations", 0) != 0) continue;
    for (const auto& [method, op] : item.items()) {
      std::string path = route;
      const int64_t id =
          route.find("evaluations") != std::string::npos ? evaluation["id"].get<int64_t>() : job["id"].get<int64_t>();
      if (path.find("{id}") != std::string::npos) path.replace(path.find("{id}"), 4, std::to_string(id));
      httplib::Result r = method == "get" ? client->Get(path.c_str())
                          : method == "post"
                              ? post(path, route == "/api/v1/training" ? R"({"epochs": 1})" : R"({"policy": "greedy"})")
                              : client->Delete(path.c_str());
      ASSERT_TRUE(r) << method << " " << path;
      // A DELETE of a job that finished meanwhile is 409; both are listed.
      const int status = r->status;
      EXPECT_TRUE(status < 300 || (method == "delete" && status == 409)) << method << " " << path << ": " << r->body;
      checked(r, method, route, status);
      ++walked;
    }
  }
  EXPECT_EQ(walked, 6);
}

}  // namespace

namespace {

// `depth` nested arrays around 1: "[[[1]]]".
std::string nested_arrays(size_t depth) { return std::string(depth, '[') + "1" + std::string(depth, ']'); }

TEST_F(JobRoutesTest, QueueIsCappedWith429AndTakesJobsAgainOnceOneLeaves) {
  isac::jobs::testing::FakeIsac f;
  f.stall_after = 1;
  max_queued = 2;
  start(f);
  const json first = checked(post("/api/v1/training", R"({"epochs": 3})"), "post", "/api/v1/training", 202);
  ASSERT_TRUE(eventually([&] { return get_json(first["url"])["state"] == "running"; }));
  const json second = checked(post("/api/v1/training", R"({"epochs": 3})"), "post", "/api/v1/training", 202);
  checked(post("/api/v1/training", R"({"epochs": 3})"), "post", "/api/v1/training", 202);
  // Two queued: the limit.
  auto r = post("/api/v1/training", R"({"epochs": 3})");
  const json p = checked(r, "post", "/api/v1/training", 429);
  EXPECT_NE(p["detail"].get<std::string>().find("2 training jobs are queued"), std::string::npos) << p;
  EXPECT_FALSE(r->get_header_value("Retry-After").empty());
  EXPECT_EQ(store->list_jobs().size(), 3u);
  // A cancelled queued job frees its place.
  checked(client->Delete(second["url"].get<std::string>().c_str()), "delete", "/api/v1/training/{id}", 200);
  checked(post("/api/v1/training", R"({"epochs": 3})"), "post", "/api/v1/training", 202);
}

TEST_F(JobRoutesTest, EvaluationQueueIsCappedToo) {
  // A runner whose worker never starts: what is created stays queued.
  isac::jobs::JobRunnerOptions o;
  o.data_dir = root / "data";
  o.scenario = [this] { return twin.scenario(); };
  o.max_queued = 2;
  runner = std::make_unique<isac::jobs::JobRunner>(*store, o);
  isac::api::ApiParts parts;
  parts.jobs = runner.get();
  server = std::make_unique<isac::api::ApiServer>(twin, history, isac::api::ApiOptions{}, parts);
  client = std::make_unique<httplib::Client>("127.0.0.1", server->port());
  const std::string path = "/api/v1/evaluations";
  checked(post(path, R"({"policy": "greedy"})"), "post", path, 202);
  checked(post(path, R"({"policy": "random"})"), "post", path, 202);
  const json p = checked(post(path, R"({"policy": "greedy"})"), "post", path, 429);
  EXPECT_NE(p["detail"].get<std::string>().find("2 evaluations are queued"), std::string::npos) << p;
  EXPECT_EQ(store->list_evaluations().size(), 2u);
  checked(post("/api/v1/training", R"({"epochs": 1})"), "post", "/api/v1/training", 202);
}

TEST_F(JobRoutesTest, EvaluationsTakeCheckpointIdsAndRefuseLinksOutOfTheFolders) {
  start();
  const std::string path = "/api/v1/evaluations";
  fs::create_directories(root / "data" / "jobs" / "7" / "run");
  std::ofstream(root / "data" / "jobs" / "7" / "run" / "checkpoint.pt") << "weights";
  std::ofstream(root / "models" / "a.pt") << "weights";
  json e = checked(post(path, R"({"policy": "jobs/7", "episodes": 1})"), "post", path, 202);
  EXPECT_EQ(fs::path(e["policy"].get<std::string>()),
            fs::canonical(root / "data" / "jobs" / "7" / "run" / "checkpoint.pt"));
  e = checked(post(path, R"({"policy": "models/a.pt", "episodes": 1})"), "post", path, 202);
  EXPECT_EQ(fs::path(e["policy"].get<std::string>()), fs::canonical(root / "models" / "a.pt"));
  expect_bad(path, R"({"policy": "jobs/8"})", "policy");
  // A link in the models folder to a file outside every allowed folder.
  fs::create_symlink("/etc/passwd", root / "models" / "out.pt");
  const json p = checked(post(path, R"({"policy": "models/out.pt"})"), "post", path, 400);
  EXPECT_EQ(p["field"], "policy");
  EXPECT_NE(p["detail"].get<std::string>().find("lies outside the allowed folders"), std::string::npos) << p;
  EXPECT_EQ(p["detail"].get<std::string>().find("(outside them)"), std::string::npos) << p;
}

TEST_F(JobRoutesTest, DeeplyNestedTrainingConfigIs400NamingTheLimit) {
  start();
  // 30,000 levels (the body limit here is 64 KiB; tests/api/api_server_test.cpp sends 100,000).
  for (const std::string& inner : {nested_arrays(30000), std::string(30000, '[')}) {
    const json p = checked(post("/api/v1/training", R"({"epochs": 1, "config": {"a": )" + inner + "}}"), "post",
                           "/api/v1/training", 400);
    EXPECT_NE(p["detail"].get<std::string>().find("limit of 64 levels"), std::string::npos) << p;
  }
  EXPECT_TRUE(store->list_jobs().empty());
}

}  // namespace
