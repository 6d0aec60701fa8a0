// Concurrency and durability: threads writing episodes through two connections while others
// read pages and lists; and a writer process SIGKILLed in the middle of a burst of writes,
// after which a reopen finds every record the writer had been told was stored, in a database
// that passes PRAGMA integrity_check.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <iostream>
#include <set>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>

#include "services/store/store.hpp"
#include "tests/store/store_test_dir.hpp"

namespace isac::store {
namespace {

using nlohmann::json;
using test::TestDir;

// Episode `index` of `run_id` with results derived from the index.
Episode numbered_episode(uint64_t run_id, int64_t index) {
  Episode e;
  e.run_id = run_id;
  e.episode = index;
  e.seed = static_cast<uint64_t>(index) * 7919;
  e.result.coverage = static_cast<double>(index % 100) / 100;
  e.result.steps = static_cast<int>(index);
  e.missed_actions = index % 3;
  return e;
}

TEST(StoreConcurrency, ThreadsWriteEpisodesWhileOthersReadThroughTwoConnections) {
  TestDir dir;
  auto first = Store::open(dir.path());
  auto second = Store::open(dir.path());
  constexpr int kWriters = 4, kPerWriter = 40;
  const uint64_t base = (uint64_t{1} << 63) + 100;
  for (int w = 0; w < kWriters; ++w) first->begin_run(base + static_cast<uint64_t>(w), 0, "w", json::object());

  std::atomic<int> writers_left{kWriters};
  std::atomic<int> read_failures{0};
  std::atomic<long> reads{0};
  std::vector<std::thread> threads;
  for (int w = 0; w < kWriters; ++w) {
    threads.emplace_back([&, w] {
      Store& store = w % 2 == 0 ? *first : *second;
      for (int i = 0; i < kPerWriter; ++i) store.add_episode(numbered_episode(base + static_cast<uint64_t>(w), i));
      --writers_left;
    });
  }
  for (int r = 0; r < 2; ++r) {
    threads.emplace_back([&, r] {
      Store& store = r == 0 ? *first : *second;
      int64_t last_total = 0;
      // Reads go on until every writer is done, then once more.
      bool last_round = false;
      while (!last_round) {
        last_round = writers_left == 0;
        EpisodePage page = store.list_episodes({std::nullopt, 10, 0});
        // The total never goes down, and a page is full whenever the total allows.
        if (page.total < last_total ||
            static_cast<int64_t>(page.episodes.size()) != std::min<int64_t>(10, page.total)) {
          ++read_failures;
        }
        last_total = page.total;
        if (store.list_runs().size() != static_cast<size_t>(kWriters)) ++read_failures;
        ++reads;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(read_failures, 0);
  EXPECT_GT(reads, 0);
  EpisodePage all = first->list_episodes({});
  EXPECT_EQ(all.total, kWriters * kPerWriter);
  for (const store::Run& run : second->list_runs()) EXPECT_EQ(run.episodes, kPerWriter);
  std::set<std::pair<uint64_t, int64_t>> keys;
  for (const Episode& e : all.episodes) keys.insert({e.run_id, e.episode});
  EXPECT_EQ(keys.size(), static_cast<size_t>(kWriters * kPerWriter));
}

// PRAGMA integrity_check of `file` ("ok" for a sound database).
std::string integrity_check(const std::filesystem::path& file) {
  sqlite3* db = nullptr;
  sqlite3_open(file.c_str(), &db);
  sqlite3_stmt* s = nullptr;
  std::string result = "(no answer)";
  if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &s, nullptr) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW) {
    result = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return result;
}

// The writer child: opens the store, begins run `run_id`, then adds episodes 0, 1, 2 ... and
// after each add_episode returns writes its index to `ack_fd`. Never returns.
[[noreturn]] void crash_writer(const std::filesystem::path& dir, uint64_t run_id, int ack_fd) {
  try {
    auto store = Store::open(dir);
    store->begin_run(run_id, 1, "crash", json::object());
    if (::write(ack_fd, "run\n", 4) != 4) ::_exit(3);
    for (int64_t i = 0; i < 1000000; ++i) {
      store->add_episode(numbered_episode(run_id, i));
      // Every other record also writes a scenario change, so the kill may land in either.
      if (i % 2 == 0) store->record_scenario_change(json{{"episode", i}}, "crash-test");
      std::string line = std::to_string(i) + "\n";
      if (::write(ack_fd, line.data(), line.size()) != static_cast<ssize_t>(line.size())) ::_exit(3);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "crash writer: %s\n", e.what());
    ::_exit(2);
  }
  ::_exit(0);
}

TEST(StoreDurability, EveryAcknowledgedRecordSurvivesASigkilledWriter) {
  TestDir dir;
  // Kills after this many acknowledged episodes, one round each, into one store.
  const std::vector<int64_t> kill_after = {50, 150, 300};
  int64_t acknowledged_total = 0, found_total = 0;
  for (size_t round = 0; round < kill_after.size(); ++round) {
    const uint64_t run_id = std::numeric_limits<uint64_t>::max() - round;
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      crash_writer(dir.path(), run_id, fds[1]);
    }
    ::close(fds[1]);
    // Reads acknowledgements; kills the writer once enough arrived (the writer keeps writing
    // meanwhile, so the kill lands in the middle of the burst), then drains the pipe.
    FILE* acks = ::fdopen(fds[0], "r");
    ASSERT_NE(acks, nullptr);
    char line[64];
    bool run_begun = false, killed = false;
    int64_t acknowledged = 0, last = -1;
    while (std::fgets(line, sizeof line, acks)) {
      if (std::string(line) == "run\n") {
        run_begun = true;
        continue;
      }
      last = std::stoll(line);
      ++acknowledged;
      if (!killed && acknowledged >= kill_after[round]) {
        ::kill(pid, SIGKILL);
        killed = true;
      }
    }
    std::fclose(acks);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the writer ended by itself: " << status;
    ASSERT_TRUE(run_begun);
    ASSERT_EQ(last + 1, acknowledged);

    auto store = Store::open(dir.path());
    EpisodePage page = store->list_episodes({run_id, 0, 0});
    // Every acknowledged episode is there, in order and whole; at most the one whose
    // acknowledgement the kill cut off is there besides.
    ASSERT_GE(page.total, acknowledged);
    EXPECT_LE(page.total, acknowledged + 1);
    for (int64_t i = 0; i < acknowledged; ++i) {
      ASSERT_EQ(json(page.episodes[static_cast<size_t>(i)]).dump(),
                json([&] {
                  Episode e = numbered_episode(run_id, i);
                  e.finished_at = page.episodes[static_cast<size_t>(i)].finished_at;
                  return e;
                }())
                    .dump());
    }
    // The scenario change written after each even episode is there for each acknowledged one.
    std::set<int64_t> changed;
    for (const ScenarioChange& c : store->list_changes()) {
      if (c.source == "crash-test") changed.insert(c.config.at("episode").get<int64_t>());
    }
    for (int64_t i = 0; i < acknowledged; i += 2) ASSERT_TRUE(changed.count(i)) << "change of episode " << i;
    store.reset();
    EXPECT_EQ(integrity_check(dir.path() / "isac.sqlite"), "ok");
    std::cout << "crash round " << round << ": acknowledged " << acknowledged << ", found " << page.total << "\n";
    acknowledged_total += acknowledged;
    found_total += page.total;
  }
  RecordProperty("acknowledged", std::to_string(acknowledged_total));
  RecordProperty("found", std::to_string(found_total));
  std::cout << "crash total: acknowledged " << acknowledged_total << ", found " << found_total << "\n";
}

}  // namespace
}  // namespace isac::store
