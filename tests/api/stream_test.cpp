// GET /api/v1/stream over HTTP against a fake twin: retry, then id/event/data lines in id
// order (a new client first gets the newest state); Last-Event-ID resumes (a malformed one is
// a 400 naming it); keep-alive comments while nothing happens; the token when one is set;
// 64 clients stream at once and a 65th gets 503 problem+json while other routes still answer;
// HEAD takes no slot; streams always leave a thread for other requests; the hub's close ends
// every stream cleanly and a server stop ends them too; no hub: 503.
#include <httplib.h>

#include <memory>
#include <mutex>

#include <gtest/gtest.h>

#include "services/api/event_hub.hpp"
#include "services/api/server.hpp"
#include "tests/api/sse_client.hpp"

namespace {

using isac::api::testing::SseEvent;
using isac::api::testing::SseStream;
using nlohmann::json;
using namespace std::chrono_literals;

// A twin that is always running and has no state (the stream's events come from the hub).
class QuietTwin : public isac::api::TwinControl {
 public:
  isac::api::TwinStatus status() const override {
    isac::api::TwinStatus st;
    st.mode = isac::api::Mode::kRunning;
    return st;
  }
  json scenario() const override { return json::object(); }
  std::optional<json> pending_scenario() const override { return std::nullopt; }
  std::optional<isac::api::Refusal> put_scenario(const json&) override { return std::nullopt; }
  json state_json() const override { return nullptr; }
  isac::api::TwinMetrics metrics() const override { return {}; }
  std::optional<isac::api::Refusal> submit(const isac::api::Command&) override { return std::nullopt; }
};

// The events (not comments) of `events`.
std::vector<SseEvent> without_comments(const std::vector<SseEvent>& events) {
  std::vector<SseEvent> out;
  for (const SseEvent& e : events) {
    if (!e.is_comment && !e.type.empty()) out.push_back(e);
  }
  return out;
}

// Whether `events` hold at least `n` events (comments not counted).
auto at_least(size_t n) {
  return [n](const std::vector<SseEvent>& events) { return without_comments(events).size() >= n; };
}

class StreamTest : public ::testing::Test {
 protected:
  void start(isac::api::ApiOptions o = {}, bool with_hub = true) {
    isac::api::ApiParts parts;
    if (with_hub) parts.events = &hub;
    server = std::make_unique<isac::api::ApiServer>(twin, history, o, parts);
  }
  int port() const { return server->port(); }

  QuietTwin twin;
  isac::api::MemoryRunHistory history;
  isac::api::EventHub hub;
  std::unique_ptr<isac::api::ApiServer> server;
};

TEST_F(StreamTest, RetryThenEventsWithIdsTypesAndDataNewestStateFirst) {
  start();
  hub.publish("state", {{"step", 1}});
  hub.publish("state", {{"step", 2}});
  SseStream stream(port());
  ASSERT_EQ(stream.wait_status(), 200);
  EXPECT_EQ(stream.content_type(), "text/event-stream");
  ASSERT_TRUE(stream.wait_for(at_least(1)));
  hub.publish("episode", {{"episode", 0}, {"coverage", 0.5}});
  hub.publish("training", {{"job", 1}, {"epoch", 2}});
  hub.publish("state", {{"step", 3}});
  ASSERT_TRUE(stream.wait_for(at_least(4)));
  const std::vector<SseEvent> all = stream.events();
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all[0].retry, "3000") << "retry comes first";
  const std::vector<SseEvent> events = without_comments(all);
  ASSERT_EQ(events.size(), 4u);
  EXPECT_EQ(events[0].id, "2");
  EXPECT_EQ(events[0].type, "state");
  EXPECT_EQ(json::parse(events[0].data)["step"], 2);
  EXPECT_EQ(events[1].id, "3");
  EXPECT_EQ(events[1].type, "episode");
  EXPECT_EQ(json::parse(events[1].data)["coverage"], 0.5);
  EXPECT_EQ(events[2].id, "4");
  EXPECT_EQ(events[2].type, "training");
  EXPECT_EQ(events[3].id, "5");
  EXPECT_EQ(events[3].type, "state");
  EXPECT_EQ(json::parse(events[3].data)["step"], 3);
}

TEST_F(StreamTest, LastEventIdResumesAfterItAndAMalformedOneIs400) {
  start();
  hub.publish("state", {{"step", 1}});       // 1
  hub.publish("episode", {{"episode", 0}});  // 2
  hub.publish("state", {{"step", 2}});       // 3
  hub.publish("episode", {{"episode", 1}});  // 4
  {
    SseStream stream(port(), {{"Last-Event-ID", "1"}});
    ASSERT_TRUE(stream.wait_for(at_least(3)));
    const auto events = without_comments(stream.events());
    ASSERT_EQ(events.size(), 3u);
    EXPECT_EQ(events[0].id, "2");
    EXPECT_EQ(events[1].id, "3");
    EXPECT_EQ(events[2].id, "4");
  }
  {
    // Up to date at 4: the next event is the first it gets.
    SseStream stream(port(), {{"Last-Event-ID", "4"}});
    ASSERT_EQ(stream.wait_status(), 200);
    hub.publish("state", {{"step", 3}});  // 5
    ASSERT_TRUE(stream.wait_for(at_least(1)));
    const auto events = without_comments(stream.events());
    ASSERT_EQ(events.size(), 1u);
    EXPECT_EQ(events[0].id, "5");
  }
  httplib::Client client("127.0.0.1", port());
  auto r = client.Get("/api/v1/stream", {{"Last-Event-ID", "x7"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(json::parse(r->body)["field"], "Last-Event-ID") << r->body;
}

TEST_F(StreamTest, KeepAliveCommentsWhileNothingHappens) {
  isac::api::ApiOptions o;
  o.stream_keep_alive_ms = 20;
  start(o);
  SseStream stream(port());
  ASSERT_TRUE(stream.wait_for([](const std::vector<SseEvent>& events) {
    int comments = 0;
    for (const SseEvent& e : events) comments += e.is_comment && e.comment == " keep-alive";
    return comments >= 2;
  }));
  EXPECT_TRUE(without_comments(stream.events()).empty());
}

TEST_F(StreamTest, TokenIsRequiredOnTheStreamWhenSet) {
  isac::api::ApiOptions o;
  o.token = "s3cret";
  start(o);
  hub.publish("state", {{"step", 1}});
  SseStream anonymous(port());
  ASSERT_TRUE(anonymous.wait_ended());
  httplib::Client client("127.0.0.1", port());
  auto r = client.Get("/api/v1/stream");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  r = client.Get("/api/v1/stream", {{"Authorization", "Bearer wrong"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  SseStream authorized(port(), {{"Authorization", "Bearer s3cret"}});
  ASSERT_EQ(authorized.wait_status(), 200);
  ASSERT_TRUE(authorized.wait_for(at_least(1)));
  // Other reads still need no token.
  r = client.Get("/api/v1/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST_F(StreamTest, SixtyFourClientsStreamAndTheSixtyFifthGets503WhileOtherRoutesAnswer) {
  start();
  ASSERT_EQ(isac::api::ApiOptions{}.stream_clients, 64);
  hub.publish("state", {{"step", 1}});
  std::vector<std::unique_ptr<SseStream>> streams;
  for (int i = 0; i < 64; ++i) streams.push_back(std::make_unique<SseStream>(port()));
  for (auto& s : streams) ASSERT_TRUE(s->wait_for(at_least(1)));
  httplib::Client client("127.0.0.1", port());
  auto r = client.Get("/api/v1/stream");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(json::parse(r->body)["title"], "too many stream clients") << r->body;
  EXPECT_EQ(r->get_header_value("Retry-After"), "1");
  r = client.Get("/livez");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  // Every client gets the next state.
  hub.publish("state", {{"step", 2}});
  for (auto& s : streams) {
    ASSERT_TRUE(s->wait_for(at_least(2)));
    const auto events = without_comments(s->events());
    EXPECT_EQ(events.back().id, "2");
  }
  // One leaves: its place is free again (once the server saw it leave, at its next write).
  streams.back()->stop();
  streams.pop_back();
  hub.publish("state", {{"step", 3}});
  for (auto& s : streams) ASSERT_TRUE(s->wait_for(at_least(3)));
  bool admitted = false;
  for (int attempt = 0; attempt < 500 && !admitted; ++attempt) {
    SseStream again(port());
    admitted = again.wait_status() == 200;
    if (!admitted) std::this_thread::sleep_for(10ms);
  }
  EXPECT_TRUE(admitted);
}

TEST_F(StreamTest, HeadAnswersTheStreamsHeadersAndTakesNoSlot) {
  isac::api::ApiOptions o;
  o.stream_clients = 2;
  start(o);
  httplib::Client client("127.0.0.1", port());
  for (int i = 0; i < 10; ++i) {
    auto r = client.Head("/api/v1/stream");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(r->get_header_value("Content-Type"), "text/event-stream");
  }
  SseStream first(port()), second(port());
  EXPECT_EQ(first.wait_status(), 200);
  EXPECT_EQ(second.wait_status(), 200);
  auto r = client.Get("/api/v1/stream");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503) << "the limit of 2 holds once two stream";
}

// Nothing is published (a paused twin) and the heartbeat is a minute away: a client that leaves
// still frees its slot, for the next client to stream.
TEST_F(StreamTest, AClientThatLeavesFreesItsSlotAlsoWhileNothingIsSent) {
  isac::api::ApiOptions o;
  o.stream_clients = 1;
  o.stream_keep_alive_ms = 60000;
  start(o);
  for (int round = 0; round < 3; ++round) {
    // The slot comes back well before the minute's heartbeat (bounded wait, not a time check).
    std::unique_ptr<SseStream> holder;
    for (int attempt = 0; attempt < 200 && !holder; ++attempt) {
      holder = std::make_unique<SseStream>(port());
      if (holder->wait_status() != 200) {
        holder.reset();
        std::this_thread::sleep_for(50ms);
      }
    }
    ASSERT_TRUE(holder) << "round " << round << ": the slot of the client that left never came back";
    SseStream refused(port());
    EXPECT_EQ(refused.wait_status(), 503) << round;
    holder.reset();  // the client leaves (nothing was sent to it after the retry line)
  }
}

TEST_F(StreamTest, StreamsLeaveAThreadForOtherRequests) {
  isac::api::ApiOptions o;
  o.threads = 3;
  start(o);
  SseStream first(port()), second(port());
  EXPECT_EQ(first.wait_status(), 200);
  EXPECT_EQ(second.wait_status(), 200);
  httplib::Client client("127.0.0.1", port());
  auto r = client.Get("/api/v1/stream");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  r = client.Get("/livez");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST_F(StreamTest, HubCloseEndsEveryStreamCleanlyAndServerStopEndsTheRest) {
  start();
  hub.publish("state", {{"step", 1}});
  std::vector<std::unique_ptr<SseStream>> streams;
  for (int i = 0; i < 4; ++i) streams.push_back(std::make_unique<SseStream>(port()));
  for (auto& s : streams) ASSERT_TRUE(s->wait_for(at_least(1)));
  hub.close();
  for (auto& s : streams) {
    ASSERT_TRUE(s->wait_ended());
    EXPECT_TRUE(s->ended_ok()) << "a closed hub ends the chunked body with its last chunk";
  }
}

TEST_F(StreamTest, ServerStopEndsOpenStreams) {
  start();
  std::vector<std::unique_ptr<SseStream>> streams;
  for (int i = 0; i < 4; ++i) streams.push_back(std::make_unique<SseStream>(port()));
  for (auto& s : streams) ASSERT_EQ(s->wait_status(), 200);
  // Returns only once every handler thread ended (it would hang otherwise).
  server->stop();
  for (auto& s : streams) EXPECT_TRUE(s->wait_ended());
}

TEST_F(StreamTest, NoHubIs503) {
  start({}, /*with_hub=*/false);
  httplib::Client client("127.0.0.1", port());
  auto r = client.Get("/api/v1/stream");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
}

}  // namespace
