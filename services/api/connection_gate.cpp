#include "services/api/connection_gate.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <map>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/eventfd.h>
#include <sys/socket.h>

namespace isac::api {

namespace {

using Clock = std::chrono::steady_clock;

// httplib's accept loop hands each accepted socket to its task queue: this one runs the task
// at once on the accept thread, where GatedServer::process_and_close_socket only queues it.
class InlineQueue : public httplib::TaskQueue {
 public:
  void enqueue(std::function<void()> fn) override { fn(); }
  void shutdown() override {}
};

// The address of the peer of `fd` as text ("" when unknown).
std::string peer_address(int fd) {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  if (getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return "";
  char text[INET6_ADDRSTRLEN] = {};
  if (addr.ss_family == AF_INET) {
    inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(&addr)->sin_addr, text, sizeof text);
  } else if (addr.ss_family == AF_INET6) {
    inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(&addr)->sin6_addr, text, sizeof text);
  }
  return text;
}

// The port of a socket address (0 when not IP).
int port_of(const sockaddr_storage& addr) {
  if (addr.ss_family == AF_INET) return ntohs(reinterpret_cast<const sockaddr_in*>(&addr)->sin_port);
  if (addr.ss_family == AF_INET6) return ntohs(reinterpret_cast<const sockaddr_in6*>(&addr)->sin6_port);
  return 0;
}

// Whether `fd` becomes ready for `events` within `timeout`.
bool wait_for(int fd, short events, std::chrono::milliseconds timeout) {
  pollfd p{fd, events, 0};
  int r;
  do {
    r = ::poll(&p, 1, static_cast<int>(timeout.count()));
  } while (r < 0 && errno == EINTR);
  return r > 0 && (p.revents & (events | POLLHUP | POLLERR)) != 0;
}

// Closes a connection's socket both ways.
void close_socket(int fd) {
  ::shutdown(fd, SHUT_RDWR);
  ::close(fd);
}

}  // namespace

// One client connection: its socket, what it sent that no request has consumed yet, and when
// the gate gives up waiting for its next head.
struct GatedServer::Connection {
  int fd = -1;
  std::string client;
  std::string buffer;
  size_t consumed = 0;
  size_t requests = 0;
  Clock::time_point deadline;

  ~Connection() {
    if (fd >= 0) close_socket(fd);
  }
  // Whether the unconsumed bytes hold a whole request head (its empty line).
  bool head_complete() const {
    const size_t at = buffer.find('\n', consumed);
    for (size_t i = at; i != std::string::npos && i + 1 < buffer.size(); i = buffer.find('\n', i + 1)) {
      if (buffer[i + 1] == '\n' || (buffer[i + 1] == '\r' && i + 2 < buffer.size() && buffer[i + 2] == '\n'))
        return true;
    }
    return false;
  }
  // Whether the unconsumed bytes start with GET or HEAD of /livez or /readyz.
  bool health_check() const {
    for (const char* line : {"GET /livez", "GET /readyz", "HEAD /livez", "HEAD /readyz"}) {
      const size_t n = std::strlen(line);
      if (buffer.compare(consumed, n, line) == 0 && buffer.size() > consumed + n &&
          (buffer[consumed + n] == ' ' || buffer[consumed + n] == '?')) {
        return true;
      }
    }
    return false;
  }
};

namespace {

// An httplib Stream over a gated connection: reads what the gate buffered first, then the
// socket (keeping what one read brings beyond the request for the next one).
class GatedStream : public httplib::Stream {
 public:
  GatedStream(std::string& buffer, size_t& consumed, int fd, std::chrono::milliseconds read_timeout,
              std::chrono::milliseconds write_timeout)
      : buffer_(buffer), consumed_(consumed), fd_(fd), read_timeout_(read_timeout), write_timeout_(write_timeout) {}

  bool is_readable() const override { return consumed_ < buffer_.size() || wait_for(fd_, POLLIN, read_timeout_); }
  // Writable, and the peer has not closed its end (what a stream asks before it writes).
  bool is_writable() const override {
    if (!wait_for(fd_, POLLOUT, write_timeout_)) return false;
    if (!wait_for(fd_, POLLIN, std::chrono::milliseconds(0))) return true;
    char byte;
    return ::recv(fd_, &byte, 1, MSG_PEEK | MSG_DONTWAIT) != 0;
  }
  ssize_t read(char* ptr, size_t size) override {
    if (consumed_ >= buffer_.size()) {
      buffer_.clear();
      consumed_ = 0;
      if (!wait_for(fd_, POLLIN, read_timeout_)) return -1;
      char chunk[4096];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) return n;
      buffer_.assign(chunk, static_cast<size_t>(n));
    }
    const size_t n = std::min(size, buffer_.size() - consumed_);
    std::memcpy(ptr, buffer_.data() + consumed_, n);
    consumed_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    if (!wait_for(fd_, POLLOUT, write_timeout_)) return -1;
    return ::send(fd_, ptr, size, MSG_NOSIGNAL);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(true, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(false, ip, port); }
  socket_t socket() const override { return fd_; }

 private:
  // The peer's (or our) address and port.
  void address(bool peer, std::string& ip, int& port) const {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    const int r = peer ? getpeername(fd_, reinterpret_cast<sockaddr*>(&addr), &len)
                       : getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    if (r != 0) return;
    char text[INET6_ADDRSTRLEN] = {};
    const void* where = addr.ss_family == AF_INET6
                            ? static_cast<const void*>(&reinterpret_cast<sockaddr_in6*>(&addr)->sin6_addr)
                            : static_cast<const void*>(&reinterpret_cast<sockaddr_in*>(&addr)->sin_addr);
    inet_ntop(addr.ss_family, where, text, sizeof text);
    ip = text;
    port = port_of(addr);
  }

  std::string& buffer_;
  size_t& consumed_;
  int fd_;
  std::chrono::milliseconds read_timeout_, write_timeout_;
};

}  // namespace

GatedServer::GatedServer(GateOptions options)
    : options_(options),
      pool_(std::make_unique<WorkerPool>(static_cast<size_t>(std::max(1, options.threads)), options.worker_priority)),
      health_pool_(std::make_unique<httplib::ThreadPool>(static_cast<size_t>(std::max(1, options.health_threads)))),
      wake_fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {
  new_task_queue = [] { return new InlineQueue(); };
  gate_ = std::thread([this] { gate_loop(); });
}

GatedServer::~GatedServer() {
  close_gate();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

bool GatedServer::raise_backlog(int backlog) { return ::listen(svr_sock_, backlog) == 0; }

void GatedServer::close_gate() {
  if (closing_.exchange(true)) return;
  const uint64_t one = 1;
  if (::write(wake_fd_, &one, sizeof one) < 0) {
    // The gate also looks at closing_ every second.
  }
  if (gate_.joinable()) gate_.join();
  pool_->shutdown();
  health_pool_->shutdown();
  std::lock_guard<std::mutex> lock(mu_);
  incoming_.clear();
}

bool GatedServer::process_and_close_socket(socket_t sock) {
  auto c = std::make_shared<Connection>();
  c->fd = sock;
  c->client = peer_address(sock);
  c->deadline = Clock::now() + options_.header_timeout;
  const int one = 1;
  ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  if (closing_) return false;  // closed by c's destructor
  hand_to_gate(c);
  return true;
}

void GatedServer::hand_to_gate(const std::shared_ptr<Connection>& c) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    incoming_.push_back(c);
  }
  const uint64_t one = 1;
  if (::write(wake_fd_, &one, sizeof one) < 0) {
    // Nonblocking eventfd at its maximum count: the gate is awake anyway.
  }
}

void GatedServer::admit(std::vector<std::shared_ptr<Connection>>& waiting) {
  std::vector<std::shared_ptr<Connection>> fresh;
  {
    std::lock_guard<std::mutex> lock(mu_);
    fresh.swap(incoming_);
  }
  for (auto& c : fresh) {
    // A kept-alive connection may bring its next head with it (pipelining).
    if (c->head_complete()) {
      dispatch(c);
      continue;
    }
    const auto same = [&](const std::shared_ptr<Connection>& w) { return w->client == c->client; };
    // Room under the caps: the oldest waiting connection of this client, else of all, goes.
    if (std::count_if(waiting.begin(), waiting.end(), same) >= options_.max_connections_per_client) {
      waiting.erase(std::find_if(waiting.begin(), waiting.end(), same));
    } else if (static_cast<int>(waiting.size()) >= options_.max_connections) {
      waiting.erase(waiting.begin());
    }
    waiting.push_back(std::move(c));
  }
}

void GatedServer::gate_loop() {
  std::vector<std::shared_ptr<Connection>> waiting;
  std::vector<pollfd> fds;
  while (!closing_) {
    admit(waiting);
    const auto now = Clock::now();
    // Those whose head did not come in time.
    std::erase_if(waiting, [&](const std::shared_ptr<Connection>& c) { return c->deadline <= now; });
    auto next = now + std::chrono::seconds(1);
    fds.assign(1, pollfd{wake_fd_, POLLIN, 0});
    for (const auto& c : waiting) {
      fds.push_back(pollfd{c->fd, POLLIN, 0});
      next = std::min(next, c->deadline);
    }
    const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(next - now).count() + 1;
    if (::poll(fds.data(), fds.size(), static_cast<int>(std::max<int64_t>(0, wait_ms))) < 0 && errno != EINTR) break;
    if (fds[0].revents & POLLIN) {
      uint64_t count;
      while (::read(wake_fd_, &count, sizeof count) > 0) {
      }
    }
    std::vector<std::shared_ptr<Connection>> still;
    still.reserve(waiting.size());
    for (size_t i = 0; i < waiting.size(); ++i) {
      const bool ready = (fds[i + 1].revents & (POLLIN | POLLHUP | POLLERR)) != 0;
      if (!ready || !read_head(waiting[i])) still.push_back(std::move(waiting[i]));
    }
    waiting.swap(still);
  }
}

bool GatedServer::read_head(const std::shared_ptr<Connection>& c) {
  if (c->consumed > 0) {
    c->buffer.erase(0, c->consumed);
    c->consumed = 0;
  }
  char chunk[4096];
  for (;;) {
    const ssize_t n = ::recv(c->fd, chunk, sizeof chunk, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return true;  // gone
    if (n < 0) return false;
    c->buffer.append(chunk, static_cast<size_t>(n));
    if (c->head_complete()) {
      dispatch(c);
      return true;
    }
    if (c->buffer.size() > options_.max_head_bytes) {
      const char answer[] =
          "HTTP/1.1 431 Request Header Fields Too Large\r\nConnection: close\r\nContent-Length: 0\r\n\r\n";
      if (::send(c->fd, answer, sizeof answer - 1, MSG_NOSIGNAL | MSG_DONTWAIT) < 0) {
        // Closed anyway.
      }
      return true;
    }
  }
}

void GatedServer::dispatch(const std::shared_ptr<Connection>& c) {
  (c->health_check() ? health_pool_ : pool_)->enqueue([this, c] { serve(c); });
}

void GatedServer::serve(const std::shared_ptr<Connection>& c) {
  const auto read_timeout = std::chrono::seconds(read_timeout_sec_) + std::chrono::microseconds(read_timeout_usec_);
  const auto write_timeout = std::chrono::seconds(write_timeout_sec_) + std::chrono::microseconds(write_timeout_usec_);
  GatedStream stream(c->buffer, c->consumed, c->fd, std::chrono::duration_cast<std::chrono::milliseconds>(read_timeout),
                     std::chrono::duration_cast<std::chrono::milliseconds>(write_timeout));
  ++c->requests;
  const bool last = closing_ || c->requests >= options_.keep_alive_max_requests;
  bool connection_closed = false;
  const bool ok = process_request(stream, last, connection_closed, nullptr);
  if (!ok || connection_closed || last || closing_ || svr_sock_ == INVALID_SOCKET)
    return;  // c closes with its last owner
  c->deadline = Clock::now() + options_.keep_alive_timeout;
  hand_to_gate(c);
}

}  // namespace isac::api
