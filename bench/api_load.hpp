// The load side of bench/api_bench: stream clients on GET /api/v1/stream (threads of the
// bench's process, each counting the state events it receives), wrk 4.1.0's report parsed,
// and the CPU time of processes from /proc. Speed only: never part of the test suite.
#pragma once

#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "bench/proc_stat.hpp"
#include "services/process/cpu_set.hpp"

namespace isac::bench {

// CPU time of the given processes together (ms).
inline double cpu_ms(const std::vector<pid_t>& pids) {
  double ms = 0;
  for (pid_t p : pids) ms += proc_cpu_ms(p);
  return ms;
}

// Stream clients reading GET /api/v1/stream on threads of their own (on `cpus`, where the load
// generator runs; empty: anywhere), counting state events.
class StreamLoad {
 public:
  StreamLoad(int port, int clients, const process::CpuList& cpus = {}) {
    for (int i = 0; i < clients; ++i) {
      auto c = std::make_unique<Client>(port);
      Client* raw = c.get();
      raw->thread = std::thread([raw, cpus] {
        process::pin_this_thread(cpus);
        raw->http.set_read_timeout(std::chrono::seconds(300));
        // Like an EventSource: a 503 (the slots of the previous phase's clients not yet
        // freed) is retried after a second, until the stream is served or the load stops.
        while (!raw->stopping) {
          raw->status = 0;
          streams_once(*raw);
          if (raw->status != 503) break;
          for (int i = 0; i < 100 && !raw->stopping; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
      });
      clients_.push_back(std::move(c));
    }
  }
  ~StreamLoad() { stop(); }
  // Leaves every stream and joins the clients.
  void stop() {
    for (auto& c : clients_) {
      c->stopping = true;
      c->http.stop();
    }
    for (auto& c : clients_) {
      if (c->thread.joinable()) c->thread.join();
    }
  }
  // State events each client received so far.
  std::vector<uint64_t> states() const {
    std::vector<uint64_t> n;
    for (const auto& c : clients_) n.push_back(c->states);
    return n;
  }
  // Clients whose stream answered 200.
  int streaming() const {
    int n = 0;
    for (const auto& c : clients_) n += c->status == 200;
    return n;
  }

 private:
  struct Client {
    explicit Client(int port) : http("127.0.0.1", port) {}
    httplib::Client http;
    std::thread thread;
    std::atomic<int> status{0};
    std::atomic<uint64_t> states{0};
    std::atomic<bool> stopping{false};
  };
  // One GET /api/v1/stream of `c`, until the server ends it or the client stops.
  static void streams_once(Client& c) {
    c.http.Get(
        "/api/v1/stream",
        [&c](const httplib::Response& head) {
          c.status = head.status;
          return true;
        },
        [&c](const char* data, size_t size) {
          // Events arrive whole (one write each), so counting per chunk counts them all.
          const std::string_view text(data, size);
          for (size_t at = text.find("event: state"); at != std::string_view::npos;
               at = text.find("event: state", at + 1)) {
            ++c.states;
          }
          return !c.stopping;
        });
  }

  std::vector<std::unique_ptr<Client>> clients_;
};

// What wrk reported.
struct WrkResult {
  double requests_per_s = 0;
  uint64_t requests = 0, non_2xx = 0, socket_errors = 0;
  std::string latency_p50, latency_p99;
  std::string raw;
  // CPU time wrk used (ms).
  double cpu_ms = 0;
};

// Parses wrk 4.1.0's report (with --latency).
inline WrkResult parse_wrk(const std::string& text) {
  WrkResult r;
  r.raw = text;
  std::smatch m;
  if (std::regex_search(text, m, std::regex("Requests/sec:\\s+([0-9.]+)"))) r.requests_per_s = std::stod(m[1]);
  if (std::regex_search(text, m, std::regex("([0-9]+) requests in"))) r.requests = std::stoull(m[1]);
  if (std::regex_search(text, m, std::regex("Non-2xx or 3xx responses:\\s+([0-9]+)"))) r.non_2xx = std::stoull(m[1]);
  if (std::regex_search(
          text, m, std::regex("Socket errors: connect ([0-9]+), read ([0-9]+), write ([0-9]+), timeout ([0-9]+)"))) {
    for (int i = 1; i <= 4; ++i) r.socket_errors += std::stoull(m[i]);
  }
  if (std::regex_search(text, m, std::regex("\\n\\s+50%\\s+(\\S+)"))) r.latency_p50 = m[1];
  if (std::regex_search(text, m, std::regex("\\n\\s+99%\\s+(\\S+)"))) r.latency_p99 = m[1];
  return r;
}

}  // namespace isac::bench
