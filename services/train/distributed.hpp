// Training across processes and hosts (no Torch in this header): the options of a
// data-parallel run (world size, rank, master, PyTorch's environment variables as defaults)
// and their validation, and the Collective that the trainer all-reduces its gradients and
// statistics through. connect_collective builds one over LibTorch's c10d (TCPStore with rank 0
// as its server, ProcessGroupGloo); distributed.cpp is the only file that includes c10d.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace isac::train {

// Where a rank stands in a data-parallel run.
struct DistOptions {
  // Ranks in the run, and this process' rank in [0, world_size).
  int world_size = 1;
  int rank = 0;
  // Rank 0's host (name or IPv4 address) and the port of its store.
  std::string master_host = "127.0.0.1";
  int master_port = 29500;
  // How long a collective (or the start) waits for the other ranks before it fails.
  double timeout_s = 300;
};

// Largest world size accepted.
constexpr int kMaxWorldSize = 1024;

// The options from the command line's values (absent: std::nullopt) with the environment's
// WORLD_SIZE, RANK, MASTER_ADDR, MASTER_PORT as defaults (`getenv` reads them; nullptr when
// unset). Throws std::invalid_argument naming the option or variable, its value and what was
// expected: world size in [1, 1024], rank in [0, world size), "HOST:PORT" with a port in
// [1, 65535], a master required when the world size is above 1, timeout in (0, 86400] s.
DistOptions resolve_dist_options(const std::optional<std::string>& world_size, const std::optional<std::string>& rank,
                                 const std::optional<std::string>& master, const std::optional<std::string>& timeout_s,
                                 const std::function<const char*(const char*)>& getenv);

// The collectives a data-parallel trainer needs; every rank calls each of them in the same order.
class Collective {
 public:
  virtual ~Collective() = default;
  // This process' rank and the number of ranks.
  virtual int rank() const = 0;
  virtual int world_size() const = 0;
  // Element-wise sum over the ranks, in place, the same bits on every rank (std::runtime_error
  // when a rank is gone or the timeout passes).
  virtual void all_reduce_sum(float* data, size_t n) = 0;
  virtual void all_reduce_sum(double* data, size_t n) = 0;
  // Rank 0's `bytes` to every rank (others' `bytes` is replaced).
  virtual void broadcast(std::string& bytes) = 0;
};

// Joins the run described by `options` (world_size >= 2): rank 0 serves the store on
// master_port, every rank connects to it and to each other (Gloo over TCP, bound to the local
// address that routes to the master, or to the interface named by GLOO_SOCKET_IFNAME).
// Throws std::runtime_error naming the master and the rank when the run cannot be joined
// within the timeout.
std::unique_ptr<Collective> connect_collective(const DistOptions& options);

}  // namespace isac::train
