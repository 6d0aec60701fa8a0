// The API server's page serving and scenario list: the dashboard bundle at / (index.html,
// assets with their content types, HEAD; nothing outside the folder, no hidden files; a
// missing bundle is a 404 problem saying how to build it) while the API routes keep their own
// 404 and 405 problems; GET /api/v1/scenarios lists a config folder's files, validated, with
// the error of a file that does not validate.
#include <httplib.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "services/api/scenario_catalog.hpp"
#include "services/api/server.hpp"
#include "services/api/static_files.hpp"
#include "services/sim/json_reader.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A twin that is never asked anything here but its status.
class IdleTwin : public isac::api::TwinControl {
 public:
  isac::api::TwinStatus status() const override { return {}; }
  json scenario() const override { return json::object(); }
  std::optional<json> pending_scenario() const override { return std::nullopt; }
  std::optional<isac::api::Refusal> put_scenario(const json&) override { return std::nullopt; }
  json state_json() const override { return nullptr; }
  isac::api::TwinMetrics metrics() const override { return {}; }
  std::optional<isac::api::Refusal> submit(const isac::api::Command&) override { return std::nullopt; }
};

// A fresh folder under the system's temp folder, removed at the end.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("isac-web-test-" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  // Writes `text` to `relative` (folders made).
  void write(const std::string& relative, const std::string& text) const {
    fs::create_directories((path_ / relative).parent_path());
    std::ofstream(path_ / relative) << text;
  }

 private:
  fs::path path_;
};

class StaticServingTest : public ::testing::Test {
 protected:
  void start(const std::string& web_dir, const std::string& scenarios_dir = "") {
    isac::api::ApiOptions o;
    o.web_dir = web_dir;
    o.scenarios_dir = scenarios_dir;
    server = std::make_unique<isac::api::ApiServer>(twin, history, o);
    client = std::make_unique<httplib::Client>("127.0.0.1", server->port());
  }
  // Asserts a problem+json answer with `status`; returns its detail.
  static std::string problem_detail(const httplib::Result& r, int status) {
    EXPECT_TRUE(r);
    if (!r) return "";
    EXPECT_EQ(r->status, status) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
    return json::parse(r->body).value("detail", "");
  }

  IdleTwin twin;
  isac::api::MemoryRunHistory history;
  TempDir web;
  std::unique_ptr<isac::api::ApiServer> server;
  std::unique_ptr<httplib::Client> client;
};

TEST_F(StaticServingTest, ServesIndexAndAssetsWithTheirTypes) {
  web.write("index.html", "<!doctype html><title>t</title>");
  web.write("assets/app.js", "console.log(1);");
  web.write("assets/app.css", "body{}");
  start(web.path().string());
  auto r = client->Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "<!doctype html><title>t</title>");
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
  r = client->Get("/index.html");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = client->Get("/assets/app.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "console.log(1);");
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/javascript; charset=utf-8");
  r = client->Get("/assets/app.css");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/css; charset=utf-8");
  r = client->Head("/assets/app.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_TRUE(r->body.empty());
}

TEST_F(StaticServingTest, NothingOutsideTheFolderNorHidden) {
  web.write("index.html", "index");
  web.write(".secret", "hidden");
  web.write("assets/.env", "hidden");
  TempDir outside;
  outside.write("private.txt", "private");
  fs::create_symlink(outside.path() / "private.txt", web.path() / "link.txt");
  fs::create_directory_symlink(outside.path(), web.path() / "out");
  start(web.path().string());
  for (const char* path :
       {"/.secret", "/assets/.env", "/link.txt", "/out/private.txt", "/../private.txt", "/assets/../../private.txt",
        "/%2e%2e/private.txt", "/assets/", "/nope.js", "/assets//app.js"}) {
    const std::string detail = problem_detail(client->Get(path), 404);
    EXPECT_NE(detail.find("no file"), std::string::npos) << path << ": " << detail;
  }
}

TEST_F(StaticServingTest, MissingBundleSaysHowToBuildIt) {
  start((web.path() / "dist").string());
  const std::string detail = problem_detail(client->Get("/"), 404);
  EXPECT_NE(detail.find("dashboard bundle is missing"), std::string::npos) << detail;
  EXPECT_NE(detail.find("scripts/build"), std::string::npos) << detail;
  EXPECT_NE(detail.find((web.path() / "dist").string()), std::string::npos) << detail;
}

TEST_F(StaticServingTest, ApiRoutesKeepTheirProblems) {
  web.write("index.html", "index");
  start(web.path().string());
  EXPECT_NE(problem_detail(client->Get("/api/v1/nope"), 404).find("no route /api/v1/nope"), std::string::npos);
  EXPECT_NE(problem_detail(client->Get("/api"), 404).find("no route /api"), std::string::npos);
  auto r = client->Put("/api/v1/status", "{}", "application/json");
  problem_detail(r, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET, HEAD");
  // Only GET and HEAD read files: other methods on a page path are the API's 404.
  EXPECT_NE(problem_detail(client->Post("/", "{}", "application/json"), 404).find("no route /"), std::string::npos);
  r = client->Get("/livez");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST_F(StaticServingTest, WithoutAWebFolderPagesAreApi404s) {
  start("");
  EXPECT_NE(problem_detail(client->Get("/"), 404).find("no route /"), std::string::npos);
}

TEST(StaticContentType, ByExtension) {
  EXPECT_EQ(isac::api::static_content_type("a/index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(isac::api::static_content_type("x.svg"), "image/svg+xml");
  EXPECT_EQ(isac::api::static_content_type("x.png"), "image/png");
  EXPECT_EQ(isac::api::static_content_type("x.bin"), "application/octet-stream");
  EXPECT_FALSE(isac::api::is_static_path("/api/v1/status"));
  EXPECT_FALSE(isac::api::is_static_path("/metrics"));
  EXPECT_TRUE(isac::api::is_static_path("/assets/app.js"));
}

TEST_F(StaticServingTest, ScenariosListsTheConfigFolderValidated) {
  TempDir configs;
  json paper = isac::sim::read_json_file(std::string(ISAC_CONFIG_DIR) + "/paper.json");
  configs.write("paper.json", paper.dump());
  json bad = paper;
  bad["uav"]["count"] = 0;
  configs.write("bad.json", bad.dump());
  configs.write("notes.txt", "not a scenario");
  configs.write("qos/isac.json", "{}");
  start("", configs.path().string());
  auto r = client->Get("/api/v1/scenarios");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json list = json::parse(r->body);
  EXPECT_EQ(list["dir"], configs.path().string());
  ASSERT_EQ(list["scenarios"].size(), 2u) << r->body;
  const json& first = list["scenarios"][0];
  EXPECT_EQ(first["name"], "bad");
  EXPECT_EQ(first["file"], "bad.json");
  EXPECT_TRUE(first["config"].is_null());
  const std::string error = first["error"].get<std::string>();
  EXPECT_NE(error.find("uav.count"), std::string::npos) << error;
  EXPECT_NE(error.find((configs.path() / "bad.json").string()), std::string::npos) << error;
  const json& second = list["scenarios"][1];
  EXPECT_EQ(second["name"], "paper");
  EXPECT_EQ(second["config"], paper);
  EXPECT_TRUE(second["error"].is_null());
  // Query parameters are refused as on every route.
  r = client->Get("/api/v1/scenarios?x=1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
}

TEST(ScenarioCatalog, DefaultFolderHasTheShippedScenarios) {
  const json list = isac::api::scenario_catalog(ISAC_CONFIG_DIR);
  std::vector<std::string> names;
  for (const json& s : list["scenarios"]) {
    names.push_back(s["name"]);
    EXPECT_TRUE(s["error"].is_null()) << s["error"];
  }
  EXPECT_EQ(names, (std::vector<std::string>{"clusters", "corridors", "mappo", "mappo_structured", "moving",
                                             "moving_imitation", "paper", "paper_imitation", "paper_tuned"}));
  // A folder that does not exist lists nothing.
  EXPECT_TRUE(isac::api::scenario_catalog("/nonexistent-isac-folder")["scenarios"].empty());
}

}  // namespace
