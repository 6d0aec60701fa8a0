// The live stream route, GET /api/v1/stream: server-sent events (text/event-stream) read from
// an EventHub. Each client gets `retry:` once, then `id:`, `event:` and `data:` lines per
// event (a state per step, at most one write per client every few ms: a faster twin's
// clients get the newest state of each interval), episodes, training progress), an `event:
// dropped` (no id) when the hub's ring overtook it, and a `: keep-alive` comment when nothing
// was sent for a while. A
// Last-Event-ID header resumes after that id. The handler's pool thread waits on the hub with
// a short timeout, so a server stop ends every stream; clients beyond the limit get 503.
// Internal to services/api (it includes httplib.h).
#pragma once

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <memory>

#include "services/api/event_hub.hpp"

namespace isac::api {

// How the stream route serves.
struct StreamSettings {
  // Most clients streaming at once (each holds a pool thread).
  int max_clients = 64;
  // A comment is sent after this long without an event.
  std::chrono::milliseconds keep_alive{3000};
  // Shortest time between two writes to one client: a twin stepping faster than this sends a
  // client the newest state of each such interval (states between are skipped, as for a slow
  // client; other events wait for the next write). Readers are then mostly not waiting on
  // the hub, so the twin's publish wakes few threads.
  std::chrono::milliseconds min_interval{20};
  // Longest wait on the hub before the handler looks at the server again (stop).
  std::chrono::milliseconds poll{200};
  // The reconnection delay the stream tells clients (SSE `retry:`).
  std::chrono::milliseconds retry{3000};
};

// The client count shared by every stream of one server (decremented as a stream ends).
using StreamClientCount = std::shared_ptr<std::atomic<int>>;

// Answers GET /api/v1/stream from `hub` (503 problem+json when null or when `clients` is at
// the limit; 400 naming Last-Event-ID when that header is not an event id).
void serve_stream(EventHub* hub, const StreamClientCount& clients, const StreamSettings& settings,
                  const httplib::Request& req, httplib::Response& res);

// The SSE text of `batch` ("" when it is empty).
std::string sse_text(const EventBatch& batch);

}  // namespace isac::api
