// ApiServer: the twin's HTTP/JSON API (docs/api.md, docs/openapi.json) on cpp-httplib. It
// serves the routes of its one route table from its own thread pool, reads the twin only
// through TwinControl and RunHistory, and answers every error as problem+json: bytes it cannot
// take (invalid UTF-8, NUL) 400, a Host not its own 421, an Origin not its own or allowed 403,
// unknown routes 404, wrong methods 405 with Allow, bodies over the limit 413, a mutating body
// that is not application/json 415, a missing or wrong bearer token on a mutating route 401,
// bad input 400 naming the field (request_checks.hpp).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/api/metrics_format.hpp"
#include "services/api/run_history.hpp"
#include "services/api/twin_control.hpp"
#include "services/api/worker_pool.hpp"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace isac::jobs {
// The job interface (services/jobs/job_control.hpp).
class JobControl;
}  // namespace isac::jobs

namespace isac::api {

// One route the server has: its path and methods (GET also answers HEAD).
struct Route {
  const char* path;
  std::vector<std::string> methods;
};

// Every route of the server.
const std::vector<Route>& routes();

// How an ApiServer listens.
struct ApiOptions {
  // Address and port to bind (port 0 = a free one).
  std::string host = "127.0.0.1";
  int port = 0;
  // Bearer token mutating routes and the stream require; empty = none required.
  std::string token;
  // Largest request body (bytes); larger ones get 413.
  size_t body_limit_bytes = 1 << 20;
  // Most clients of GET /api/v1/stream at once (each holds a thread; at most threads - 1);
  // more get 503.
  int stream_clients = 64;
  // Threads serving requests: every stream client holds one, so this is stream_clients plus
  // the threads left for other requests. Connections wait for their request head without a
  // thread (connection_gate.hpp); GET /livez and /readyz have two threads of their own.
  int threads = 64 + 16;
  // Most connections waiting for a request head (new or kept alive), in all and from one
  // client address: beyond, the oldest waiting one (of that client, else of all) is closed.
  int max_connections = 2048;
  int max_connections_per_client = 1024;
  // A new connection's request head must arrive within this (ms); a kept-alive connection is
  // closed after this long without a request (ms).
  int header_timeout_ms = 10000;
  int keep_alive_timeout_ms = 5000;
  // A stream sends a keep-alive comment (a heartbeat) after this long without an event (ms),
  // so a dead connection is noticed while nothing else is sent.
  int stream_keep_alive_ms = 3000;
  // The priority the request threads (and the accepting one) run at: below the twin's loop, its
  // DDS threads and the agents, so a client reading hard takes only the CPU they leave. The
  // two /livez and /readyz threads and the gate thread keep the process's priority.
  WorkerPriority worker_priority = {19, WorkerPolicy::kOther, {}};
  // Shortest time between two writes to one stream client (ms): a twin stepping faster sends
  // each client the newest state of each interval (at most 50 a second by default).
  int stream_min_interval_ms = 20;
  // The dashboard bundle served at / (static_files.hpp); empty = none (every page path is a 404).
  std::string web_dir;
  // The config folder GET /api/v1/scenarios lists; empty = the one cli::config_dir() finds.
  std::string scenarios_dir;
  // Host names a request's Host may carry besides the bound address and localhost
  // (--allow-host); other names get 421.
  std::vector<std::string> allowed_hosts;
  // Origins ("http://name:port") besides the twin's own whose requests are served, with CORS
  // headers (--allow-origin); other origins get 403.
  std::vector<std::string> allowed_origins;
};

// The OpenAPI document the server serves at /api/v1/openapi.json (docs/openapi.json).
const nlohmann::json& openapi_document();

// The API's optional parts, each declared in its own header and owned by the program.
class EventHub;
class PolicyControl;

// The optional parts an ApiServer serves; a route of an absent part answers 503 problem+json.
struct ApiParts {
  // Training and evaluation jobs: /api/v1/training..., /api/v1/evaluations...
  jobs::JobControl* jobs = nullptr;
  // The live event stream: /api/v1/stream.
  EventHub* events = nullptr;
  // Checkpoints and the live swarm's policy: /api/v1/checkpoints, /api/v1/policy.
  PolicyControl* policy = nullptr;
};

class ApiServer {
 public:
  // Binds (throws std::runtime_error naming the address when it cannot) and serves from a
  // thread of its own until stop() or destruction; `parts` outlive the server.
  ApiServer(TwinControl& twin, const RunHistory& history, const ApiOptions& options, const ApiParts& parts = {});
  ~ApiServer();
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;

  // The port it listens on.
  int port() const { return port_; }
  // "http://HOST:PORT".
  std::string url() const;
  // Stops serving and joins the thread (not from inside a handler).
  void stop();
  // Requests answered so far, by (route, status); route "other" for unknown paths.
  std::map<std::pair<std::string, int>, uint64_t> request_counts() const;

 private:
  struct Handlers;
  // One entry of the route table: a path ("{id}" matches one segment), the methods its handler
  // serves (GET also answers HEAD), the query parameters it takes, and the handler.
  struct RouteEntry {
    const char* path;
    std::vector<std::string> methods;
    std::vector<std::string> params;
    void (Handlers::*handler)(const httplib::Request&, httplib::Response&);
  };
  // The route table: what the server serves, what 405 and Allow answer, what routes() lists.
  static const std::vector<RouteEntry>& route_table();
  friend const std::vector<Route>& routes();

  TwinControl& twin_;
  const RunHistory& history_;
  const ApiOptions options_;
  const ApiParts parts_;
  std::unique_ptr<httplib::Server> server_;
  std::unique_ptr<Handlers> handlers_;
  std::thread thread_;
  int port_ = 0;
  mutable std::mutex counts_mu_;
  std::map<std::pair<std::string, int>, uint64_t> counts_;
};

// Parses a POST /api/v1/control body (already JSON); throws sim::ConfigError naming the field.
Command parse_command(const nlohmann::json& body);

// The bearer token in file `path` (surrounding white space removed); throws
// std::runtime_error naming the file when it cannot be read or is empty.
std::string read_token_file(const std::string& path);

}  // namespace isac::api
