// GatedServer: an httplib::Server whose pool threads only ever serve connections whose request
// head has arrived, so clients that send their headers slowly (or idle kept-alive connections)
// cannot starve the API. One gate thread holds every connection that is waiting for a request
// head: accepted ones and kept-alive ones between requests. It waits on an epoll set of their
// sockets (one-shot: a connection is armed only while the gate holds it), reads what they send
// (no thread per connection), hands a connection with a complete head to the pool (GET or HEAD
// of /livez and /readyz to a small pool of their own: a free path for health checks), closes
// one whose head does not arrive in time or grows too large, and caps the connections it holds
// in all and per client address (the oldest held one of that client, or of all, makes room for
// a new one). After a request the pool thread holds a kept-alive connection again itself (it
// re-arms the socket; the gate is not woken). The gate and accepting threads run at the pool's
// priority and CPUs (below the loop); the health threads keep the process's. An answer's head
// and body leave in one send. Internal to services/api (it includes httplib.h).
#pragma once

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "services/api/worker_pool.hpp"

namespace isac::api {

// How the gate holds connections.
struct GateOptions {
  // Pool threads serving requests (each stream client holds one), and those serving only GET
  // and HEAD of /livez and /readyz.
  int threads = 80;
  int health_threads = 2;
  // Most connections waiting for a request head, in all and from one client address.
  int max_connections = 2048;
  int max_connections_per_client = 1024;
  // A new connection's request head must be complete within this; a kept-alive connection
  // may wait this long for its next request.
  std::chrono::milliseconds header_timeout{10000};
  std::chrono::milliseconds keep_alive_timeout{5000};
  // Largest request head (request line and headers); a larger one is answered 431 and closed.
  size_t max_head_bytes = 16384;
  // Requests one kept-alive connection may carry.
  size_t keep_alive_max_requests = 100000;
  // The priority and CPUs of the request threads (WorkerPool: below the twin's loop) and of
  // the gate thread; the health threads keep the process's.
  WorkerPriority worker_priority;
};

class GatedServer : public httplib::Server {
 public:
  explicit GatedServer(GateOptions options);
  ~GatedServer() override;
  GatedServer(const GatedServer&) = delete;
  GatedServer& operator=(const GatedServer&) = delete;

  // Sets the bound socket's listen backlog (httplib listens with 5); false when refused.
  bool raise_backlog(int backlog);
  // Closes the waiting connections and joins the gate and the pools; call after stop().
  void close_gate();

 private:
  struct Connection;
  using Clock = std::chrono::steady_clock;
  // Called by httplib's accept loop (through an inline task queue): hands `sock` to the gate.
  bool process_and_close_socket(socket_t sock) override;
  // The gate thread: waits on epoll for bytes of held connections, reads heads, dispatches,
  // times out.
  void gate_loop();
  // Holds the connections accepted since the last turn (gate thread).
  void admit();
  // Holds `c` until its next head arrives, as the newest held connection, under the caps (the
  // oldest held connection of its client, or of all, makes room), and arms its socket in the
  // epoll set (`registered`: it is in the set already, disarmed). Called by the gate for new
  // connections and by pool threads after a request.
  void hold(const std::shared_ptr<Connection>& c, bool registered);
  // Holds `c` again after part of its head came: no cap applies (it was held a moment ago) and
  // it keeps its age, so a client that trickles its head stays the oldest.
  void hold_again(const std::shared_ptr<Connection>& c);
  // Puts `c` into held_ and arms its socket with epoll_ctl `op` (mu_ held); when the socket cannot
  // be watched, takes `c` out again and returns it for the caller to drop outside the lock.
  std::shared_ptr<Connection> arm_locked(const std::shared_ptr<Connection>& c, int op);
  // Takes `it` out of held_ (mu_ held); the caller drops it outside the lock.
  std::shared_ptr<Connection> release_locked(std::unordered_map<int, std::shared_ptr<Connection>>::iterator it);
  // Closes the held connections whose deadline has passed (when the earliest one has).
  void sweep(Clock::time_point now);
  // Reads what `c` sent; true when it is done with the gate (dispatched or closed).
  bool read_head(const std::shared_ptr<Connection>& c);
  // Gives `c` (a complete head) to the health pool or the main pool.
  void dispatch(const std::shared_ptr<Connection>& c);
  // Serves one request of `c` on a pool thread, then holds it again or closes it.
  void serve(const std::shared_ptr<Connection>& c);

  const GateOptions options_;
  std::unique_ptr<httplib::TaskQueue> pool_, health_pool_;
  // Wakes the gate (new connections, closing); the epoll set of it and the held sockets.
  int wake_fd_ = -1;
  int epoll_fd_ = -1;
  std::atomic<bool> closing_{false};
  mutable std::mutex mu_;
  // Accepted and not yet held (guarded by mu_).
  std::vector<std::shared_ptr<Connection>> incoming_;
  // Connections waiting for a request head, by socket, how many per client address, how many
  // were ever held, and the earliest deadline among them (guarded by mu_).
  std::unordered_map<int, std::shared_ptr<Connection>> held_;
  std::unordered_map<std::string, int> per_client_;
  uint64_t hold_count_ = 0;
  Clock::time_point next_sweep_ = Clock::time_point::max();
  std::thread gate_;
};

}  // namespace isac::api
