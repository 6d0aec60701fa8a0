#include "services/api/stream_routes.hpp"

#include <limits>
#include <string>
#include <thread>

#include "services/api/http_util.hpp"
#include "services/api/problem.hpp"

namespace isac::api {

std::string sse_text(const EventBatch& batch) {
  std::string out;
  if (batch.gap) {
    const nlohmann::json lost = {{"reason", "the event ring overtook this client"},
                                 {"after_id", batch.gap->after_id},
                                 {"count", batch.gap->count ? nlohmann::json(*batch.gap->count) : nullptr}};
    out += "event: dropped\ndata: " + lost.dump() + "\n\n";
  }
  for (const Event& e : batch.events) {
    const std::string& data = e.data->text();
    out.reserve(out.size() + data.size() + e.type.size() + 40);
    out += "id: ";
    out += std::to_string(e.id);
    out += "\nevent: ";
    out += e.type;
    out += "\ndata: ";
    out += data;
    out += "\n\n";
  }
  return out;
}

namespace {

// One client's stream: its cursor and when it last wrote.
struct StreamClient {
  EventHub& hub;
  EventCursor cursor;
  StreamSettings settings;
  bool greeted = false;
  std::chrono::steady_clock::time_point last_write = std::chrono::steady_clock::now();

  // httplib's chunked provider: called again and again on the handler's thread until it
  // returns false (the client is gone) or calls done (the hub closed).
  bool provide(httplib::DataSink& sink) {
    // A client that went (its socket closed) frees its slot now, also while nothing is sent
    // (a paused twin): httplib's is_writable also looks for the peer's end of the connection.
    if (!sink.is_writable()) return false;
    const auto since_write = std::chrono::steady_clock::now() - last_write;
    if (greeted && since_write < settings.min_interval)
      std::this_thread::sleep_for(settings.min_interval - since_write);
    std::string out;
    if (!greeted) {
      out = "retry: " + std::to_string(settings.retry.count()) + "\n\n";
      greeted = true;
    }
    const EventBatch batch = hub.next(cursor, out.empty() ? settings.poll : std::chrono::milliseconds(0));
    out += sse_text(batch);
    if (batch.closed) {
      // The hub's last events, then the end of the body.
      if (!out.empty() && !sink.write(out.data(), out.size())) return false;
      sink.done();
      return true;
    }
    const auto now = std::chrono::steady_clock::now();
    if (out.empty() && now - last_write >= settings.keep_alive) out = ": keep-alive\n\n";
    if (out.empty()) return true;
    last_write = now;
    return sink.write(out.data(), out.size());
  }
};

}  // namespace

void serve_stream(EventHub* hub, const StreamClientCount& clients, const StreamSettings& settings,
                  const httplib::Request& req, httplib::Response& res) {
  if (!hub) return answer_problem(res, {503, "", "the live event stream is not part of this server", "", ""});
  std::optional<uint64_t> last_event_id;
  if (req.has_header("Last-Event-ID")) {
    const std::string text = req.get_header_value("Last-Event-ID");
    try {
      last_event_id = unsigned_param(text, "Last-Event-ID", 0, std::numeric_limits<uint64_t>::max());
    } catch (const std::exception& e) {
      return answer_problem(res, {400, "invalid header", e.what(), "Last-Event-ID",
                                  "an event id: an integer in [0, 18446744073709551615]"});
    }
  }
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Accel-Buffering", "no");
  if (req.method == "HEAD") {
    // A HEAD streams nothing: the stream's headers without taking a slot (a slot is given
    // back only once the answer is written, after the client may already have asked again).
    res.set_chunked_content_provider("text/event-stream", [](size_t, httplib::DataSink&) { return false; });
    return;
  }
  if (clients->fetch_add(1) >= settings.max_clients) {
    clients->fetch_sub(1);
    res.set_header("Retry-After", "1");
    return answer_problem(res, {503, "too many stream clients",
                                "too many stream clients: " + std::to_string(settings.max_clients) +
                                    " are streaming (the limit); retry later",
                                "", ""});
  }
  auto client = std::make_shared<StreamClient>(
      StreamClient{*hub, last_event_id ? hub->resume_cursor(*last_event_id) : hub->cursor(), settings});
  res.set_chunked_content_provider(
      "text/event-stream", [client](size_t, httplib::DataSink& sink) { return client->provide(sink); },
      [clients](bool) { clients->fetch_sub(1); });
}

}  // namespace isac::api
