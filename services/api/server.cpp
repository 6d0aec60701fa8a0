#include "services/api/server.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <sys/socket.h>

#include "services/api/event_hub.hpp"
#include "services/api/http_util.hpp"
#include "services/api/job_control.hpp"
#include "services/api/job_routes.hpp"
#include "services/api/metrics_format.hpp"
#include "services/api/policy_routes.hpp"
#include "services/api/problem.hpp"
#include "services/api/scenario_catalog.hpp"
#include "services/api/static_files.hpp"
#include "services/api/stream_routes.hpp"
#include "services/cli/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::api {

namespace {

// Largest seed the twin takes (the command line's limit).
constexpr uint64_t kMaxSeed = 9223372036854775807ULL;
// Most steps one step command may ask for, and most episodes one page lists.
constexpr uint64_t kMaxSteps = 1000000, kMaxPageLimit = 10000;

// Requests one kept-alive connection may carry before the server closes it.
constexpr size_t kKeepAliveMaxRequests = 100000;

// Connections the listening socket queues before they are accepted (64 stream clients may
// connect at once).
constexpr int kListenBacklog = 256;

// httplib::Server whose listening socket's backlog can be raised: httplib 0.11.4 listens with
// a backlog of 5, so clients connecting at once beyond it wait for SYN retries (1 s, 3 s, ...);
// a second listen() on the bound socket sets a new backlog (Linux).
class BacklogServer : public httplib::Server {
 public:
  // Sets the backlog of the bound socket; false when listen() refuses.
  bool raise_backlog(int backlog) { return ::listen(svr_sock_, backlog) == 0; }
};

// Whether `path` is an instance of route path `pattern`, whose "{name}" segments match one
// non-empty segment each ("/api/v1/training/{id}" matches "/api/v1/training/7").
bool path_matches(const std::string& pattern, const std::string& path) {
  size_t i = 0, j = 0;
  while (i < pattern.size() && j < path.size()) {
    if (pattern[i] == '{') {
      const size_t close = pattern.find('}', i);
      const size_t slash = path.find('/', j);
      const size_t segment_end = slash == std::string::npos ? path.size() : slash;
      if (close == std::string::npos || segment_end == j) return false;
      i = close + 1;
      j = segment_end;
      continue;
    }
    if (pattern[i] != path[j]) return false;
    ++i;
    ++j;
  }
  return i == pattern.size() && j == path.size();
}

// The route of `path`, or nullptr.
const Route* find_route(const std::string& path) {
  for (const Route& r : routes()) {
    if (path_matches(r.path, path)) return &r;
  }
  return nullptr;
}

// "GET, HEAD" style list of a route's methods.
std::string allow_header(const Route& route) {
  std::string allow;
  for (const std::string& m : route.methods) {
    allow += (allow.empty() ? "" : ", ") + m;
    if (m == "GET") allow += ", HEAD";
  }
  return allow;
}

// Compares without stopping at the first difference (the time does not tell the token).
bool same_secret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i % (b.empty() ? 1 : b.size())]);
  return diff == 0 && !b.empty();
}

}  // namespace

const char* mode_name(Mode mode) {
  switch (mode) {
    case Mode::kRunning:
      return "running";
    case Mode::kPaused:
      return "paused";
    case Mode::kStopped:
      return "stopped";
  }
  return "stopped";
}

const char* command_name(Command::Kind kind) {
  switch (kind) {
    case Command::Kind::kStart:
      return "start";
    case Command::Kind::kPause:
      return "pause";
    case Command::Kind::kResume:
      return "resume";
    case Command::Kind::kStop:
      return "stop";
    case Command::Kind::kStep:
      return "step";
    case Command::Kind::kReset:
      return "reset";
  }
  return "?";
}

const std::vector<Route>& routes() {
  static const std::vector<Route> kRoutes = {
      {"/livez", {"GET"}},
      {"/readyz", {"GET"}},
      {"/metrics", {"GET"}},
      {"/api/v1/status", {"GET"}},
      {"/api/v1/scenario", {"GET", "PUT"}},
      {"/api/v1/scenarios", {"GET"}},
      {"/api/v1/control", {"POST"}},
      {"/api/v1/state", {"GET"}},
      {"/api/v1/episodes", {"GET"}},
      {"/api/v1/runs", {"GET"}},
      {"/api/v1/metrics", {"GET"}},
      {"/api/v1/stream", {"GET"}},
      {"/api/v1/openapi.json", {"GET"}},
      {"/api/v1/checkpoints", {"GET"}},
      {"/api/v1/policy", {"POST"}},
      {"/api/v1/training", {"GET", "POST"}},
      {"/api/v1/training/{id}", {"GET", "DELETE"}},
      {"/api/v1/evaluations", {"POST"}},
      {"/api/v1/evaluations/{id}", {"GET"}},
  };
  return kRoutes;
}

Command parse_command(const nlohmann::json& body) {
  static const std::vector<std::pair<std::string, Command::Kind>> kKinds = {
      {"start", Command::Kind::kStart}, {"pause", Command::Kind::kPause}, {"resume", Command::Kind::kResume},
      {"stop", Command::Kind::kStop},   {"step", Command::Kind::kStep},   {"reset", Command::Kind::kReset}};
  const std::string kinds = "one of start, pause, resume, stop, step, reset";
  for (const auto& [key, value] : body.items()) {
    if (key != "command" && key != "steps" && key != "seed") {
      throw sim::ConfigError(key + ": unknown key (expected one of command, steps, seed)");
    }
  }
  if (!body.contains("command")) throw sim::ConfigError("command: missing, expected " + kinds);
  const nlohmann::json& name = body.at("command");
  Command c;
  bool known = false;
  for (const auto& [text, kind] : kKinds) {
    if (name.is_string() && name.get<std::string>() == text) {
      c.kind = kind;
      known = true;
    }
  }
  if (!known) throw sim::ConfigError("command = " + name.dump().substr(0, 60) + ": expected " + kinds);
  if (body.contains("steps")) {
    if (c.kind != Command::Kind::kStep) {
      throw sim::ConfigError("steps: unknown key for command " + name.get<std::string>() +
                             " (expected only with step)");
    }
    c.steps = unsigned_field(body.at("steps"), "steps", 1, kMaxSteps);
  }
  if (body.contains("seed")) {
    if (c.kind != Command::Kind::kReset) {
      throw sim::ConfigError("seed: unknown key for command " + name.get<std::string>() +
                             " (expected only with reset)");
    }
    c.seed = unsigned_field(body.at("seed"), "seed", 0, kMaxSeed);
  }
  return c;
}

std::string read_token_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the API token file");
  std::stringstream text;
  text << in.rdbuf();
  std::string token = text.str();
  const auto blank = [](char ch) { return ch == ' ' || ch == '\n' || ch == '\r' || ch == '\t'; };
  while (!token.empty() && blank(token.back())) token.pop_back();
  size_t start = 0;
  while (start < token.size() && blank(token[start])) ++start;
  token = token.substr(start);
  if (token.empty()) throw std::runtime_error(path + ": the API token file is empty");
  return token;
}

// The route handlers (one object so they share the server's references).
struct ApiServer::Handlers {
  ApiServer& s;
  // Clients streaming now (GET /api/v1/stream).
  StreamClientCount stream_clients = std::make_shared<std::atomic<int>>(0);

  // Dispatches one request: 404 / 405 / 401, then the route.
  void dispatch(const httplib::Request& req, httplib::Response& res) {
    const Route* route = find_route(req.path);
    if (!route && !s.options_.web_dir.empty() && (req.method == "GET" || req.method == "HEAD") &&
        is_static_path(req.path)) {
      return StaticFiles(s.options_.web_dir).serve(req, res);
    }
    if (!route) {
      answer_problem(res, {404, "", "no route " + req.path + " (see /api/v1/openapi.json)", "", ""});
      return;
    }
    const std::string method = req.method == "HEAD" ? "GET" : req.method;
    if (std::find(route->methods.begin(), route->methods.end(), method) == route->methods.end()) {
      res.set_header("Allow", allow_header(*route));
      answer_problem(
          res, {405, "", req.method + " is not allowed on " + req.path + " (allowed: " + allow_header(*route) + ")", "",
                ""});
      return;
    }
    // The stream carries the live state: with a token set it needs the token too.
    if ((method != "GET" || route->path == std::string("/api/v1/stream")) && !s.options_.token.empty()) {
      const std::string auth = req.get_header_value("Authorization");
      const std::string prefix = "Bearer ";
      if (auth.rfind(prefix, 0) != 0 || !same_secret(auth.substr(prefix.size()), s.options_.token)) {
        res.set_header("WWW-Authenticate", "Bearer");
        answer_problem(res, {401, "",
                             std::string(auth.empty() ? "missing" : "wrong") + " bearer token: " + method + " " +
                                 req.path + " needs Authorization: Bearer <token of --api-token-file>",
                             "", ""});
        return;
      }
    }
    try {
      serve(req.path, method, req, res);
    } catch (const sim::ConfigError& e) {
      answer_problem(res, bad_field_problem(e.what()));
    }
  }

  // Rejects query parameters other than `known`; throws ConfigError.
  static void only_params(const httplib::Request& req, const std::vector<std::string>& known) {
    for (const auto& [name, value] : req.params) {
      if (std::find(known.begin(), known.end(), name) == known.end()) {
        std::string list;
        for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
        throw sim::ConfigError(
            name + ": unknown query parameter" +
            (list.empty() ? std::string(" (this route takes none)") : " (expected one of " + list + ")"));
      }
    }
  }

  void serve(const std::string& path, const std::string& method, const httplib::Request& req, httplib::Response& res) {
    // A form body (curl -d without a JSON content type) lands in params too: its keys are not query parameters.
    const bool form_body = req.get_header_value("Content-Type").rfind("application/x-www-form-urlencoded", 0) == 0;
    if (method == "GET" || !form_body) {
      only_params(req, path == "/api/v1/episodes" ? std::vector<std::string>{"run", "limit", "offset", "format"}
                                                  : std::vector<std::string>{});
    }
    if (path == "/livez") return answer_json(res, {{"status", "alive"}});
    if (path == "/readyz") return readyz(res);
    if (path == "/metrics") {
      const std::optional<JobMetrics> jobs = job_metrics();
      // The twin's part is serialized once per step (TwinControl::metrics_text), for every reader.
      res.set_content(metrics_text(*s.twin_.metrics_text(), s.request_counts(), jobs ? &*jobs : nullptr),
                      "text/plain; version=0.0.4; charset=utf-8");
      return;
    }
    if (path == "/api/v1/status") return answer_json(res, status_json(s.twin_.status()));
    if (path == "/api/v1/scenario") return method == "GET" ? get_scenario(res) : put_scenario(req, res);
    if (path == "/api/v1/scenarios") return answer_json(res, scenario_catalog(s.options_.scenarios_dir));
    if (path == "/api/v1/control") return control(req, res);
    if (path == "/api/v1/state") {
      // With an event hub: the newest state event's text (the twin's last published state,
      // serialized once per step for every reader and stream), not a JSON dump per request.
      if (const auto text = s.parts_.events ? s.parts_.events->newest_state() : nullptr) {
        res.set_content(text->text(), "application/json");
        return;
      }
      const nlohmann::json state = s.twin_.state_json();
      if (state.is_null()) return answer_problem(res, {503, "", "no state published yet", "", ""});
      return answer_json(res, state);
    }
    if (path == "/api/v1/episodes") return episodes(req, res);
    if (path == "/api/v1/runs") {
      nlohmann::json runs = nlohmann::json::array();
      for (const RunRecord& r : s.history_.runs()) runs.push_back(to_json(r));
      return answer_json(res, {{"runs", runs}});
    }
    if (path == "/api/v1/metrics") {
      const std::optional<JobMetrics> jobs = job_metrics();
      res.set_content(metrics_json_text(*s.twin_.metrics_text(), s.request_counts(), jobs ? &*jobs : nullptr),
                      "application/json");
      return;
    }
    if (is_job_route(path)) return serve_job_route(s.parts_.jobs, path, method, req, res);
    if (path == "/api/v1/openapi.json") return answer_json(res, openapi_document());
    if (path == "/api/v1/checkpoints" || path == "/api/v1/policy") {
      if (!s.parts_.policy) return answer_problem(res, {503, "", "this twin serves no checkpoints", "", ""});
      return path == "/api/v1/checkpoints" ? serve_checkpoints(*s.parts_.policy, res)
                                           : serve_policy(*s.parts_.policy, req, res);
    }
    if (path == "/api/v1/stream") {
      StreamSettings settings;
      // Streams never take every thread: at least one is left for other requests.
      settings.max_clients = std::min(s.options_.stream_clients, std::max(1, s.options_.threads) - 1);
      settings.keep_alive = std::chrono::milliseconds(s.options_.stream_keep_alive_ms);
      settings.min_interval = std::chrono::milliseconds(s.options_.stream_min_interval_ms);
      return serve_stream(s.parts_.events, stream_clients, settings, req, res);
    }
    answer_problem(res, {500, "", "route " + path + " has no handler", "", ""});
  }

  // The jobs' metrics when the twin runs jobs.
  std::optional<JobMetrics> job_metrics() const {
    if (!s.parts_.jobs) return std::nullopt;
    return s.parts_.jobs->job_metrics();
  }

  static nlohmann::json status_json(const TwinStatus& st) {
    return {{"run_id", st.run_id},
            {"seed", st.seed},
            {"mode", mode_name(st.mode)},
            {"episode", st.episode},
            {"step", st.step},
            {"num_uavs", st.num_uavs},
            {"matched_uavs", st.matched_uavs},
            {"policy", st.policy},
            {"policy_sha256", st.policy_sha256.empty() ? nlohmann::json(nullptr) : nlohmann::json(st.policy_sha256)},
            {"policy_from_episode",
             st.policy_from_episode ? nlohmann::json(*st.policy_from_episode) : nlohmann::json(nullptr)},
            {"policy_confirmed", st.policy_confirmed},
            {"participant_up", st.participant_up}};
  }

  void readyz(httplib::Response& res) {
    const TwinStatus st = s.twin_.status();
    const bool all_matched = static_cast<int>(st.matched_uavs.size()) == st.num_uavs;
    if (st.participant_up && all_matched) return answer_json(res, {{"status", "ready"}});
    answer_problem(res, {503, "not ready",
                         !st.participant_up ? "the DDS participant is not up"
                                            : std::to_string(st.matched_uavs.size()) + " of " +
                                                  std::to_string(st.num_uavs) + " UAVs have a matched agent",
                         "", ""});
  }

  void get_scenario(httplib::Response& res) {
    const std::optional<nlohmann::json> pending = s.twin_.pending_scenario();
    answer_json(res, {{"config", s.twin_.scenario()}, {"pending", pending ? *pending : nlohmann::json(nullptr)}});
  }

  void put_scenario(const httplib::Request& req, httplib::Response& res) {
    const nlohmann::json body = json_body(req);
    // The same validation as a config file: the scenario, the policy and train sections, memory.
    const sim::Config config = sim::parse_config(body);
    cli::validate_whole_config(config, "request body");
    if (const auto refusal = s.twin_.put_scenario(body)) {
      return answer_problem(res, {409, "scenario refused", refusal->detail, "", ""});
    }
    answer_json(res, {{"status", "accepted"}, {"applies", "at the next episode or reset"}}, 202);
  }

  void control(const httplib::Request& req, httplib::Response& res) {
    const Command c = parse_command(json_body(req));
    if (const auto refusal = s.twin_.submit(c)) {
      return answer_problem(res, {409, "command refused", refusal->detail, "", ""});
    }
    nlohmann::json ack = {{"status", "accepted"}, {"command", command_name(c.kind)}};
    if (c.kind == Command::Kind::kStep) ack["steps"] = c.steps;
    if (c.seed) ack["seed"] = *c.seed;
    answer_json(res, ack, 202);
  }

  void episodes(const httplib::Request& req, httplib::Response& res) {
    EpisodeQuery q;
    if (req.has_param("run")) {
      q.run_id = unsigned_param(req.get_param_value("run"), "run", 0, std::numeric_limits<uint64_t>::max());
    }
    if (req.has_param("limit")) q.limit = unsigned_param(req.get_param_value("limit"), "limit", 1, kMaxPageLimit);
    if (req.has_param("offset")) {
      q.offset = unsigned_param(req.get_param_value("offset"), "offset", 0, std::numeric_limits<uint64_t>::max());
    }
    const std::string format = req.has_param("format") ? req.get_param_value("format") : "json";
    if (format != "json" && format != "csv") {
      throw sim::ConfigError("format = " + format.substr(0, 40) + ": expected one of json, csv");
    }
    const EpisodePage page = s.history_.episodes(q);
    if (format == "csv") {
      res.set_content(episodes_csv(page.episodes), "text/csv; charset=utf-8");
      return;
    }
    nlohmann::json list = nlohmann::json::array();
    for (const EpisodeRecord& e : page.episodes) list.push_back(to_json(e));
    answer_json(res, {{"total", page.total}, {"limit", q.limit}, {"offset", q.offset}, {"episodes", list}});
  }
};

ApiServer::ApiServer(TwinControl& twin, const RunHistory& history, const ApiOptions& options, const ApiParts& parts)
    : twin_(twin),
      history_(history),
      options_(options),
      parts_(parts),
      server_(std::make_unique<BacklogServer>()),
      handlers_(std::make_unique<Handlers>(Handlers{*this})) {
  httplib::Server& svr = *server_;
  const int threads = std::max(1, options_.threads);
  svr.new_task_queue = [threads, priority = options_.worker_priority] {
    return new WorkerPool(static_cast<size_t>(threads), priority);
  };
  svr.set_payload_max_length(options_.body_limit_bytes);
  // An answer's header and body go out at once (Nagle held the body for the client's delayed
  // ACK: 40 ms per request), and a client keeps its connection for many requests.
  svr.set_tcp_nodelay(true);
  svr.set_keep_alive_max_count(kKeepAliveMaxRequests);
  const auto handle = [this](const httplib::Request& req, httplib::Response& res) { handlers_->dispatch(req, res); };
  svr.Get(".*", handle);
  svr.Post(".*", handle);
  svr.Put(".*", handle);
  svr.Delete(".*", handle);
  svr.Patch(".*", handle);
  svr.Options(".*", handle);
  svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "unknown error";
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    answer_problem(res, {500, "", what, "", ""});
  });
  const httplib::Server::HandlerWithResponse on_error = [](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    std::string detail = status_title(res.status);
    if (res.status == 413) detail = "request body larger than the limit";
    answer_problem(res, {res.status, "", detail, "", ""});
    return httplib::Server::HandlerResponse::Handled;
  };
  svr.set_error_handler(on_error);
  // Counted before the answer is written (a logger runs after it): a client sees its own request counted.
  svr.set_post_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    const Route* route = find_route(req.path);
    std::lock_guard<std::mutex> lock(counts_mu_);
    ++counts_[{route ? route->path : "other", res.status}];
  });
  port_ = options_.port == 0 ? svr.bind_to_any_port(options_.host)
                             : (svr.bind_to_port(options_.host, options_.port) ? options_.port : -1);
  if (port_ <= 0) {
    throw std::runtime_error("--http " + options_.host + ":" + std::to_string(options_.port) +
                             ": cannot listen there (address in use or not this machine's)");
  }
  if (!static_cast<BacklogServer&>(svr).raise_backlog(kListenBacklog)) {
    throw std::runtime_error("--http " + options_.host + ":" + std::to_string(port_) +
                             ": cannot set the listen backlog to " + std::to_string(kListenBacklog));
  }
  thread_ = std::thread([this] {
    lower_this_thread(options_.worker_priority);
    server_->listen_after_bind();
  });
}

ApiServer::~ApiServer() { stop(); }

std::string ApiServer::url() const {
  const bool v6 = options_.host.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + options_.host + "]" : options_.host) + ":" + std::to_string(port_);
}

void ApiServer::stop() {
  if (!thread_.joinable()) return;
  // stop() before listen_after_bind() set the server running would be lost: wait for it (bounded).
  for (int i = 0; i < 2000 && !server_->is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  // With the hub closed, the streams write their last events and end their bodies on the
  // worker threads, which run below everything else: give them that time (bounded) before the
  // sockets close under them.
  if (parts_.events && parts_.events->closed()) {
    for (int i = 0; i < 2000 && handlers_->stream_clients->load() > 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  server_->stop();
  thread_.join();
}

std::map<std::pair<std::string, int>, uint64_t> ApiServer::request_counts() const {
  std::lock_guard<std::mutex> lock(counts_mu_);
  return counts_;
}

}  // namespace isac::api
