// EventHub: the live events of the twin behind GET /api/v1/stream (server-sent events). The
// twin publishes into it (a state after every step, an episode when one ends; training jobs
// their progress) and each stream client reads from it with a cursor of its own. Publishing
// is O(1) under one short mutex and never waits on a reader: a state replaces the one before
// it (a slow reader gets the newest state and skips the ones it missed), every other event
// goes into a bounded ring that readers drain in order; a reader the ring overtook is told
// what it lost (a gap). Event data is JSON text made once per event, not once per reader (a
// lazily published state is serialized by the first reader that needs it, so the twin's loop
// never serializes). Ids increase across all types, so a client that reconnects with
// Last-Event-ID resumes: the newest state after that id, then the ring's events after it.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace isac::api {

// Text made at most once, by the first thread that asks for it.
class OnceText {
 public:
  // Text that `make` returns when first asked for.
  explicit OnceText(std::function<std::string()> make);
  // Text known already.
  explicit OnceText(std::string text);
  OnceText(const OnceText&) = delete;
  OnceText& operator=(const OnceText&) = delete;

  // The text (the first caller makes it; others wait for it).
  const std::string& text() const;

 private:
  mutable std::once_flag once_;
  mutable std::function<std::string()> make_;
  mutable std::string text_;
};

// One event of the hub.
struct Event {
  // Increasing over all events of the hub, from 1.
  uint64_t id = 0;
  // "state", "episode", "training", ...
  std::string type;
  // The JSON data as text.
  std::shared_ptr<const OnceText> data;
};

// Ring events a reader lost because the ring overtook it (the stream's `dropped` event).
struct EventGap {
  // The last event id the reader had when it lost them.
  uint64_t after_id = 0;
  // How many were lost; none when not known (a reader that resumed from an id older than the ring).
  std::optional<uint64_t> count;
};

// Where a reader is (made by EventHub::cursor or EventHub::resume_cursor, advanced by next).
struct EventCursor {
  // The newest event id this reader is past.
  uint64_t last_id = 0;
  // The ring sequence number of the next ring event it reads.
  uint64_t next_ring_seq = 0;
  // Whether the newest state is delivered even when its id is not after last_id (a new reader).
  bool state_due = false;
  // Whether ring events after last_id were lost before this cursor was made (resumed too late).
  bool lost_unknown = false;
};

// What one read returns.
struct EventBatch {
  // Ring events lost since the last read (before `events`).
  std::optional<EventGap> gap;
  // The events, in increasing id order.
  std::vector<Event> events;
  // Whether the hub was closed (readers should end after these events).
  bool closed = false;
};

class EventHub {
 public:
  // Ring events kept for slow and reconnecting readers, by default.
  static constexpr size_t kDefaultRingCapacity = 1024;
  // The event type that keeps only its newest event.
  static constexpr const char* kStateType = "state";

  // A hub whose ring keeps the last `ring_capacity` (>= 1) non-state events.
  explicit EventHub(size_t ring_capacity = kDefaultRingCapacity);
  EventHub(const EventHub&) = delete;
  EventHub& operator=(const EventHub&) = delete;

  // Publishes an event of `type` with `data` (serialized here, once); returns its id.
  uint64_t publish(const std::string& type, const nlohmann::json& data);
  // Publishes an event of `type` whose JSON text `make_data` makes when a reader first needs it
  // (called on a reader's thread, at most once); returns its id.
  uint64_t publish_lazy(const std::string& type, std::function<std::string()> make_data);

  // A cursor for a new reader: it gets the newest state at once, then every later event
  // (and, after set_replay_from, the ring events from that id on that the ring still keeps).
  EventCursor cursor() const;
  // Makes new readers (cursor(), and resume_cursor for an id not of this hub) start with the
  // ring's events from `first_id` on: e.g. the `steps` events of the episode being played, so
  // a client that joins mid-episode gets all of it. 0 = none (new readers start now).
  void set_replay_from(uint64_t first_id);
  // A cursor for a reader that last saw event `last_event_id`: the newest state if it is
  // after that id, then the ring events after it (a gap when some were lost). An id newer than
  // any of this hub's (another twin process's) is treated as a new reader.
  EventCursor resume_cursor(uint64_t last_event_id) const;

  // Waits up to `timeout` for events after `cursor` (or the hub's close), takes them and
  // advances the cursor. An empty batch: the timeout came first.
  EventBatch next(EventCursor& cursor, std::chrono::milliseconds timeout);

  // Wakes every waiting reader and makes every later next() return at once, closed (with the
  // events the reader has not had yet).
  void close();
  // Whether close() was called.
  bool closed() const;

  // The newest event's id (0 before the first).
  uint64_t last_id() const;
  // The newest state's data (null before the first state).
  std::shared_ptr<const OnceText> newest_state() const;
  // Ring events pushed out of the ring by newer ones since the hub was made.
  uint64_t evicted() const;

 private:
  // Adds an event under the lock; returns its id.
  uint64_t add(const std::string& type, std::shared_ptr<const OnceText> data);
  // Whether `cursor` has something to read (mu_ held).
  bool has_news(const EventCursor& cursor) const;
  // The ring's oldest kept sequence number (mu_ held).
  uint64_t oldest_ring_seq() const;
  // The sequence number of the first kept ring event whose id is above `id` (mu_ held).
  uint64_t first_ring_seq_after(uint64_t id) const;
  // A new reader's cursor (mu_ held).
  EventCursor new_reader_cursor() const;

  const size_t ring_capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  uint64_t last_id_ = 0;
  // The newest state (id 0: none yet).
  Event state_;
  // Ring events; sequence number s is at ring_[s % ring_capacity_], s < ring_total_.
  std::vector<Event> ring_;
  uint64_t ring_total_ = 0;
  // The id of the newest ring event evicted (0: none).
  uint64_t newest_evicted_id_ = 0;
  // The first ring event id new readers get (0: none; set_replay_from).
  uint64_t replay_from_id_ = 0;
  bool closed_ = false;
};

}  // namespace isac::api
