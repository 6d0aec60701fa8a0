// Held connections cannot starve the API (services/api/connection_gate.hpp), against a server
// on 127.0.0.1 with a fake twin: while 500 connections send their request heads slowly (never
// finishing them) and 100 kept-alive ones sit idle, 100 new requests, /livez and /readyz are all
// answered, and the held connections are still open (a held one that finishes its head is
// answered too); beyond the per-client cap the oldest waiting connections are closed (one that
// trickles its head stays the oldest); a head that does not arrive within the header timeout is
// closed. The latencies are printed (the target is 100 ms; the test checks answers, not
// times: bench and docs/api.md carry the numbers).
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <string>
#include <thread>

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include "services/api/server.hpp"
#include "tests/support/eventually.hpp"

namespace {

using namespace std::chrono_literals;
using nlohmann::json;

// A twin that answers status and little else.
class StillTwin : public isac::api::TwinControl {
 public:
  isac::api::TwinStatus status() const override {
    return {1, 1, isac::api::Mode::kRunning, 0, 0, 1, {0}, "dds", true, "", std::nullopt, false, ""};
  }
  json scenario() const override { return json::object(); }
  std::optional<json> pending_scenario() const override { return std::nullopt; }
  std::optional<isac::api::Refusal> put_scenario(const json&) override { return std::nullopt; }
  json state_json() const override { return {{"step", 1}}; }
  isac::api::TwinMetrics metrics() const override { return {}; }
  std::optional<isac::api::Refusal> submit(const isac::api::Command&) override { return std::nullopt; }
};

// A TCP connection to 127.0.0.1:`port` that sent `text` (-1 when it could not connect).
int connect_and_send(int port, const std::string& text) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    if (fd >= 0) ::close(fd);
    return -1;
  }
  if (::send(fd, text.data(), text.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(text.size())) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Whether the server closed `fd` (a read sees the end), without waiting.
bool closed_by_server(int fd) {
  char byte;
  return ::recv(fd, &byte, 1, MSG_DONTWAIT) == 0;
}

// The `q` quantile of `ms`.
double quantile(std::vector<double> ms, double q) {
  std::sort(ms.begin(), ms.end());
  return ms.empty() ? 0 : ms[std::min(ms.size() - 1, static_cast<size_t>(q * static_cast<double>(ms.size())))];
}

// The start of a request head that never ends.
const std::string kSlowHead = "GET /api/v1/status HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: 1";

class SlowConnectionsTest : public ::testing::Test {
 protected:
  void start(isac::api::ApiOptions o) { server = std::make_unique<isac::api::ApiServer>(twin, history, o); }
  void TearDown() override {
    for (int fd : held) ::close(fd);
  }
  StillTwin twin;
  isac::api::MemoryRunHistory history;
  std::unique_ptr<isac::api::ApiServer> server;
  std::vector<int> held;
};

TEST_F(SlowConnectionsTest, RequestsAreAnsweredWhileFiveHundredSlowHeadsAreHeld) {
  isac::api::ApiOptions o;
  o.header_timeout_ms = 120000;
  o.keep_alive_timeout_ms = 120000;
  start(o);
  const int port = server->port();
  for (int i = 0; i < 500; ++i) {
    const int fd = connect_and_send(port, kSlowHead);
    ASSERT_GE(fd, 0) << i;
    held.push_back(fd);
  }
  // 100 kept-alive connections, idle after one request each.
  std::vector<std::unique_ptr<httplib::Client>> idle;
  for (int i = 0; i < 100; ++i) {
    idle.push_back(std::make_unique<httplib::Client>("127.0.0.1", port));
    idle.back()->set_keep_alive(true);
    auto r = idle.back()->Get("/livez");
    ASSERT_TRUE(r) << i;
  }
  std::vector<double> ms;
  for (int i = 0; i < 100; ++i) {
    httplib::Client client("127.0.0.1", port);
    client.set_read_timeout(30s);
    const auto begin = std::chrono::steady_clock::now();
    auto r = client.Get(i % 10 == 0 ? "/livez" : i % 10 == 1 ? "/readyz" : "/api/v1/status");
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count());
    ASSERT_TRUE(r) << "request " << i << " got no answer while slow connections are held";
    EXPECT_EQ(r->status, 200);
  }
  std::cout << "[ latencies ] 100 requests while 500 slow heads and 100 idle keep-alives are held: p50 "
            << quantile(ms, 0.5) << " ms, p99 " << quantile(ms, 0.99) << " ms, max " << quantile(ms, 1.0) << " ms\n";
  // The held connections are still open, and one that finishes its head is answered.
  int open = 0;
  for (int fd : held) open += closed_by_server(fd) ? 0 : 1;
  EXPECT_EQ(open, 500);
  ASSERT_EQ(::send(held[0], "\r\n\r\n", 4, MSG_NOSIGNAL), 4);
  std::string answer;
  ASSERT_TRUE(isac::test_support::eventually(
      [&] {
        char chunk[512];
        const ssize_t n = ::recv(held[0], chunk, sizeof chunk, MSG_DONTWAIT);
        if (n > 0) answer.append(chunk, static_cast<size_t>(n));
        return answer.find("\r\n\r\n") != std::string::npos;
      },
      30s, 5ms));
  EXPECT_EQ(answer.rfind("HTTP/1.1 200", 0), 0u) << answer;
}

TEST_F(SlowConnectionsTest, BeyondThePerClientCapTheOldestWaitingConnectionsAreClosed) {
  isac::api::ApiOptions o;
  o.header_timeout_ms = 120000;
  o.max_connections_per_client = 50;
  start(o);
  for (int i = 0; i < 80; ++i) {
    const int fd = connect_and_send(server->port(), kSlowHead);
    ASSERT_GE(fd, 0);
    held.push_back(fd);
  }
  // New requests still get in (the oldest held ones make room).
  httplib::Client client("127.0.0.1", server->port());
  client.set_read_timeout(30s);
  auto r = client.Get("/api/v1/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  int closed = 0;
  EXPECT_TRUE(isac::test_support::eventually(
      [&] {
        closed = 0;
        for (size_t i = 0; i < 30; ++i) closed += closed_by_server(held[i]) ? 1 : 0;
        return closed == 30;
      },
      30s, 10ms))
      << closed << " of the 30 oldest were closed";
  EXPECT_FALSE(closed_by_server(held.back())) << "the newest waiting connection stays";
}

TEST_F(SlowConnectionsTest, AClientTricklingItsHeadStaysTheOldestUnderTheCap) {
  isac::api::ApiOptions o;
  o.header_timeout_ms = 120000;
  o.max_connections_per_client = 3;
  start(o);
  for (int i = 0; i < 3; ++i) {
    const int fd = connect_and_send(server->port(), kSlowHead);
    ASSERT_GE(fd, 0);
    held.push_back(fd);
  }
  // The oldest sends a little more of its head (the gate reads it and holds it again), then a
  // fourth connection comes: the one to make room is still the first, not the second. The
  // pauses let the gate read each part on its own; no time is asserted.
  std::this_thread::sleep_for(200ms);
  const std::string more = "\r\nX-More: 1";
  ASSERT_EQ(::send(held[0], more.data(), more.size(), MSG_NOSIGNAL), static_cast<ssize_t>(more.size()));
  std::this_thread::sleep_for(200ms);
  const int fourth = connect_and_send(server->port(), kSlowHead);
  ASSERT_GE(fourth, 0);
  held.push_back(fourth);
  EXPECT_TRUE(isac::test_support::eventually([&] { return closed_by_server(held[0]); }, 30s, 10ms))
      << "the oldest connection was not closed";
  EXPECT_FALSE(closed_by_server(held[1]));
  EXPECT_FALSE(closed_by_server(held[2]));
  EXPECT_FALSE(closed_by_server(held[3]));
}

TEST_F(SlowConnectionsTest, AHeadThatDoesNotArriveInTimeIsClosed) {
  isac::api::ApiOptions o;
  o.header_timeout_ms = 200;
  start(o);
  const int fd = connect_and_send(server->port(), kSlowHead);
  ASSERT_GE(fd, 0);
  held.push_back(fd);
  EXPECT_TRUE(isac::test_support::eventually([&] { return closed_by_server(fd); }, 30s, 10ms));
  // An oversized head is answered 431 and closed.
  const int big = connect_and_send(server->port(), "GET / HTTP/1.1\r\nX-Big: " + std::string(20000, 'x'));
  ASSERT_GE(big, 0);
  held.push_back(big);
  std::string answer;
  EXPECT_TRUE(isac::test_support::eventually(
      [&] {
        char chunk[256];
        const ssize_t n = ::recv(big, chunk, sizeof chunk, MSG_DONTWAIT);
        if (n > 0) answer.append(chunk, static_cast<size_t>(n));
        return n == 0;
      },
      30s, 10ms));
  EXPECT_EQ(answer.rfind("HTTP/1.1 431", 0), 0u) << answer;
}

}  // namespace

namespace {

// The probes of docker/entrypoint and scripts/test-containers (HTTP/1.0, with Host 127.0.0.1 or
// none at all) are served: the Host check lets them through.
TEST_F(SlowConnectionsTest, ContainerProbesWithAndWithoutHostAreServed) {
  start({});
  for (const std::string& probe :
       {std::string("GET /livez HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n"), std::string("GET /livez HTTP/1.0\r\n\r\n")}) {
    const int fd = connect_and_send(server->port(), probe);
    ASSERT_GE(fd, 0);
    held.push_back(fd);
    std::string answer;
    ASSERT_TRUE(isac::test_support::eventually(
        [&] {
          char chunk[512];
          const ssize_t n = ::recv(fd, chunk, sizeof chunk, MSG_DONTWAIT);
          if (n > 0) answer.append(chunk, static_cast<size_t>(n));
          return n == 0;  // HTTP/1.0: the server closes after the answer
        },
        30s, 5ms));
    EXPECT_EQ(answer.rfind("HTTP/1.1 200", 0), 0u) << probe << answer;
  }
}

}  // namespace
