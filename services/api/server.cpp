#include "services/api/server.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "services/api/connection_gate.hpp"
#include "services/api/event_hub.hpp"
#include "services/api/http_util.hpp"
#include "services/api/job_routes.hpp"
#include "services/api/metrics_format.hpp"
#include "services/api/policy_routes.hpp"
#include "services/api/problem.hpp"
#include "services/api/request_checks.hpp"
#include "services/api/scenario_catalog.hpp"
#include "services/api/static_files.hpp"
#include "services/api/stream_routes.hpp"
#include "services/jobs/job_control.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::api {

namespace {

// Most episodes one page lists.
constexpr uint64_t kMaxPageLimit = 10000;

// Connections the listening socket queues before they are accepted (64 stream clients may
// connect at once).
constexpr int kListenBacklog = 256;

// The gate's settings from the API's options.
GateOptions gate_options(const ApiOptions& o) {
  GateOptions g;
  g.threads = std::max(1, o.threads);
  g.max_connections = o.max_connections;
  g.max_connections_per_client = o.max_connections_per_client;
  g.header_timeout = std::chrono::milliseconds(o.header_timeout_ms);
  g.keep_alive_timeout = std::chrono::milliseconds(o.keep_alive_timeout_ms);
  g.worker_priority = o.worker_priority;
  return g;
}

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

// Compares without stopping at the first difference (the time does not tell the token).
bool same_secret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i % (b.empty() ? 1 : b.size())]);
  return diff == 0 && !b.empty();
}

}  // namespace

// The route handlers (one object so they share the server's references).
struct ApiServer::Handlers {
  ApiServer& s;
  // Clients streaming now (GET /api/v1/stream).
  StreamClientCount stream_clients = std::make_shared<std::atomic<int>>(0);
  // The names and origins requests may come from.
  RequestGate gate;

  // Dispatches one request: the request checks (400, 421, 403), the static bundle, 404 / 405,
  // 401, 415 and the query (400), then the route's handler.
  void dispatch(const httplib::Request& req, httplib::Response& res) {
    if (auto p = malformed_request(req)) return answer_problem(res, *p);
    if (auto p = refused_origin(req, gate)) return answer_problem(res, *p);
    const bool cross_origin = allowed_cross_origin(req, gate);
    if (cross_origin) {
      res.set_header("Access-Control-Allow-Origin", req.get_header_value("Origin"));
      res.set_header("Vary", "Origin");
    }
    const std::vector<const RouteEntry*> entries = entries_of(req.path);
    if (entries.empty() && !s.options_.web_dir.empty() && (req.method == "GET" || req.method == "HEAD") &&
        is_static_path(req.path)) {
      return StaticFiles(s.options_.web_dir).serve(req, res);
    }
    if (entries.empty()) {
      return answer_problem(res, {404, "", "no route " + req.path + " (see /api/v1/openapi.json)", "", ""});
    }
    const std::string method = req.method == "HEAD" ? "GET" : req.method;
    const std::string allow = allow_header(entries);
    if (cross_origin && method == "OPTIONS") return preflight(res, allow);
    const RouteEntry* entry = nullptr;
    for (const RouteEntry* e : entries) {
      if (std::find(e->methods.begin(), e->methods.end(), method) != e->methods.end()) entry = e;
    }
    if (!entry) {
      res.set_header("Allow", allow);
      return answer_problem(
          res, {405, "", req.method + " is not allowed on " + req.path + " (allowed: " + allow + ")", "", ""});
    }
    // The stream carries the live state: with a token set it needs the token too.
    if ((method != "GET" || entry->path == std::string("/api/v1/stream")) && !s.options_.token.empty()) {
      const std::string auth = req.get_header_value("Authorization");
      const std::optional<std::string> token = bearer_token(auth);
      if (!token || !same_secret(*token, s.options_.token)) {
        res.set_header("WWW-Authenticate", "Bearer");
        return answer_problem(res, {401, "",
                                    std::string(auth.empty() ? "missing" : "wrong") + " bearer token: " + method + " " +
                                        req.path + " needs Authorization: Bearer <token of --api-token-file>",
                                    "", ""});
      }
    }
    if (auto p = wrong_content_type(req, method)) return answer_problem(res, *p);
    if (auto p = bad_query(req, entry->params)) return answer_problem(res, *p);
    // Writes that need the store (all but commands) wait for space: 507 while the disk is full.
    if (method != "GET" && entry->path != std::string("/api/v1/control")) {
      const StoreHealth store = s.history_.store_health();
      if (store.disk_full) return answer_problem(res, storage_full_problem(store.last_error));
    }
    try {
      (this->*(entry->handler))(req, res);
    } catch (const StorageFull& e) {
      answer_problem(res, storage_full_problem(e.what()));
    } catch (const ParameterError& e) {
      answer_problem(res, bad_field_problem(e.what(), e.title()));
    } catch (const sim::ConfigError& e) {
      answer_problem(res, bad_field_problem(e.what()));
    }
  }

  // The 507 of a write the full store cannot take.
  static Problem storage_full_problem(const std::string& why) {
    return {507, "store: disk full",
            "the store cannot take this write now (" + why + "); free space on the --data disk", "", ""};
  }

  // The entries whose path `path` is an instance of (one per method group).
  static std::vector<const RouteEntry*> entries_of(const std::string& path) {
    std::vector<const RouteEntry*> found;
    for (const RouteEntry& e : route_table()) {
      if (path_matches(e.path, path)) found.push_back(&e);
    }
    return found;
  }

  // "GET, HEAD, PUT" style list of the methods of `entries`.
  static std::string allow_header(const std::vector<const RouteEntry*>& entries) {
    std::string allow;
    for (const RouteEntry* e : entries) {
      for (const std::string& m : e->methods) allow += (allow.empty() ? "" : ", ") + m + (m == "GET" ? ", HEAD" : "");
    }
    return allow;
  }

  // The answer to a CORS preflight from an allowed origin.
  static void preflight(httplib::Response& res, const std::string& allow) {
    res.status = 204;
    res.set_header("Access-Control-Allow-Methods", allow);
    res.set_header("Access-Control-Allow-Headers", "Content-Type, Authorization, Last-Event-ID");
    res.set_header("Access-Control-Max-Age", "600");
  }

  void livez(const httplib::Request&, httplib::Response& res) { answer_json(res, {{"status", "alive"}}); }

  void prometheus(const httplib::Request&, httplib::Response& res) {
    const std::optional<jobs::JobMetrics> jobs = job_metrics();
    // The twin's part is serialized once per step (TwinControl::metrics_text), for every reader.
    res.set_content(metrics_text(*s.twin_.metrics_text(), s.request_counts(), jobs ? &*jobs : nullptr) +
                        to_prometheus(s.history_.store_health()),
                    "text/plain; version=0.0.4; charset=utf-8");
  }

  void status(const httplib::Request&, httplib::Response& res) { answer_json(res, status_json(s.twin_.status())); }

  void scenarios(const httplib::Request&, httplib::Response& res) {
    answer_json(res, scenario_catalog(s.options_.scenarios_dir));
  }

  void state(const httplib::Request&, httplib::Response& res) {
    // With an event hub: the newest state event's text (the twin's last published state,
    // serialized once per step for every reader and stream), not a JSON dump per request.
    if (const auto text = s.parts_.events ? s.parts_.events->newest_state() : nullptr) {
      res.set_content(text->text(), "application/json");
      return;
    }
    const nlohmann::json state = s.twin_.state_json();
    if (state.is_null()) return answer_problem(res, {503, "", "no state published yet", "", ""});
    answer_json(res, state);
  }

  void runs(const httplib::Request&, httplib::Response& res) {
    nlohmann::json runs = nlohmann::json::array();
    for (const RunRecord& r : s.history_.runs()) runs.push_back(to_json(r));
    answer_json(res, {{"runs", runs}});
  }

  void metrics(const httplib::Request&, httplib::Response& res) {
    const std::optional<jobs::JobMetrics> jobs = job_metrics();
    // The twin's part is serialized once per step; the store's health joins the object.
    std::string text = metrics_json_text(*s.twin_.metrics_text(), s.request_counts(), jobs ? &*jobs : nullptr);
    if (!text.empty() && text.back() == '}') {
      text.pop_back();
      text += ",\"store\":" + to_json(s.history_.store_health()).dump() + "}";
    }
    res.set_content(text, "application/json");
  }

  void openapi(const httplib::Request&, httplib::Response& res) { answer_json(res, openapi_document()); }

  void jobs(const httplib::Request& req, httplib::Response& res) {
    serve_job_route(s.parts_.jobs, req.path, req.method == "HEAD" ? "GET" : req.method, req, res);
  }

  void checkpoints(const httplib::Request&, httplib::Response& res) {
    if (!s.parts_.policy) return answer_problem(res, {503, "", "this twin serves no checkpoints", "", ""});
    serve_checkpoints(*s.parts_.policy, res);
  }

  void policy(const httplib::Request& req, httplib::Response& res) {
    if (!s.parts_.policy) return answer_problem(res, {503, "", "this twin serves no checkpoints", "", ""});
    serve_policy(*s.parts_.policy, req, res);
  }

  void stream(const httplib::Request& req, httplib::Response& res) {
    StreamSettings settings;
    // Streams never take every thread: at least one is left for other requests.
    settings.max_clients = std::min(s.options_.stream_clients, std::max(1, s.options_.threads) - 1);
    settings.keep_alive = std::chrono::milliseconds(s.options_.stream_keep_alive_ms);
    settings.min_interval = std::chrono::milliseconds(s.options_.stream_min_interval_ms);
    serve_stream(s.parts_.events, stream_clients, settings, req, res);
  }

  // The jobs' metrics when the twin runs jobs.
  std::optional<jobs::JobMetrics> job_metrics() const {
    if (!s.parts_.jobs) return std::nullopt;
    return s.parts_.jobs->job_metrics();
  }

  static nlohmann::json status_json(const TwinStatus& st) {
    return {
        {"run_id", st.run_id},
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
        {"participant_up", st.participant_up},
        {"last_run_error", st.last_run_error.empty() ? nlohmann::json(nullptr) : nlohmann::json(st.last_run_error)}};
  }

  void readyz(const httplib::Request&, httplib::Response& res) {
    const StoreHealth store = s.history_.store_health();
    if (store.disk_full) {
      return answer_problem(res, {503, "not ready",
                                  "store: disk full (" + std::to_string(store.queued_writes) + " writes waiting, " +
                                      std::to_string(store.failed_writes) + " failed so far): " + store.last_error,
                                  "", ""});
    }
    const TwinStatus st = s.twin_.status();
    const bool all_matched = static_cast<int>(st.matched_uavs.size()) == st.num_uavs;
    if (st.participant_up && all_matched) return answer_json(res, {{"status", "ready"}});
    if (!st.participant_up) return answer_problem(res, {503, "not ready", "the DDS participant is not up", "", ""});
    std::string missing;
    for (int uav = 0; uav < st.num_uavs; ++uav) {
      if (std::find(st.matched_uavs.begin(), st.matched_uavs.end(), uav) == st.matched_uavs.end()) {
        missing += (missing.empty() ? "" : ", ") + std::to_string(uav);
      }
    }
    answer_problem(res, {503, "not ready",
                         std::to_string(st.matched_uavs.size()) + " of " + std::to_string(st.num_uavs) +
                             " UAVs have a matched agent (none for UAV " + missing + ")",
                         "", ""});
  }

  void get_scenario(const httplib::Request&, httplib::Response& res) {
    const std::optional<nlohmann::json> pending = s.twin_.pending_scenario();
    answer_json(res, {{"config", s.twin_.scenario()}, {"pending", pending ? *pending : nlohmann::json(nullptr)}});
  }

  void put_scenario(const httplib::Request& req, httplib::Response& res) {
    const nlohmann::json body = json_body(req);
    // The same validation as a config file: the scenario, the policy and train sections, memory.
    const sim::Config config = sim::parse_config(body);
    scenario::validate_whole_config(config, "request body");
    std::optional<Refusal> refusal;
    try {
      refusal = s.twin_.put_scenario(body);
    } catch (const ScenarioTooLarge& e) {
      Problem p = bad_field_problem(e.what(), "scenario too large");
      p.status = 422;
      return answer_problem(res, p);
    }
    if (refusal) return answer_problem(res, {409, "scenario refused", refusal->detail, "", ""});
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
      throw ParameterError("format = " + format.substr(0, 40) + ": expected one of json, csv",
                           "invalid query parameter");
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

const std::vector<ApiServer::RouteEntry>& ApiServer::route_table() {
  using H = Handlers;
  static const std::vector<RouteEntry> kTable = {
      {"/livez", {"GET"}, {}, &H::livez},
      {"/readyz", {"GET"}, {}, &H::readyz},
      {"/metrics", {"GET"}, {}, &H::prometheus},
      {"/api/v1/status", {"GET"}, {}, &H::status},
      {"/api/v1/scenario", {"GET"}, {}, &H::get_scenario},
      {"/api/v1/scenario", {"PUT"}, {}, &H::put_scenario},
      {"/api/v1/scenarios", {"GET"}, {}, &H::scenarios},
      {"/api/v1/control", {"POST"}, {}, &H::control},
      {"/api/v1/state", {"GET"}, {}, &H::state},
      {"/api/v1/episodes", {"GET"}, {"run", "limit", "offset", "format"}, &H::episodes},
      {"/api/v1/runs", {"GET"}, {}, &H::runs},
      {"/api/v1/metrics", {"GET"}, {}, &H::metrics},
      {"/api/v1/stream", {"GET"}, {}, &H::stream},
      {"/api/v1/openapi.json", {"GET"}, {}, &H::openapi},
      {"/api/v1/checkpoints", {"GET"}, {}, &H::checkpoints},
      {"/api/v1/policy", {"POST"}, {}, &H::policy},
      {"/api/v1/training", {"GET", "POST"}, {}, &H::jobs},
      {"/api/v1/training/{id}", {"GET", "DELETE"}, {}, &H::jobs},
      {"/api/v1/evaluations", {"POST"}, {}, &H::jobs},
      {"/api/v1/evaluations/{id}", {"GET"}, {}, &H::jobs},
  };
  return kTable;
}

const std::vector<Route>& routes() {
  // The table's entries merged by path (GET and PUT of one path are one route).
  static const std::vector<Route> kRoutes = [] {
    std::vector<Route> list;
    for (const ApiServer::RouteEntry& e : ApiServer::route_table()) {
      auto same = std::find_if(list.begin(), list.end(), [&](const Route& r) { return r.path == std::string(e.path); });
      if (same == list.end()) same = list.insert(list.end(), Route{e.path, {}});
      same->methods.insert(same->methods.end(), e.methods.begin(), e.methods.end());
    }
    return list;
  }();
  return kRoutes;
}

ApiServer::ApiServer(TwinControl& twin, const RunHistory& history, const ApiOptions& options, const ApiParts& parts)
    : twin_(twin),
      history_(history),
      options_(options),
      parts_(parts),
      server_(std::make_unique<GatedServer>(gate_options(options))),
      handlers_(std::make_unique<Handlers>(Handlers{*this, std::make_shared<std::atomic<int>>(0), RequestGate{}})) {
  handlers_->gate = make_request_gate(options_.host, options_.allowed_hosts, options_.allowed_origins);
  // The pool serves only connections whose request head has arrived (connection_gate.hpp); an
  // answer's header and body go out at once (the gate sets TCP_NODELAY: Nagle held the body for
  // the client's delayed ACK, 40 ms per request).
  httplib::Server& svr = *server_;
  svr.set_payload_max_length(options_.body_limit_bytes);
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
    const auto entries = Handlers::entries_of(req.path);
    std::lock_guard<std::mutex> lock(counts_mu_);
    ++counts_[{entries.empty() ? "other" : entries.front()->path, res.status}];
  });
  port_ = options_.port == 0 ? svr.bind_to_any_port(options_.host)
                             : (svr.bind_to_port(options_.host, options_.port) ? options_.port : -1);
  if (port_ <= 0) {
    throw std::runtime_error("--http " + options_.host + ":" + std::to_string(options_.port) +
                             ": cannot listen there (address in use or not this machine's)");
  }
  // httplib 0.11.4 listens with a backlog of 5: clients connecting at once beyond it would wait
  // for SYN retries (1 s, 3 s, ...); a second listen() on the bound socket sets a new one.
  if (!static_cast<GatedServer&>(svr).raise_backlog(kListenBacklog)) {
    throw std::runtime_error("--http " + options_.host + ":" + std::to_string(port_) +
                             ": cannot set the listen backlog to " + std::to_string(kListenBacklog));
  }
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "api-accept");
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
  static_cast<GatedServer&>(*server_).close_gate();
}

std::map<std::pair<std::string, int>, uint64_t> ApiServer::request_counts() const {
  std::lock_guard<std::mutex> lock(counts_mu_);
  return counts_;
}

}  // namespace isac::api
