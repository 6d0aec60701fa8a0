// EventHub on its own: ids increase over every type and a read returns events in id order; a
// slow reader gets the newest state only; a new reader gets the newest state at once but no
// older ring events (unless a replay mark is set: then the ring from the mark); an overtaken reader is told how many
// ring events it lost; Last-Event-ID resumes; a lazily published state is made once for many readers (and never by
// publish); publishing never waits on a reader; close wakes waiting readers. No wall-clock asserts: a wait that is not
// woken hangs until the test's timeout, which fails it.
#include "services/api/event_hub.hpp"

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "services/api/stream_routes.hpp"

namespace {

using isac::api::EventBatch;
using isac::api::EventHub;
using nlohmann::json;
using namespace std::chrono_literals;

// Longer than any test may take: a read that waits this long was never woken.
constexpr auto kForever = std::chrono::hours(1);

// The ids of a batch's events.
std::vector<uint64_t> ids(const EventBatch& b) {
  std::vector<uint64_t> out;
  for (const auto& e : b.events) out.push_back(e.id);
  return out;
}

TEST(EventHubTest, IdsIncreaseOverTypesAndAReadReturnsThemInOrder) {
  EventHub hub;
  auto cursor = hub.cursor();
  EXPECT_EQ(hub.publish("episode", {{"episode", 0}}), 1u);
  EXPECT_EQ(hub.publish("state", {{"step", 1}}), 2u);
  EXPECT_EQ(hub.publish("training", {{"epoch", 3}}), 3u);
  EXPECT_EQ(hub.publish("state", {{"step", 2}}), 4u);
  EXPECT_EQ(hub.last_id(), 4u);
  const EventBatch b = hub.next(cursor, kForever);
  // The first state was replaced by the second; the ring kept the others in order.
  ASSERT_EQ(ids(b), (std::vector<uint64_t>{1, 3, 4}));
  EXPECT_EQ(b.events[0].type, "episode");
  EXPECT_EQ(b.events[1].type, "training");
  EXPECT_EQ(b.events[2].type, "state");
  EXPECT_EQ(json::parse(b.events[2].data->text())["step"], 2);
  EXPECT_FALSE(b.gap);
  EXPECT_FALSE(b.closed);
  EXPECT_EQ(cursor.last_id, 4u);
  // Nothing new: an empty batch when the (zero) timeout comes.
  EXPECT_TRUE(hub.next(cursor, 0ms).events.empty());
  hub.publish("episode", {{"episode", 1}});
  hub.publish("state", {{"step", 3}});
  EXPECT_EQ(ids(hub.next(cursor, kForever)), (std::vector<uint64_t>{5, 6}));
}

TEST(EventHubTest, SlowReaderGetsTheNewestStateOnly) {
  EventHub hub;
  auto cursor = hub.cursor();
  for (int step = 1; step <= 100; ++step) hub.publish("state", {{"step", step}});
  const EventBatch b = hub.next(cursor, kForever);
  ASSERT_EQ(b.events.size(), 1u);
  EXPECT_EQ(b.events[0].id, 100u);
  EXPECT_EQ(json::parse(b.events[0].data->text())["step"], 100);
  EXPECT_FALSE(b.gap) << "skipped states are not a loss";
  hub.publish("state", {{"step", 101}});
  EXPECT_EQ(ids(hub.next(cursor, kForever)), (std::vector<uint64_t>{101}));
}

TEST(EventHubTest, NewReaderGetsTheNewestStateAtOnceButNoOlderRingEvents) {
  EventHub hub;
  hub.publish("episode", {{"episode", 0}});
  hub.publish("state", {{"step", 7}});
  hub.publish("episode", {{"episode", 1}});
  auto cursor = hub.cursor();
  const EventBatch b = hub.next(cursor, kForever);
  ASSERT_EQ(ids(b), (std::vector<uint64_t>{2}));
  EXPECT_EQ(b.events[0].type, "state");
  // Then only what comes later, with ids after every id it could have seen.
  EXPECT_TRUE(hub.next(cursor, 0ms).events.empty());
  hub.publish("training", {{"epoch", 1}});
  EXPECT_EQ(ids(hub.next(cursor, kForever)), (std::vector<uint64_t>{4}));
}

TEST(EventHubTest, NewReaderGetsTheRingEventsFromTheReplayMarkInIdOrder) {
  EventHub hub;
  hub.publish("steps", {{"step", {0, 1}}});                     // 1: before the mark
  const uint64_t mark = hub.publish("steps", {{"step", {0}}});  // 2: an episode's first steps
  hub.publish("state", {{"step", 3}});                          // 3
  hub.publish("steps", {{"step", {1, 2, 3}}});                  // 4
  hub.publish("state", {{"step", 5}});                          // 5
  hub.set_replay_from(mark);
  for (auto cursor : {hub.cursor(), hub.resume_cursor(999)}) {
    const EventBatch b = hub.next(cursor, kForever);
    ASSERT_EQ(ids(b), (std::vector<uint64_t>{2, 4, 5})) << "the ring from the mark, then the newest state";
    EXPECT_EQ(b.events[2].type, "state");
    EXPECT_TRUE(hub.next(cursor, 0ms).events.empty());
  }
  // A reader resuming from an id of this hub is not replayed to.
  auto resumed = hub.resume_cursor(4);
  EXPECT_EQ(ids(hub.next(resumed, kForever)), (std::vector<uint64_t>{5}));
  // Without a mark a new reader starts now.
  hub.set_replay_from(0);
  auto fresh = hub.cursor();
  EXPECT_EQ(ids(hub.next(fresh, kForever)), (std::vector<uint64_t>{5}));
}

TEST(EventHubTest, OvertakenReaderIsToldHowManyRingEventsItLost) {
  EventHub hub(4);
  auto cursor = hub.cursor();
  for (int e = 0; e < 10; ++e) hub.publish("episode", {{"episode", e}});
  EXPECT_EQ(hub.evicted(), 6u);
  const EventBatch b = hub.next(cursor, kForever);
  ASSERT_TRUE(b.gap);
  EXPECT_EQ(b.gap->after_id, 0u);
  ASSERT_TRUE(b.gap->count);
  EXPECT_EQ(*b.gap->count, 6u);
  EXPECT_EQ(ids(b), (std::vector<uint64_t>{7, 8, 9, 10}));
  // The gap is told once.
  hub.publish("episode", {{"episode", 10}});
  const EventBatch after = hub.next(cursor, kForever);
  EXPECT_FALSE(after.gap);
  EXPECT_EQ(ids(after), (std::vector<uint64_t>{11}));
  // Its SSE text: a dropped event without id, then the events.
  const std::string text = isac::api::sse_text(b);
  EXPECT_EQ(text.rfind("event: dropped\ndata: {", 0), 0u) << text;
  EXPECT_NE(text.find("\"count\":6"), std::string::npos) << text;
  EXPECT_NE(text.find("id: 7\nevent: episode\ndata: {\"episode\":6}\n\n"), std::string::npos) << text;
}

TEST(EventHubTest, LastEventIdResumesWithTheNewerStateAndTheRingEventsAfterIt) {
  EventHub hub;
  hub.publish("episode", {{"episode", 0}});  // 1
  hub.publish("state", {{"step", 1}});       // 2
  hub.publish("episode", {{"episode", 1}});  // 3
  hub.publish("state", {{"step", 2}});       // 4
  hub.publish("training", {{"epoch", 1}});   // 5
  hub.publish("state", {{"step", 3}});       // 6
  auto from2 = hub.resume_cursor(2);
  EXPECT_EQ(ids(hub.next(from2, kForever)), (std::vector<uint64_t>{3, 5, 6}));
  auto from5 = hub.resume_cursor(5);
  EXPECT_EQ(ids(hub.next(from5, kForever)), (std::vector<uint64_t>{6}));
  // Up to date: nothing until something new comes.
  auto from6 = hub.resume_cursor(6);
  EXPECT_TRUE(hub.next(from6, 0ms).events.empty());
  hub.publish("state", {{"step", 4}});
  EXPECT_EQ(ids(hub.next(from6, kForever)), (std::vector<uint64_t>{7}));
  // An id this hub never gave (another twin process's): a new reader.
  auto foreign = hub.resume_cursor(1000);
  EXPECT_EQ(ids(hub.next(foreign, kForever)), (std::vector<uint64_t>{7}));
}

TEST(EventHubTest, ResumingFromAnIdOlderThanTheRingTellsAGapOfUnknownSize) {
  EventHub hub(2);
  for (int e = 0; e < 5; ++e) hub.publish("episode", {{"episode", e}});
  auto cursor = hub.resume_cursor(1);
  const EventBatch b = hub.next(cursor, kForever);
  ASSERT_TRUE(b.gap);
  EXPECT_EQ(b.gap->after_id, 1u);
  EXPECT_FALSE(b.gap->count);
  EXPECT_EQ(ids(b), (std::vector<uint64_t>{4, 5}));
  EXPECT_NE(isac::api::sse_text(b).find("\"count\":null"), std::string::npos);
  // From an id still in the ring: no gap.
  auto kept = hub.resume_cursor(4);
  const EventBatch k = hub.next(kept, kForever);
  EXPECT_FALSE(k.gap);
  EXPECT_EQ(ids(k), (std::vector<uint64_t>{5}));
}

TEST(EventHubTest, LazyStateIsMadeOnceForManyReadersAndNeverByPublish) {
  EventHub hub;
  std::atomic<int> made{0};
  std::vector<isac::api::EventCursor> cursors(8, hub.cursor());
  hub.publish_lazy("state", [&] {
    ++made;
    return std::string(R"({"step": 5})");
  });
  EXPECT_EQ(made.load(), 0) << "publish must not serialize";
  std::vector<std::thread> readers;
  std::vector<std::string> texts(cursors.size());
  for (size_t i = 0; i < cursors.size(); ++i) {
    readers.emplace_back([&, i] {
      const EventBatch b = hub.next(cursors[i], kForever);
      if (b.events.size() == 1) texts[i] = b.events[0].data->text();
    });
  }
  for (auto& t : readers) t.join();
  EXPECT_EQ(made.load(), 1);
  for (const std::string& t : texts) EXPECT_EQ(t, R"({"step": 5})");
  EXPECT_EQ(hub.newest_state()->text(), R"({"step": 5})");
}

TEST(EventHubTest, PublishingNeverWaitsOnAReaderStuckInItsEvent) {
  EventHub hub;
  auto cursor = hub.cursor();
  std::atomic<bool> release{false}, inside{false};
  hub.publish_lazy("state", [&] {
    inside = true;
    while (!release) std::this_thread::sleep_for(1ms);
    return std::string("{}");
  });
  std::thread reader([&] {
    const EventBatch b = hub.next(cursor, kForever);
    if (!b.events.empty()) (void)b.events[0].data->text();
  });
  while (!inside) std::this_thread::sleep_for(1ms);
  // The reader is stuck making its event's text: publishing goes on regardless (it would hang here otherwise).
  for (int i = 0; i < 1000; ++i) hub.publish("state", {{"step", i}});
  hub.publish("episode", {{"episode", 0}});
  EXPECT_EQ(hub.last_id(), 1002u);
  release = true;
  reader.join();
}

TEST(EventHubTest, CloseWakesWaitingReadersAndLaterReadsReturnAtOnceWithWhatIsLeft) {
  EventHub hub;
  auto behind = hub.cursor();
  std::vector<std::thread> readers;
  std::atomic<int> woken_closed{0};
  std::atomic<int> waiting{0};
  for (int i = 0; i < 4; ++i) {
    readers.emplace_back([&] {
      auto cursor = hub.cursor();
      ++waiting;
      if (hub.next(cursor, kForever).closed) ++woken_closed;
    });
  }
  while (waiting < 4) std::this_thread::sleep_for(1ms);
  // Most likely inside next() by now (one that is not yet returns closed at once).
  std::this_thread::sleep_for(50ms);
  hub.close();
  for (auto& t : readers) t.join();
  EXPECT_EQ(woken_closed.load(), 4);
  EXPECT_TRUE(hub.closed());
  auto cursor = hub.cursor();
  EXPECT_TRUE(hub.next(cursor, kForever).closed);
  // A reader behind the last events still gets them, with the close.
  hub.publish("episode", {{"episode", 9}});
  const EventBatch last = hub.next(behind, kForever);
  EXPECT_TRUE(last.closed);
  EXPECT_EQ(ids(last), (std::vector<uint64_t>{1}));
  EXPECT_TRUE(hub.next(behind, kForever).events.empty());
}

TEST(EventHubTest, RingCapacityZeroIsRefused) { EXPECT_THROW(EventHub hub(0), std::invalid_argument); }

}  // namespace
