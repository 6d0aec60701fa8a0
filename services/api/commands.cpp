// The control commands and token file of the API: mode and command names, the parsing of a
// POST /api/v1/control body, and the bearer token read from --api-token-file (server.hpp).
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "services/api/http_util.hpp"
#include "services/api/server.hpp"
#include "services/sim/config.hpp"

namespace isac::api {

namespace {

// Largest seed the twin takes (the command line's limit).
constexpr uint64_t kMaxSeed = 9223372036854775807ULL;
// Most steps one step command may ask for.
constexpr uint64_t kMaxSteps = 1000000;

}  // namespace

const char* mode_name(Mode mode) {
  switch (mode) {
    case Mode::kRunning:
      return "running";
    case Mode::kPaused:
      return "paused";
    case Mode::kStopped:
      return "stopped";
  }
  return "stopped";
}

const char* command_name(Command::Kind kind) {
  switch (kind) {
    case Command::Kind::kStart:
      return "start";
    case Command::Kind::kPause:
      return "pause";
    case Command::Kind::kResume:
      return "resume";
    case Command::Kind::kStop:
      return "stop";
    case Command::Kind::kStep:
      return "step";
    case Command::Kind::kReset:
      return "reset";
  }
  return "?";
}

Command parse_command(const nlohmann::json& body) {
  static const std::vector<std::pair<std::string, Command::Kind>> kKinds = {
      {"start", Command::Kind::kStart}, {"pause", Command::Kind::kPause}, {"resume", Command::Kind::kResume},
      {"stop", Command::Kind::kStop},   {"step", Command::Kind::kStep},   {"reset", Command::Kind::kReset}};
  const std::string kinds = "one of start, pause, resume, stop, step, reset";
  for (const auto& [key, value] : body.items()) {
    if (key != "command" && key != "steps" && key != "seed") {
      throw sim::ConfigError(key + ": unknown key (expected one of command, steps, seed)");
    }
  }
  if (!body.contains("command")) throw sim::ConfigError("command: missing, expected " + kinds);
  const nlohmann::json& name = body.at("command");
  Command c;
  bool known = false;
  for (const auto& [text, kind] : kKinds) {
    if (name.is_string() && name.get<std::string>() == text) {
      c.kind = kind;
      known = true;
    }
  }
  if (!known) throw sim::ConfigError("command = " + name.dump().substr(0, 60) + ": expected " + kinds);
  if (body.contains("steps")) {
    if (c.kind != Command::Kind::kStep) {
      throw sim::ConfigError("steps: unknown key for command " + name.get<std::string>() +
                             " (expected only with step)");
    }
    c.steps = unsigned_field(body.at("steps"), "steps", 1, kMaxSteps);
  }
  if (body.contains("seed")) {
    if (c.kind != Command::Kind::kReset) {
      throw sim::ConfigError("seed: unknown key for command " + name.get<std::string>() +
                             " (expected only with reset)");
    }
    c.seed = unsigned_field(body.at("seed"), "seed", 0, kMaxSeed);
  }
  return c;
}

std::string read_token_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the API token file");
  std::stringstream text;
  text << in.rdbuf();
  std::string token = text.str();
  const auto blank = [](char ch) { return ch == ' ' || ch == '\n' || ch == '\r' || ch == '\t'; };
  while (!token.empty() && blank(token.back())) token.pop_back();
  size_t start = 0;
  while (start < token.size() && blank(token[start])) ++start;
  token = token.substr(start);
  if (token.empty()) throw std::runtime_error(path + ": the API token file is empty");
  return token;
}

}  // namespace isac::api
