// A full disk does not stop the twin (issue 24): a real isac-twin --http with its --data on a
// small tmpfs this test mounts (root only; skipped otherwise) and a scripted agent. Once a filler
// file takes the rest of the disk, the twin keeps stepping and serving; /readyz and the metrics
// say "store: disk full" with a counter of failed writes; a scenario PUT and a training job
// answer 507; control commands still work. Once space returns the waiting episodes are written:
// paused, the store holds every episode the twin finished, and every episode listed before the
// disk filled. No wall-clock time is asserted: waits only bound a hang.
#include <httplib.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <sys/mount.h>

#include "tests/api/twin_http_util.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using isac::twin::testing::eventually;
using isac::twin::testing::get_json;
using nlohmann::json;

// A tmpfs of `size` mounted at a fresh folder for the test's life (empty path when it cannot be).
class SmallDisk {
 public:
  explicit SmallDisk(const std::string& size) : dir_(isac::twin::testing::temp_path("small-disk")) {
    fs::create_directories(dir_);
    if (::geteuid() != 0 || ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, ("size=" + size).c_str()) != 0) {
      fs::remove_all(dir_);
      dir_.clear();
    }
  }
  ~SmallDisk() {
    if (dir_.empty()) return;
    ::umount2(dir_.c_str(), MNT_DETACH);
    fs::remove_all(dir_);
  }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
};

// Fills the disk of `path` with one file until a write fails.
void fill(const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  const std::string block(64 * 1024, 'x');
  while (out.write(block.data(), static_cast<std::streamsize>(block.size())) && out.flush()) {
  }
}

TEST(TwinDiskFullTest, TheTwinStepsAndServesOnAFullDiskAndWritesTheEpisodesOnceSpaceReturns) {
  SmallDisk disk("4m");
  if (disk.dir().empty()) GTEST_SKIP() << "cannot mount a tmpfs here (needs root)";
  const std::string domain = std::to_string(isac::twin::testing::random_domain());
  const std::string config = isac::twin::testing::write_config({{"episode", {{"max_steps", 5}}}});
  auto agent = isac::twin::testing::start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  auto twin =
      isac::twin::testing::start_twin({"--config", config, "--domain", domain, "--http", "127.0.0.1:0", "--deadline-ms",
                                       "10000", "--join-timeout-ms", "60000", "--data", disk.dir() + "/data"});
  const int port = isac::twin::testing::wait_for_http_port(*twin);
  ASSERT_GT(port, 0) << twin->err();
  httplib::Client client("127.0.0.1", port);
  ASSERT_TRUE(eventually([&] { return get_json(client, "/api/v1/episodes").value("total", 0) >= 3; }, 120s));
  const json before = get_json(client, "/api/v1/episodes?limit=10000")["episodes"];

  fill(disk.dir() + "/filler");
  json m;
  ASSERT_TRUE(eventually(
      [&] {
        m = get_json(client, "/api/v1/metrics");
        return m.is_object() && m["store"]["status"] == "disk full";
      },
      120s))
      << m.dump().substr(0, 2000) << "\n"
      << twin->err().substr(0, 2000);
  EXPECT_GT(m["store"]["failed_writes"].get<int64_t>(), 0);
  // Still stepping and serving.
  const int64_t steps = m["steps"];
  EXPECT_TRUE(eventually([&] { return get_json(client, "/api/v1/metrics").value("steps", int64_t{0}) > steps; }, 60s));
  auto ready = client.Get("/readyz");
  ASSERT_TRUE(ready);
  EXPECT_EQ(ready->status, 503);
  EXPECT_NE(ready->body.find("store: disk full"), std::string::npos) << ready->body;
  auto text = client.Get("/metrics");
  ASSERT_TRUE(text);
  EXPECT_NE(text->body.find("isac_store_disk_full 1\n"), std::string::npos);
  const json scenario = get_json(client, "/api/v1/scenario")["config"];
  auto put = client.Put("/api/v1/scenario", scenario.dump(), "application/json");
  ASSERT_TRUE(put);
  EXPECT_EQ(put->status, 507) << put->body;
  auto job = client.Post("/api/v1/training", R"({"epochs": 1})", "application/json");
  ASSERT_TRUE(job);
  EXPECT_EQ(job->status, 507) << job->body;
  auto live = client.Get("/livez");
  ASSERT_TRUE(live) << twin->err();
  EXPECT_EQ(live->status, 200);

  // Space returns: the waiting writes go in.
  fs::remove(disk.dir() + "/filler");
  auto pause = client.Post("/api/v1/control", R"({"command": "pause"})", "application/json");
  ASSERT_TRUE(pause);
  EXPECT_EQ(pause->status, 202);
  // The mode first, then the metrics: once paused no episode ends, so the metrics read after
  // it stay true (read before it, an episode could end in between). Then every finished
  // episode must reach the store; one that never does fails the wait.
  json after;
  ASSERT_TRUE(eventually(
      [&] {
        if (get_json(client, "/api/v1/status")["mode"] != "paused") return false;
        m = get_json(client, "/api/v1/metrics");
        if (!m.is_object() || m["store"]["status"] != "ok") return false;
        after = get_json(client, "/api/v1/episodes?limit=10000");
        return after.is_object() && after["total"] == m["episodes"];
      },
      60s))
      << m.dump().substr(0, 2000) << "\n"
      << after.dump().substr(0, 500);
  EXPECT_EQ(after["total"].get<int64_t>(), m["episodes"].get<int64_t>()) << "every finished episode is stored";
  EXPECT_EQ(m["store"]["dropped_writes"], 0);
  for (const json& e : before) {
    bool found = false;
    for (const json& got : after["episodes"])
      found = found || (got["run_id"] == e["run_id"] && got["episode"] == e["episode"]);
    EXPECT_TRUE(found) << e.dump();
  }
  auto stop = client.Post("/api/v1/control", R"({"command": "stop"})", "application/json");
  ASSERT_TRUE(stop);
  EXPECT_EQ(twin->wait(60s), 0) << twin->err();
}

}  // namespace
