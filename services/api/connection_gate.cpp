#include "services/api/connection_gate.hpp"

#include <poll.h>
#include <pthread.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string_view>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/uio.h>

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
  // The peer's and our own address and port, read once when the connection was accepted.
  std::string peer_ip, local_ip;
  int peer_port = 0, local_port = 0;
  std::string buffer;
  size_t consumed = 0;
  size_t requests = 0;
  Clock::time_point deadline;
  // Order in which the gate took it in (the oldest makes room under the caps).
  uint64_t held_since = 0;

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
              std::chrono::milliseconds write_timeout, const std::string& peer_ip, int peer_port,
              const std::string& local_ip, int local_port)
      : buffer_(buffer),
        consumed_(consumed),
        fd_(fd),
        read_timeout_(read_timeout),
        write_timeout_(write_timeout),
        peer_ip_(peer_ip),
        local_ip_(local_ip),
        peer_port_(peer_port),
        local_port_(local_port) {}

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
  // Sends at once where the socket has room (no poll first), waiting for room otherwise. A
  // response head that announces a body is held back and goes out with the body's first
  // bytes: one segment and one wake-up of the client instead of two.
  ssize_t write(const char* ptr, size_t size) override {
    if (held_head_.empty()) {
      if (announces_body(ptr, size)) {
        held_head_.assign(ptr, size);
        return static_cast<ssize_t>(size);
      }
      return send_parts(nullptr, 0, ptr, size);
    }
    const ssize_t n = send_parts(held_head_.data(), held_head_.size(), ptr, size);
    if (n < 0) return n;
    const size_t sent = static_cast<size_t>(n);
    if (sent < held_head_.size()) {
      held_head_.erase(0, sent);
      return 0;  // httplib writes the rest again
    }
    const size_t head = held_head_.size();
    held_head_.clear();
    return static_cast<ssize_t>(sent - head);  // the body's bytes that went out
  }
  // Sends a held head that no body followed (a HEAD answer, a failed write); false when that fails.
  bool flush() {
    while (!held_head_.empty()) {
      const ssize_t n = send_parts(nullptr, 0, held_head_.data(), held_head_.size());
      if (n < 0) return false;
      held_head_.erase(0, static_cast<size_t>(n));
    }
    return true;
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = peer_ip_;
    port = peer_port_;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = local_ip_;
    port = local_port_;
  }
  socket_t socket() const override { return fd_; }

 private:
  // Sends `first` (may be empty) and `second` in one call, waiting for room (up to the write
  // timeout) while the socket has none; the bytes sent, or -1.
  ssize_t send_parts(const char* first, size_t first_size, const char* second, size_t second_size) const {
    iovec parts[2] = {{const_cast<char*>(first), first_size}, {const_cast<char*>(second), second_size}};
    msghdr message{};
    message.msg_iov = first_size > 0 ? parts : parts + 1;
    message.msg_iovlen = first_size > 0 ? 2 : 1;
    for (;;) {
      const ssize_t n = ::sendmsg(fd_, &message, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n >= 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return n;
      if (errno != EINTR && !wait_for(fd_, POLLOUT, write_timeout_)) return -1;
    }
  }
  // Whether [ptr, ptr + size) is a whole response head (httplib writes it in one piece) with a
  // Content-Length above 0: its body is httplib's next write.
  static bool announces_body(const char* ptr, size_t size) {
    const std::string_view text(ptr, size);
    if (!text.starts_with("HTTP/1.1 ") || !text.ends_with("\r\n\r\n")) return false;
    const size_t at = text.find("\r\nContent-Length: ");
    if (at == std::string_view::npos) return false;
    const size_t value = at + std::string_view("\r\nContent-Length: ").size();
    return value < text.size() && text[value] != '0';
  }

  std::string& buffer_;
  size_t& consumed_;
  int fd_;
  std::chrono::milliseconds read_timeout_, write_timeout_;
  const std::string& peer_ip_;
  const std::string& local_ip_;
  int peer_port_, local_port_;
  // A response head waiting for its body's first write.
  std::string held_head_;
};

// The address and port of `fd`'s peer (`peer`) or of its own end.
void socket_address(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  const int r = peer ? getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
                     : getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  if (r != 0) return;
  char text[INET6_ADDRSTRLEN] = {};
  const void* where = addr.ss_family == AF_INET6
                          ? static_cast<const void*>(&reinterpret_cast<sockaddr_in6*>(&addr)->sin6_addr)
                          : static_cast<const void*>(&reinterpret_cast<sockaddr_in*>(&addr)->sin_addr);
  inet_ntop(addr.ss_family, where, text, sizeof text);
  ip = text;
  port = port_of(addr);
}

}  // namespace

GatedServer::GatedServer(GateOptions options)
    : options_(options),
      pool_(std::make_unique<WorkerPool>(static_cast<size_t>(std::max(1, options.threads)), options.worker_priority)),
      health_pool_(std::make_unique<httplib::ThreadPool>(static_cast<size_t>(std::max(1, options.health_threads)))),
      wake_fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)),
      epoll_fd_(::epoll_create1(EPOLL_CLOEXEC)) {
  if (wake_fd_ < 0 || epoll_fd_ < 0) throw std::runtime_error(std::string("HTTP gate: ") + std::strerror(errno));
  epoll_event wake{};
  wake.events = EPOLLIN;
  wake.data.fd = wake_fd_;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, wake_fd_, &wake) != 0) {
    throw std::runtime_error(std::string("HTTP gate: epoll_ctl: ") + std::strerror(errno));
  }
  new_task_queue = [] { return new InlineQueue(); };
  gate_ = std::thread([this] {
    // Reading heads is API work too: below the loop, as the request threads are.
    pthread_setname_np(pthread_self(), "api-gate");
    lower_this_thread(options_.worker_priority);
    gate_loop();
  });
}

GatedServer::~GatedServer() {
  close_gate();
  if (wake_fd_ >= 0) ::close(wake_fd_);
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
}

bool GatedServer::raise_backlog(int backlog) { return ::listen(svr_sock_, backlog) == 0; }

void GatedServer::close_gate() {
  if (closing_.exchange(true)) return;
  const uint64_t one = 1;
  if (::write(wake_fd_, &one, sizeof one) < 0) {
    // The gate also looks at closing_ at least every kMaxGateWait.
  }
  if (gate_.joinable()) gate_.join();
  pool_->shutdown();
  health_pool_->shutdown();
  std::lock_guard<std::mutex> lock(mu_);
  incoming_.clear();
  held_.clear();
  per_client_.clear();
}

bool GatedServer::process_and_close_socket(socket_t sock) {
  auto c = std::make_shared<Connection>();
  c->fd = sock;
  socket_address(sock, true, c->peer_ip, c->peer_port);
  socket_address(sock, false, c->local_ip, c->local_port);
  c->client = c->peer_ip;
  c->deadline = Clock::now() + options_.header_timeout;
  const int one = 1;
  ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  if (closing_) return false;  // closed by c's destructor
  {
    std::lock_guard<std::mutex> lock(mu_);
    incoming_.push_back(std::move(c));
  }
  const uint64_t wake = 1;
  if (::write(wake_fd_, &wake, sizeof wake) < 0) {
    // Nonblocking eventfd at its maximum count: the gate is awake anyway.
  }
  return true;
}

namespace {

// The longest the gate sleeps without looking at closing_ and the deadlines.
constexpr std::chrono::milliseconds kMaxGateWait{1000};

}  // namespace

void GatedServer::hold(const std::shared_ptr<Connection>& c, bool registered) {
  std::shared_ptr<Connection> evicted, unwatched;
  {
    std::lock_guard<std::mutex> lock(mu_);
    // Room under the caps: the oldest held connection of this client, else of all, goes.
    const bool client_full = per_client_[c->client] >= options_.max_connections_per_client;
    if (client_full || static_cast<int>(held_.size()) >= options_.max_connections) {
      auto oldest = held_.end();
      for (auto it = held_.begin(); it != held_.end(); ++it) {
        if (client_full && it->second->client != c->client) continue;
        if (oldest == held_.end() || it->second->held_since < oldest->second->held_since) oldest = it;
      }
      if (oldest != held_.end()) evicted = release_locked(oldest);
    }
    c->held_since = ++hold_count_;
    unwatched = arm_locked(c, registered ? EPOLL_CTL_MOD : EPOLL_CTL_ADD);
  }
  // `evicted` and `unwatched` close here, outside the lock, when this was their last owner.
}

void GatedServer::hold_again(const std::shared_ptr<Connection>& c) {
  std::shared_ptr<Connection> unwatched;
  {
    std::lock_guard<std::mutex> lock(mu_);
    unwatched = arm_locked(c, EPOLL_CTL_MOD);
  }
}

std::shared_ptr<GatedServer::Connection> GatedServer::arm_locked(const std::shared_ptr<Connection>& c, int op) {
  held_[c->fd] = c;
  ++per_client_[c->client];
  next_sweep_ = std::min(next_sweep_, c->deadline);
  // Armed after it is in held_, so that the gate finds it when its bytes come.
  epoll_event e{};
  e.events = EPOLLIN | EPOLLRDHUP | EPOLLONESHOT;
  e.data.fd = c->fd;
  if (::epoll_ctl(epoll_fd_, op, c->fd, &e) == 0) return nullptr;
  return release_locked(held_.find(c->fd));  // cannot be watched: closed
}

std::shared_ptr<GatedServer::Connection> GatedServer::release_locked(
    std::unordered_map<int, std::shared_ptr<Connection>>::iterator it) {
  std::shared_ptr<Connection> c = std::move(it->second);
  held_.erase(it);
  if (--per_client_[c->client] <= 0) per_client_.erase(c->client);
  return c;
}

void GatedServer::admit() {
  std::vector<std::shared_ptr<Connection>> fresh;
  {
    std::lock_guard<std::mutex> lock(mu_);
    fresh.swap(incoming_);
  }
  for (auto& c : fresh) hold(c, false);
}

void GatedServer::sweep(Clock::time_point now) {
  std::vector<std::shared_ptr<Connection>> expired;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (now < next_sweep_) return;
    next_sweep_ = Clock::time_point::max();
    for (auto it = held_.begin(); it != held_.end();) {
      if (it->second->deadline <= now) {
        auto next = std::next(it);
        expired.push_back(release_locked(it));
        it = next;
      } else {
        next_sweep_ = std::min(next_sweep_, it->second->deadline);
        ++it;
      }
    }
  }
  // Those whose head did not come in time close here.
}

void GatedServer::gate_loop() {
  std::vector<epoll_event> events(256);
  while (!closing_) {
    admit();
    const auto now = Clock::now();
    sweep(now);
    Clock::time_point wake_at;
    {
      std::lock_guard<std::mutex> lock(mu_);
      wake_at = std::min(next_sweep_, now + kMaxGateWait);
    }
    const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(wake_at - now).count() + 1;
    const int n = ::epoll_wait(epoll_fd_, events.data(), static_cast<int>(events.size()),
                               static_cast<int>(std::max<int64_t>(0, wait_ms)));
    if (n < 0 && errno != EINTR) break;
    for (int i = 0; i < n; ++i) {
      const int fd = events[i].data.fd;
      if (fd == wake_fd_) {
        uint64_t count;
        while (::read(wake_fd_, &count, sizeof count) > 0) {
        }
        continue;
      }
      std::shared_ptr<Connection> c;
      {
        std::lock_guard<std::mutex> lock(mu_);
        const auto it = held_.find(fd);
        if (it == held_.end()) continue;  // evicted or timed out since
        c = release_locked(it);
      }
      // Dispatched or closed; else still waiting for the rest of its head, as old as it was.
      if (!read_head(c)) hold_again(c);
    }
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
                     std::chrono::duration_cast<std::chrono::milliseconds>(write_timeout), c->peer_ip, c->peer_port,
                     c->local_ip, c->local_port);
  ++c->requests;
  const bool last = closing_ || c->requests >= options_.keep_alive_max_requests;
  bool connection_closed = false;
  const bool ok = process_request(stream, last, connection_closed, nullptr) && stream.flush();
  if (!ok || connection_closed || last || closing_ || svr_sock_ == INVALID_SOCKET)
    return;  // c closes with its last owner
  c->deadline = Clock::now() + options_.keep_alive_timeout;
  // A kept-alive connection may bring its next head with it (pipelining).
  if (c->head_complete()) {
    dispatch(c);
    return;
  }
  hold(c, true);
}

}  // namespace isac::api
