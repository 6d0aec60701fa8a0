// The Collective over LibTorch's c10d: a TCPStore served by rank 0 for the rendezvous and
// ProcessGroupGloo for the collectives. The only translation unit that includes c10d.
#include "services/train/distributed.hpp"

#include <netdb.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <torch/torch.h>

namespace isac::train {

namespace {

// The local IPv4 address that routes to host:port (a connected UDP socket sends nothing).
std::string local_address_towards(const std::string& host, int port) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found) != 0 || found == nullptr) {
    throw std::runtime_error("--master " + host + ":" + std::to_string(port) +
                             ": cannot resolve the host to an IPv4 address");
  }
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in local{};
  socklen_t length = sizeof local;
  const bool ok = fd >= 0 && ::connect(fd, found->ai_addr, found->ai_addrlen) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&local), &length) == 0;
  if (fd >= 0) ::close(fd);
  freeaddrinfo(found);
  if (!ok) {
    throw std::runtime_error("--master " + host + ":" + std::to_string(port) + ": no route to the host (" +
                             std::strerror(errno) + ")");
  }
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &local.sin_addr, text, sizeof text);
  return text;
}

// A Collective over a TCPStore and a ProcessGroupGloo of one device.
class GlooCollective final : public Collective {
 public:
  explicit GlooCollective(const DistOptions& o) : options_(o) {
    // A peer gone mid-send must give an error, not end this process by SIGPIPE.
    std::signal(SIGPIPE, SIG_IGN);
    const std::string where = "rank " + std::to_string(o.rank) + " of " + std::to_string(o.world_size) + ", master " +
                              o.master_host + ":" + std::to_string(o.master_port);
    try {
      c10d::TCPStoreOptions so;
      so.port = static_cast<uint16_t>(o.master_port);
      so.isServer = o.rank == 0;
      so.numWorkers = static_cast<size_t>(o.world_size);
      so.waitWorkers = true;
      so.timeout = timeout();
      store_ = c10::make_intrusive<c10d::TCPStore>(o.master_host, so);
      auto pg_options = c10d::ProcessGroupGloo::Options::create(timeout());
      const char* interface = std::getenv("GLOO_SOCKET_IFNAME");
      pg_options->devices.push_back(
          interface != nullptr && *interface != '\0'
              ? c10d::ProcessGroupGloo::createDeviceForInterface(interface)
              : c10d::ProcessGroupGloo::createDeviceForHostname(local_address_towards(o.master_host, o.master_port)));
      pg_options->threads = 1;
      group_ = c10::make_intrusive<c10d::ProcessGroupGloo>(store_, o.rank, o.world_size, pg_options);
    } catch (const std::exception& e) {
      // c10::Error included; the first line of its message says what failed.
      throw std::runtime_error(where + ": cannot join the run within --dist-timeout-s " + seconds_text() + ": " +
                               first_line(e.what()));
    }
  }

  int rank() const override { return options_.rank; }
  int world_size() const override { return options_.world_size; }

  void all_reduce_sum(float* data, size_t n) override {
    all_reduce(torch::from_blob(data, {static_cast<int64_t>(n)}, torch::kFloat32));
  }
  void all_reduce_sum(double* data, size_t n) override {
    all_reduce(torch::from_blob(data, {static_cast<int64_t>(n)}, torch::kFloat64));
  }

  void broadcast(std::string& bytes) override {
    // Through the store: rank 0 sets the key, the others wait for it (up to the timeout).
    const std::string key = "broadcast/" + std::to_string(broadcasts_++);
    run("a broadcast from rank 0", [&] {
      if (options_.rank == 0) {
        store_->set(key, std::vector<uint8_t>(bytes.begin(), bytes.end()));
      } else {
        const std::vector<uint8_t> got = store_->get(key);
        bytes.assign(got.begin(), got.end());
      }
      // Rank 0 (the store's server) waits until every rank holds the value.
      store_->add(key + "/received", 1);
      if (options_.rank == 0) {
        const auto deadline = std::chrono::steady_clock::now() + timeout();
        while (store_->add(key + "/received", 0) < options_.world_size) {
          if (std::chrono::steady_clock::now() > deadline) throw std::runtime_error("not every rank received it");
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
      }
    });
  }

 private:
  static std::string first_line(const std::string& text) { return text.substr(0, text.find('\n')); }
  // The timeout of the rendezvous and of every collective.
  std::chrono::milliseconds timeout() const {
    return std::chrono::milliseconds(static_cast<int64_t>(options_.timeout_s * 1000));
  }
  // The timeout as written ("300").
  std::string seconds_text() const {
    char text[32];
    std::snprintf(text, sizeof text, "%g", options_.timeout_s);
    return text;
  }

  void all_reduce(torch::Tensor tensor) {
    std::vector<torch::Tensor> tensors{std::move(tensor)};
    run("an all-reduce", [&] { group_->allreduce(tensors)->wait(); });
  }

  // Runs a collective; a failure (a rank gone, the timeout) becomes one clear error.
  template <typename F>
  void run(const char* what, F&& f) {
    try {
      f();
    } catch (const std::exception& e) {
      throw std::runtime_error("rank " + std::to_string(options_.rank) + " of " + std::to_string(options_.world_size) +
                               ": " + what +
                               " failed (another rank stopped, or the network between the ranks broke, or " +
                               "nothing came within --dist-timeout-s " + seconds_text() + "): " + first_line(e.what()));
    }
  }

  DistOptions options_;
  c10::intrusive_ptr<c10d::Store> store_;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group_;
  int broadcasts_ = 0;
};

}  // namespace

std::unique_ptr<Collective> connect_collective(const DistOptions& options) {
  return std::make_unique<GlooCollective>(options);
}

}  // namespace isac::train
