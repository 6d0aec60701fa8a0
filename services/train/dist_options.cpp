// The options of a data-parallel run: command-line values, PyTorch's environment variables as
// defaults, and their validation (no Torch).
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "services/train/distributed.hpp"

namespace isac::train {

namespace {

// "<name> = \"<text>\": expected <what>".
[[noreturn]] void reject(const std::string& name, const std::string& text, const std::string& expected) {
  std::string message = name;
  message += " = \"";
  message += text;
  message += "\": expected ";
  message += expected;
  throw std::invalid_argument(message);
}

// The whole of `text` as an integer in [min, max], or a rejection naming `name`.
long parse_integer(const std::string& name, const std::string& text, long min, long max) {
  const std::string range = "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
  if (text.empty()) reject(name, text, range);
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (errno != 0 || *end != '\0' || value < min || value > max) reject(name, text, range);
  return value;
}

// The command line's value, else the environment's, each named as given.
struct Source {
  std::string name, text;
  bool present = false;
};

Source pick(const char* option, const std::optional<std::string>& value, const char* variable,
            const std::function<const char*(const char*)>& getenv) {
  if (value) return {option, *value, true};
  const char* env = getenv(variable);
  if (env != nullptr) return {variable, env, true};
  return {option, "", false};
}

}  // namespace

DistOptions resolve_dist_options(const std::optional<std::string>& world_size, const std::optional<std::string>& rank,
                                 const std::optional<std::string>& master, const std::optional<std::string>& timeout_s,
                                 const std::function<const char*(const char*)>& getenv) {
  DistOptions o;
  const Source size = pick("--world-size", world_size, "WORLD_SIZE", getenv);
  if (size.present) o.world_size = static_cast<int>(parse_integer(size.name, size.text, 1, kMaxWorldSize));
  const Source r = pick("--rank", rank, "RANK", getenv);
  if (r.present) {
    o.rank = static_cast<int>(parse_integer(r.name, r.text, 0, kMaxWorldSize - 1));
    if (o.rank >= o.world_size) {
      reject(
          r.name, r.text,
          "a rank in [0, " + std::to_string(o.world_size - 1) + "] (world size " + std::to_string(o.world_size) + ")");
    }
  }
  if (master) {
    const size_t colon = master->rfind(':');
    if (colon == std::string::npos || colon == 0) reject("--master", *master, "HOST:PORT");
    o.master_host = master->substr(0, colon);
    o.master_port = static_cast<int>(parse_integer("--master port", master->substr(colon + 1), 1, 65535));
  } else {
    const char* addr = getenv("MASTER_ADDR");
    const char* port = getenv("MASTER_PORT");
    if (addr != nullptr) {
      if (*addr == '\0') reject("MASTER_ADDR", addr, "a host name or address");
      o.master_host = addr;
    }
    if (port != nullptr) o.master_port = static_cast<int>(parse_integer("MASTER_PORT", port, 1, 65535));
    if (o.world_size > 1 && (addr == nullptr || port == nullptr)) {
      throw std::invalid_argument("--world-size " + std::to_string(o.world_size) +
                                  " needs --master HOST:PORT (or MASTER_ADDR and MASTER_PORT)");
    }
  }
  if (timeout_s) {
    char* end = nullptr;
    const double t = std::strtod(timeout_s->c_str(), &end);
    if (timeout_s->empty() || *end != '\0' || !std::isfinite(t) || t <= 0 || t > 86400) {
      reject("--dist-timeout-s", *timeout_s, "a number of seconds in (0, 86400]");
    }
    o.timeout_s = t;
  }
  return o;
}

}  // namespace isac::train
