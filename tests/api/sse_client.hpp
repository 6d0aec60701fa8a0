// Test helpers for GET /api/v1/stream: a parser of server-sent events (text/event-stream) and
// a client that reads one stream on a thread of its own (httplib::Client with a content
// receiver), keeping every event, comment and the status for the test to wait on.
#pragma once

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace isac::api::testing {

// One event of the stream (a comment has only `comment` set).
struct SseEvent {
  std::string id, type, data;
  // "retry" field value ("" when absent).
  std::string retry;
  // A comment line's text after ':' ("" for an event).
  std::string comment;
  bool is_comment = false;
};

// Splits text/event-stream bytes into events (fed in chunks of any size).
class SseParser {
 public:
  // Adds bytes; complete events go to `out`.
  void feed(const char* data, size_t size, std::vector<SseEvent>& out) {
    buffer_.append(data, size);
    for (size_t end; (end = buffer_.find('\n')) != std::string::npos;) {
      std::string line = buffer_.substr(0, end);
      buffer_.erase(0, end + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) {
        if (has_fields_) out.push_back(current_);
        current_ = SseEvent{};
        has_fields_ = false;
        continue;
      }
      if (line[0] == ':') {
        SseEvent c;
        c.is_comment = true;
        c.comment = line.substr(1);
        out.push_back(c);
        continue;
      }
      const size_t colon = line.find(':');
      const std::string field = line.substr(0, colon);
      std::string value = colon == std::string::npos ? "" : line.substr(colon + 1);
      if (!value.empty() && value[0] == ' ') value.erase(0, 1);
      has_fields_ = true;
      if (field == "id") current_.id = value;
      if (field == "event") current_.type = value;
      if (field == "data") current_.data += (current_.data.empty() ? "" : "\n") + value;
      if (field == "retry") current_.retry = value;
    }
  }

 private:
  std::string buffer_;
  SseEvent current_;
  bool has_fields_ = false;
};

// Reads GET `path` of 127.0.0.1:`port` as a stream until stop() or the server ends it.
class SseStream {
 public:
  // What a stream keeps of each event (e.g. a few fields of a large state); keeps it whole by default.
  using Shrink = std::function<void(SseEvent&)>;

  SseStream(int port, httplib::Headers headers = {}, Shrink shrink = nullptr, std::string path = "/api/v1/stream")
      : client_("127.0.0.1", port) {
    client_.set_read_timeout(std::chrono::seconds(300));
    thread_ = std::thread([this, headers = std::move(headers), shrink = std::move(shrink), path = std::move(path)] {
      SseParser parser;
      auto result = client_.Get(
          path.c_str(), headers,
          [this](const httplib::Response& head) {
            std::lock_guard<std::mutex> lock(mu_);
            status_ = head.status;
            content_type_ = head.get_header_value("Content-Type");
            cv_.notify_all();
            return true;
          },
          [&](const char* data, size_t size) {
            std::vector<SseEvent> got;
            parser.feed(data, size, got);
            if (shrink) {
              for (SseEvent& e : got) shrink(e);
            }
            std::lock_guard<std::mutex> lock(mu_);
            // The start of the body (an error answer's whole problem document).
            if (body_.size() < kBodyKept) body_.append(data, std::min(size, kBodyKept - body_.size()));
            events_.insert(events_.end(), got.begin(), got.end());
            cv_.notify_all();
            return !stopping_;
          });
      std::lock_guard<std::mutex> lock(mu_);
      ended_ = true;
      ended_ok_ = static_cast<bool>(result);
      if (result && status_ == 0) status_ = result->status;
      if (result && body_.empty()) body_ = result->body;
      cv_.notify_all();
    });
  }
  ~SseStream() { stop(); }
  SseStream(const SseStream&) = delete;
  SseStream& operator=(const SseStream&) = delete;

  // Leaves the stream and joins the reader.
  void stop() {
    if (!thread_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      stopping_ = true;
    }
    client_.stop();
    thread_.join();
  }

  // Waits up to `timeout` until `pred(events so far)` holds; false on timeout.
  bool wait_for(const std::function<bool(const std::vector<SseEvent>&)>& pred,
                std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return pred(events_); });
  }
  // Waits up to `timeout` until the status line came (or the request ended); the status (0: none).
  int wait_status(std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, timeout, [&] { return status_ != 0 || ended_; });
    return status_;
  }
  // Waits up to `timeout` until the request ended; whether it did.
  bool wait_ended(std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return ended_; });
  }
  // The events (and comments) so far.
  std::vector<SseEvent> events() const {
    std::lock_guard<std::mutex> lock(mu_);
    return events_;
  }
  // The events of `type` so far.
  std::vector<SseEvent> events_of(const std::string& type) const {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<SseEvent> of;
    for (const SseEvent& e : events_) {
      if (!e.is_comment && e.type == type) of.push_back(e);
    }
    return of;
  }
  // The body's first kBodyKept bytes (an error answer's problem document, or the stream's start).
  std::string body() const {
    std::lock_guard<std::mutex> lock(mu_);
    return body_;
  }
  std::string content_type() const {
    std::lock_guard<std::mutex> lock(mu_);
    return content_type_;
  }
  // Whether the request ended with a complete answer (a stream the server finished cleanly).
  bool ended_ok() const {
    std::lock_guard<std::mutex> lock(mu_);
    return ended_ok_;
  }

 private:
  // Bytes of the body kept for body().
  static constexpr size_t kBodyKept = 64 * 1024;
  httplib::Client client_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<SseEvent> events_;
  std::string body_, content_type_;
  int status_ = 0;
  bool stopping_ = false, ended_ = false, ended_ok_ = false;
  std::thread thread_;
};

}  // namespace isac::api::testing
