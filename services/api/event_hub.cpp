#include "services/api/event_hub.hpp"

#include <algorithm>
#include <stdexcept>

namespace isac::api {

OnceText::OnceText(std::function<std::string()> make) : make_(std::move(make)) {}

OnceText::OnceText(std::string text) : text_(std::move(text)) {
  std::call_once(once_, [] {});
}

const std::string& OnceText::text() const {
  std::call_once(once_, [this] {
    text_ = make_();
    make_ = nullptr;
  });
  return text_;
}

EventHub::EventHub(size_t ring_capacity) : ring_capacity_(ring_capacity), ring_(ring_capacity) {
  if (ring_capacity == 0) throw std::invalid_argument("EventHub ring_capacity = 0: expected at least 1");
}

uint64_t EventHub::publish(const std::string& type, const nlohmann::json& data) {
  return add(type, std::make_shared<const OnceText>(data.dump()));
}

uint64_t EventHub::publish_lazy(const std::string& type, std::function<std::string()> make_data) {
  return add(type, std::make_shared<const OnceText>(std::move(make_data)));
}

uint64_t EventHub::add(const std::string& type, std::shared_ptr<const OnceText> data) {
  uint64_t id = 0;
  // The event pushed out of its slot is released after the lock (its text may be large).
  Event replaced;
  {
    std::lock_guard<std::mutex> lock(mu_);
    id = ++last_id_;
    if (type == kStateType) {
      replaced = std::move(state_);
      state_ = Event{id, type, std::move(data)};
    } else {
      Event& slot = ring_[ring_total_ % ring_capacity_];
      if (ring_total_ >= ring_capacity_) newest_evicted_id_ = slot.id;
      replaced = std::move(slot);
      slot = Event{id, type, std::move(data)};
      ++ring_total_;
    }
  }
  cv_.notify_all();
  return id;
}

uint64_t EventHub::oldest_ring_seq() const { return ring_total_ > ring_capacity_ ? ring_total_ - ring_capacity_ : 0; }

uint64_t EventHub::first_ring_seq_after(uint64_t id) const {
  // Ids increase with the sequence numbers: a binary search over the kept ones.
  uint64_t lo = oldest_ring_seq(), hi = ring_total_;
  while (lo < hi) {
    const uint64_t mid = lo + (hi - lo) / 2;
    if (ring_[mid % ring_capacity_].id <= id) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return lo;
}

EventCursor EventHub::new_reader_cursor() const {
  EventCursor c;
  c.last_id = last_id_;
  c.next_ring_seq = replay_from_id_ == 0 ? ring_total_ : first_ring_seq_after(replay_from_id_ - 1);
  c.state_due = state_.id != 0;
  return c;
}

EventCursor EventHub::cursor() const {
  std::lock_guard<std::mutex> lock(mu_);
  return new_reader_cursor();
}

void EventHub::set_replay_from(uint64_t first_id) {
  std::lock_guard<std::mutex> lock(mu_);
  replay_from_id_ = first_id;
}

EventCursor EventHub::resume_cursor(uint64_t last_event_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  EventCursor c;
  // Not an id of this hub: a new reader.
  if (last_event_id > last_id_) return new_reader_cursor();
  c.last_id = last_event_id;
  c.next_ring_seq = first_ring_seq_after(last_event_id);
  c.lost_unknown = newest_evicted_id_ > last_event_id;
  return c;
}

bool EventHub::has_news(const EventCursor& c) const {
  return c.lost_unknown || c.next_ring_seq < ring_total_ || (state_.id != 0 && (state_.id > c.last_id || c.state_due));
}

EventBatch EventHub::next(EventCursor& c, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || has_news(c); });
  EventBatch batch;
  // A closed hub still hands out what the reader has not had (the twin's last events).
  batch.closed = closed_;
  const uint64_t oldest = oldest_ring_seq();
  if (c.lost_unknown || c.next_ring_seq < oldest) {
    batch.gap = EventGap{c.last_id, std::nullopt};
    if (!c.lost_unknown) batch.gap->count = oldest - c.next_ring_seq;
    c.next_ring_seq = std::max(c.next_ring_seq, oldest);
    c.lost_unknown = false;
  }
  const bool with_state = state_.id != 0 && (state_.id > c.last_id || c.state_due);
  batch.events.reserve(static_cast<size_t>(ring_total_ - c.next_ring_seq) + (with_state ? 1 : 0));
  for (uint64_t s = c.next_ring_seq; s < ring_total_; ++s) batch.events.push_back(ring_[s % ring_capacity_]);
  c.next_ring_seq = ring_total_;
  if (with_state) {
    // The state goes where its id puts it among the ring events.
    const auto at =
        std::find_if(batch.events.begin(), batch.events.end(), [&](const Event& e) { return e.id > state_.id; });
    batch.events.insert(at, state_);
  }
  c.state_due = false;
  if (!batch.events.empty()) c.last_id = std::max(c.last_id, batch.events.back().id);
  return batch;
}

void EventHub::close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool EventHub::closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

uint64_t EventHub::last_id() const {
  std::lock_guard<std::mutex> lock(mu_);
  return last_id_;
}

std::shared_ptr<const OnceText> EventHub::newest_state() const {
  std::lock_guard<std::mutex> lock(mu_);
  return state_.data;
}

uint64_t EventHub::evicted() const {
  std::lock_guard<std::mutex> lock(mu_);
  return ring_total_ > ring_capacity_ ? ring_total_ - ring_capacity_ : 0;
}

}  // namespace isac::api
